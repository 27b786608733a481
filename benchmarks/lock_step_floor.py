"""The floor of a lock-step run: its own traffic over DDS and nothing else.

    python lock_step_floor.py two STEPS      # the simulator's and the gait's ends in two processes
    python lock_step_floor.py one STEPS      # both ends in one process, one thread
    python lock_step_floor.py gait           # (the gait's end, started by ``two``)

Per step, as sim_node and gait_node exchange them in lock-step (their topics and QoS, in
sim_node's order): the simulator's end publishes the /clock tick, then applied_forces of the
command before and joint_states, head_pose and head_twist (serialized once, their stamps
rewritten, as sim_node does), every tenth step body_markers (sim_node's marker_rate of 10 Hz
at 0.01 s per step); the gait's end takes the tick and answers with a link_forces command
labelled with it, read and written as gait_node does; the simulator's end takes the command.
No physics, no executor: each end waits on a wait set built once over its one reader and
takes straight from it.  A listener of every topic in another process
(benchmarks/listener.py) is matched first, as the benchmark's lock-step rows have one.
With ``--bare`` only the tick and the command go: the round trip of one message each way.

Prints one JSON line: steps, wall seconds, the real-time factor at 0.01 s per step, and the
round trip in microseconds.
"""

import argparse
import json
from pathlib import Path
import subprocess
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from multileg_ros.ros import conversions
from multileg_ros.ros.gait_node import COMMAND_QOS as GAIT_COMMAND_QOS, LOCK_STEP_CLOCK_QOS
from multileg_ros.ros.sim_node import CLOCK_QOS, COMMAND_QOS, STATE_QOS
from multileg_ros.ros.urdf import joint_names, link_names

STEP_NS = 10_000_000
N_LINKS = 10
MARKER_EVERY = 10
# How often the first tick is sent, a second apart, before the gait's end counts as absent.
FIRST_TICK_TRIES = 30


class Reader:
    """A subscription taken from directly, on a wait set built once."""

    def __init__(self, node, msg_type, topic, qos):
        self.subscription = node.create_subscription(msg_type, topic, lambda _: None, qos,
                                                     raw=True)
        self.wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    def take(self, timeout_s=10.0):
        """The next serialized message, waiting for it."""
        handle = self.subscription.handle
        while True:
            taken = handle.take_message(self.subscription.msg_type, True)
            if taken is not None:
                return taken[0]
            self.wait_set.clear_entities()
            self.wait_set.add_subscription(handle)
            self.wait_set.wait(int(timeout_s * 1e9))
            if not self.wait_set.get_ready_entities('subscription'):
                raise TimeoutError('no message within the timeout')


class SimulatorEnd:
    """What sim_node sends and receives per lock-step step."""

    def __init__(self, node, bare):
        self.bare = bare
        self.clock = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        self.clock_bytes = conversions.clock_serializer()
        self.commands = Reader(node, Float64MultiArray, 'link_forces', COMMAND_QOS)
        self.states = []
        if not bare:
            self.states = [(node.create_publisher(JointState, 'joint_states', STATE_QOS),
                            conversions.joint_state_serializer(joint_names(N_LINKS))),
                           (node.create_publisher(PoseStamped, 'head_pose', STATE_QOS),
                            conversions.head_pose_serializer()),
                           (node.create_publisher(TwistStamped, 'head_twist', STATE_QOS),
                            conversions.head_twist_serializer())]
            self.applied = node.create_publisher(JointState, 'applied_forces', STATE_QOS)
            self.applied_bytes = conversions.joint_state_serializer(link_names(N_LINKS),
                                                                    ('effort',))
            self.markers = node.create_publisher(MarkerArray, 'body_markers', 10)
            self.marker_bytes = conversions.body_markers_serializer(N_LINKS + 1)
            self.endpoints = np.zeros((N_LINKS + 1, 2))
            self.endpoints[:, 0] = -np.arange(N_LINKS + 1)

    def publish_step(self, time_ns):
        """As sim_node orders them: the tick first (the gait answers it meanwhile), then the
        record of the force held up to it, the states and, every tenth step, the markers."""
        self.publish_tick(time_ns)
        if self.bare:
            return
        if time_ns:
            self.applied.publish(self.applied_bytes.stamped(time_ns - STEP_NS))
        for publisher, template in self.states:
            publisher.publish(template.stamped(time_ns))
        if (time_ns // STEP_NS) % MARKER_EVERY == 0:
            self.markers.publish(conversions.body_markers_bytes(self.marker_bytes, time_ns,
                                                                self.endpoints))

    def publish_tick(self, time_ns):
        """The /clock tick of ``time_ns`` (alone: as sim_node asks again for an answer it did
        not get)."""
        self.clock.publish(self.clock_bytes.stamped(time_ns))

    def take_command(self, time_ns, timeout_s=10.0):
        """Take commands, read as sim_node reads them, until the one that answers the tick of
        ``time_ns`` (a tick asked for again may be answered twice)."""
        while conversions.command_from_serialized(self.commands.take(timeout_s),
                                                  N_LINKS)[1] != time_ns:
            pass


class GaitEnd:
    """What gait_node receives and sends per tick."""

    def __init__(self, node):
        self.ticks = Reader(node, Clock, '/clock', LOCK_STEP_CLOCK_QOS)
        self.commands = node.create_publisher(Float64MultiArray, 'link_forces',
                                              GAIT_COMMAND_QOS)
        self.message = Float64MultiArray()
        self.forces = np.full(N_LINKS, 1.1)

    def answer(self):
        """Take the tick and answer it, read and written as gait_node does."""
        tick = conversions.clock_time_ns_from_serialized(self.ticks.take())
        self.commands.publish(conversions.forces_msg(self.forces, self.message,
                                                     answers_ns=tick))


def wait_until(condition, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError('the other ends did not match')
        time.sleep(0.01)


def start_listener():
    listener = subprocess.Popen([sys.executable, str(Path(__file__).parent / 'listener.py'),
                                 '2.0'], text=True, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL)
    assert listener.stdout.readline().strip() == 'listening'
    return listener


def report(steps, seconds, listener):
    result = {'steps': steps, 'seconds': seconds, 'real_time_factor': steps * 0.01 / seconds,
              'round_trip_us': seconds / steps * 1e6}
    if listener is not None:
        heard = json.loads(listener.communicate(timeout=60)[0].strip().splitlines()[-1])
        result['real_time_factor_by_arrival'] = (
            (heard['counts']['joint_states'] - 1) * 0.01 / (heard['last'] - heard['first']))
        result['arrived'] = heard['counts']
    print(json.dumps(result), flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('mode', choices=('two', 'one', 'gait'))
    parser.add_argument('steps', type=int, nargs='?', default=2000)
    parser.add_argument('--bare', action='store_true')
    args = parser.parse_args()
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'floor_{args.mode}', context=context)
    if args.mode == 'gait':
        gait = GaitEnd(node)
        print('ready', flush=True)
        try:
            while True:
                gait.answer()
        except TimeoutError:
            pass
        return
    listener = None if args.bare else start_listener()
    sim = SimulatorEnd(node, args.bare)
    if args.mode == 'two':
        helper = subprocess.Popen([sys.executable, __file__, 'gait'], text=True,
                                  stdout=subprocess.PIPE)
        assert helper.stdout.readline().strip() == 'ready'
        answer = None
    else:
        gait = GaitEnd(node)
        answer = gait.answer
    wait_until(lambda: sim.clock.get_subscription_count() >= (1 if args.bare else 2)
               and sim.commands.subscription.get_publisher_count() >= 1
               and all(p.get_subscription_count() >= 1 for p, _ in sim.states))
    # Matched as the simulator's end sees it, which the gait's end may not yet: the first tick
    # goes again until it is answered.
    sim.publish_step(0)
    for _ in range(FIRST_TICK_TRIES):
        if answer is not None:
            answer()
        try:
            sim.take_command(0, timeout_s=1.0)
            break
        except TimeoutError:
            sim.publish_tick(0)
    else:
        raise TimeoutError(f'the first tick was not answered in {FIRST_TICK_TRIES} tries')
    started = time.perf_counter()
    for k in range(1, args.steps + 1):
        sim.publish_step(k * STEP_NS)
        if answer is not None:
            answer()
        sim.take_command(k * STEP_NS)
    seconds = time.perf_counter() - started
    if args.mode == 'two':
        helper.kill()
        helper.wait()
    report(args.steps, seconds, listener)
    node.destroy_node()
    context.try_shutdown()


if __name__ == '__main__':
    main()
