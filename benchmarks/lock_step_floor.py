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

Two layers of a node's work can be added on top, to see what each costs beside the traffic:
``--physics`` steps the body by the command and fills the states from it, as sim_node does,
and computes the direct wave's forces for each tick, as gait_node does (the compiled step,
readouts and wave, none of the nodes' Python around them); ``--executor`` (with ``one``)
serves both readers through :class:`multileg_ros.ros.wait_set_executor.WaitSetExecutor`
turns, with plain callbacks, instead of taking from them directly.

Prints one JSON line: steps, wall seconds, the real-time factor at 0.01 s per step, the
round trip in microseconds, and how many messages the middleware refused (Fast DDS does, now
and then, for a reader that has just gone; as sim_node, the floor counts them and goes on).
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

from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.stepped_body import ChainSimulator
from multileg_ros.ros import conversions
from multileg_ros.ros.node_main import PublishRefused
from multileg_ros.ros.node_parameters import default_values
from multileg_ros.ros.gait_node import COMMAND_QOS as GAIT_COMMAND_QOS, LOCK_STEP_CLOCK_QOS
from multileg_ros.ros.sim_node import CLOCK_QOS, COMMAND_QOS, STATE_QOS
from multileg_ros.ros.urdf import joint_names, link_names
from multileg_ros.ros.wait_set_executor import WaitSetExecutor

STEP_NS = 10_000_000
N_LINKS = 10
MARKER_EVERY = 10
# How often the first tick is sent, a second apart, before the gait's end counts as absent.
FIRST_TICK_TRIES = 30
# How often in a row a tick may be refused by the middleware before the run gives up.
TICK_TRIES = 10


class Reader:
    """A subscription taken from directly, on a wait set built once (its ``callback`` is for
    an executor's turns)."""

    def __init__(self, node, msg_type, topic, qos, callback=lambda _: None):
        self.subscription = node.create_subscription(msg_type, topic, callback, qos, raw=True)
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

    def __init__(self, node, bare, physics=False, on_command=lambda _: None):
        self.bare = bare
        # Messages the middleware refused (as sim_node does, for a reader that has just gone):
        # counted, and the run goes on.
        self.refused = 0
        self.clock = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        self.clock_bytes = conversions.clock_serializer()
        self.commands = Reader(node, Float64MultiArray, 'link_forces', COMMAND_QOS,
                               on_command)
        self.states = []
        # sim_node's body with its default parameters, stepped by each command (--physics).
        self.body = None
        if physics:
            values = default_values('sim_node')
            self.body = ChainSimulator(
                ChainParameters(**{name: values[name] for name in ChainParameters.names()}),
                STEP_NS * 1e-9, values['initial_angle'], values['perturbation'], values['seed'])
        if not bare:
            self.joint_bytes = conversions.joint_state_serializer(joint_names(N_LINKS))
            self.pose_bytes = conversions.head_pose_serializer()
            self.twist_bytes = conversions.head_twist_serializer()
            self.states = [(node.create_publisher(JointState, 'joint_states', STATE_QOS),
                            self.joint_bytes),
                           (node.create_publisher(PoseStamped, 'head_pose', STATE_QOS),
                            self.pose_bytes),
                           (node.create_publisher(TwistStamped, 'head_twist', STATE_QOS),
                            self.twist_bytes)]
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
            self.send(self.applied, self.applied_bytes.stamped(time_ns - STEP_NS))
        body = self.body
        if body is not None:
            body.state_readout(self.joint_bytes.fields(), self.pose_bytes.fields(),
                               self.twist_bytes.fields())
        for publisher, template in self.states:
            self.send(publisher, template.stamped(time_ns))
        if (time_ns // STEP_NS) % MARKER_EVERY == 0:
            self.send(self.markers, conversions.body_markers_bytes(
                self.marker_bytes, time_ns,
                self.endpoints if body is None else body.link_endpoints()))

    def send(self, publisher, data):
        """Publish ``data``; whether the middleware took it (a refusal is counted)."""
        try:
            publisher.publish(data)
        except PublishRefused:
            self.refused += 1
            return False
        return True

    def publish_tick(self, time_ns):
        """The /clock tick of ``time_ns`` (alone: as sim_node asks again for an answer it did
        not get), sent again at once should the middleware refuse it."""
        for _ in range(TICK_TRIES):
            if self.send(self.clock, self.clock_bytes.stamped(time_ns)):
                return
        raise RuntimeError(f'the tick was refused {TICK_TRIES} times in a row')

    def take_command(self, time_ns, timeout_s=10.0):
        """Take commands, read as sim_node reads them, until the one that answers the tick of
        ``time_ns`` (a tick asked for again may be answered twice), and step by it."""
        while not self.apply_command(self.commands.take(timeout_s), time_ns):
            pass

    def apply_command(self, raw, time_ns):
        """Whether ``raw`` answers the tick of ``time_ns``; if so, the body steps by it."""
        forces, answers_ns = conversions.command_from_serialized(raw, N_LINKS)
        if answers_ns != time_ns:
            return False
        if self.body is not None:
            self.body.hold_forces(forces)
            self.body.advance(1)
        return True


class GaitEnd:
    """What gait_node receives and sends per tick."""

    def __init__(self, node, physics=False):
        self.ticks = Reader(node, Clock, '/clock', LOCK_STEP_CLOCK_QOS, self.answer_tick)
        self.commands = node.create_publisher(Float64MultiArray, 'link_forces',
                                              GAIT_COMMAND_QOS)
        self.message = Float64MultiArray()
        forces = np.full(N_LINKS, 1.1)
        self.forces_at = lambda _: forces
        if physics:
            values = {**default_values('gait_node'), 'gait': 'direct'}
            self.forces_at = make_gait(*(values[name] for name in (
                'gait', 'amplitude', 'offset', 'period', 'phase_lag'))).sampler(N_LINKS)

    def answer(self):
        """Take the tick and answer it, read and written as gait_node does."""
        self.answer_tick(self.ticks.take())

    def answer_tick(self, raw):
        tick = conversions.clock_time_ns_from_serialized(raw)
        self.commands.publish(conversions.forces_msg(self.forces_at(tick * 1e-9), self.message,
                                                     answers_ns=tick))


class ExecutorTurns:
    """``--executor``: the steps after the first driven by the commands' callbacks, which the
    nodes' executor calls in its turns."""

    def __init__(self, node, steps):
        self.steps = steps
        self.step = None  # the step whose command is awaited; None before the timed run
        self.sim = None
        self.executor = WaitSetExecutor(context=node.context)
        self.executor.add_node(node)

    def on_command(self, raw):
        if self.step is None or not self.sim.apply_command(raw, self.step * STEP_NS):
            return
        if self.step < self.steps:
            self.step += 1
            self.sim.publish_step(self.step * STEP_NS)
        else:
            self.step = None

    def run(self):
        self.step = 1
        self.sim.publish_step(STEP_NS)
        while self.step is not None:
            self.executor.spin_once(10.0)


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


def report(steps, seconds, listener, refused):
    result = {'steps': steps, 'seconds': seconds, 'real_time_factor': steps * 0.01 / seconds,
              'round_trip_us': seconds / steps * 1e6, 'refused': refused}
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
    parser.add_argument('--physics', action='store_true')
    parser.add_argument('--executor', action='store_true')
    args = parser.parse_args()
    if args.executor and args.mode != 'one':
        parser.error('--executor is for mode one')
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'floor_{args.mode}', context=context)
    if args.mode == 'gait':
        gait = GaitEnd(node, args.physics)
        print('ready', flush=True)
        try:
            while True:
                gait.answer()
        except TimeoutError:
            pass
        return
    listener = None if args.bare else start_listener()
    turns = ExecutorTurns(node, args.steps) if args.executor else None
    sim = SimulatorEnd(node, args.bare, args.physics,
                       turns.on_command if turns else lambda _: None)
    if args.mode == 'two':
        helper = subprocess.Popen([sys.executable, __file__, 'gait']
                                  + (['--physics'] if args.physics else []), text=True,
                                  stdout=subprocess.PIPE)
        assert helper.stdout.readline().strip() == 'ready'
        answer = None
    else:
        gait = GaitEnd(node, args.physics)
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
    if turns is not None:
        turns.sim = sim
        turns.run()
    else:
        for k in range(1, args.steps + 1):
            sim.publish_step(k * STEP_NS)
            if answer is not None:
                answer()
            sim.take_command(k * STEP_NS)
    seconds = time.perf_counter() - started
    if args.mode == 'two':
        helper.kill()
        helper.wait()
    report(args.steps, seconds, listener, sim.refused)
    node.destroy_node()
    context.try_shutdown()


if __name__ == '__main__':
    main()
