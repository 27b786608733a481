"""The floor of a lock-step run: its own traffic over DDS and nothing else.

    python lock_step_floor.py two STEPS      # the simulator's and the gait's ends in two processes
    python lock_step_floor.py one STEPS      # both ends in one process, one thread
    python lock_step_floor.py gait           # (the gait's end, started by ``two``)

Per step, as sim_node and gait_node exchange them in lock-step (their topics and QoS): the
simulator's end publishes joint_states, head_pose and head_twist (serialized once, their
stamps rewritten, as sim_node does), every tenth step body_markers (sim_node's marker_rate
of 10 Hz at 0.01 s per step), and the /clock tick; the gait's end takes the tick and
answers with a link_forces command labelled with it; the simulator's end takes the command and
publishes applied_forces.  No physics, no executor: each end waits on a wait set built once
over its one reader and takes straight from it.  A listener of every topic in another
process (benchmarks/listener.py) is matched first, as the benchmark's lock-step rows have one.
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
from rclpy.serialization import deserialize_message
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
        for publisher, template in self.states:
            publisher.publish(template.stamped(time_ns))
        if not self.bare and (time_ns // STEP_NS) % MARKER_EVERY == 0:
            self.markers.publish(conversions.body_markers_bytes(self.marker_bytes, time_ns,
                                                                self.endpoints))
        self.clock.publish(self.clock_bytes.stamped(time_ns))

    def take_command(self, time_ns):
        self.commands.take()
        if not self.bare:
            self.applied.publish(self.applied_bytes.stamped(time_ns))


class GaitEnd:
    """What gait_node receives and sends per tick."""

    def __init__(self, node):
        self.ticks = Reader(node, Clock, '/clock', LOCK_STEP_CLOCK_QOS)
        self.commands = node.create_publisher(Float64MultiArray, 'link_forces',
                                              GAIT_COMMAND_QOS)
        self.message = Float64MultiArray()

    def answer(self):
        tick = conversions.time_ns_of(deserialize_message(self.ticks.take(), Clock).clock)
        self.commands.publish(conversions.forces_msg([1.1] * N_LINKS, self.message,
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
    # Both ends matched both ways: a first exchange that the gait's end has heard.
    sim.publish_step(0)
    if answer is not None:
        answer()
    sim.take_command(0)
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
