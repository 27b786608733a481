"""controller_node: runs a closed-loop controller on the body's topics and publishes its
commands on ``link_forces``.

The controller (a :class:`multileg_ros.core.controllers.Controller`) sees each state as a
:class:`~multileg_ros.core.controllers.BodyState` built from ``joint_states``, ``head_pose``
and ``head_twist`` of one stamp; its parameters are node parameters.  In lock-step it answers
each ``/clock`` tick of sim_node with the command computed from the state stamped at that
tick, waiting for that state whichever of the messages comes first: the run is then the
offline run of :func:`multileg_ros.core.offline.run`, number for number.
"""

from dataclasses import replace

from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from multileg_ros.controller_loader import load_controller
from multileg_ros.core.controllers import checked_command, ControllerError, steps_per_command
from multileg_ros.ros import conversions, node_parameters
# A controller drives sim_node as a gait does: its commands and ticks are offered alike.
from multileg_ros.ros.gait_node import COMMAND_QOS, LOCK_STEP_CLOCK_QOS
from multileg_ros.ros import records
from multileg_ros.ros.interfaces import (create_publishers, PARAMETERS_RECORD, ParametersRecord,
                                         PUBLISHES, SUBSCRIBES, topic_named, TopicSpec)
from multileg_ros.ros.node_main import may_answer, run_node, STEADY_CLOCK
from multileg_ros.ros.node_parameters import ParameterSpec

NODE_NAME = 'controller_node'
STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# In lock-step the states' readers are transient-local, as sim_node's writers are: a reader
# that matched only after sim_node's first state (discovery brings a node's readers and
# writers apart, so sim_node may see this node's link_forces writer first) still gets that
# state, which the first tick's answer needs.
LOCK_STEP_STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_TOPICS = ('joint_states', 'head_pose', 'head_twist')
# States of this many stamps wait for the rest of their messages; older ones are dropped.
KEPT_STAMPS = 50

TOPICS = (
    TopicSpec('joint_states', JointState, STATE_QOS, SUBSCRIBES,
              'the joints of the state the controller sees (the three state topics in '
              'lock_step: transient-local, so that the first state is not missed)'),
    TopicSpec('head_pose', PoseStamped, STATE_QOS, SUBSCRIBES, 'the head of that state'),
    TopicSpec('head_twist', TwistStamped, STATE_QOS, SUBSCRIBES,
              "the head's velocity in that state"),
    TopicSpec('/clock', Clock, LOCK_STEP_CLOCK_QOS, SUBSCRIBES,
              "the lock-step simulator's ticks, each answered once", 'lock_step'),
    TopicSpec('link_forces', Float64MultiArray, COMMAND_QOS, PUBLISHES,
              "the controller's N forces (in lock_step: each tick's, labelled links@<tick "
              "ns>); after a bad return the last good command (zero before the first)"),
    PARAMETERS_RECORD,
)

PARAMETERS = [
    ParameterSpec('controller', 'the controller, module:Class or path.py:Class (a '
                  'multileg_ros.core.controllers.Controller); its parameters become this '
                  "node's parameters", read_only=True),
    ParameterSpec('n_links', 'number of links N (one force each)', 2, 100000, read_only=True),
    ParameterSpec('integration_step', "sim_node's RK4 step [s]: the command period must be a "
                  'whole number of them', 0.0, 1.0, exclusive_minimum=True, read_only=True),
    ParameterSpec('max_force', "the max_force of the sim_node this controller drives: a "
                  'command beyond it is not sent', 0.0, 1e12, exclusive_minimum=True,
                  read_only=True),
    ParameterSpec('lock_step', 'answer each /clock tick of a lock-step sim_node with the '
                  'command for the state of that tick', read_only=True),
]


class ControllerNode(Node):
    """Feeds the body's state to a controller and publishes its commands."""

    NODE_NAME = NODE_NAME

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        values = node_parameters.declare(self, NODE_NAME, PARAMETERS)
        self.controller = load_controller(values['controller'], values['n_links'])
        steps = steps_per_command(self.controller, values['integration_step'])
        self.period_ns = int(round(self.controller.command_period * 1e9))
        self.max_force = values['max_force']
        controller_values = self._declare_controller_parameters()
        self.states = {}
        self.last_good = [0.0] * values['n_links']
        self.bad_returns = 0
        self.answered = None  # (tick, forces) of the last tick answered
        self.last_stamp_used = None
        self.command_msg = Float64MultiArray()
        state_qos = LOCK_STEP_STATE_QOS if values['lock_step'] else STATE_QOS
        for name in STATE_TOPICS:
            replace(topic_named(TOPICS, name), qos=state_qos).subscribe(
                self, lambda msg, topic=name: self._on_state(topic, msg))
        publishers = create_publishers(self, TOPICS)
        self.publisher = publishers['link_forces']
        self.record = ParametersRecord(self, NODE_NAME, {**values, **controller_values},
                                       publishers[records.TOPIC])
        self.lock_step = values['lock_step']
        if self.lock_step:
            self.pending_tick_ns = None
            self.skip_warned = False
            topic_named(TOPICS, '/clock').subscribe(self, self._on_clock, raw=True)
            self.timer = self.create_timer(0.01, self._answer_pending, clock=STEADY_CLOCK)
        else:
            self.timer = self.create_timer(self.controller.command_period, self._on_timer)
        self.get_logger().info(
            f'{self.controller.name} for {values["n_links"]} links, a command every '
            f'{self.controller.command_period:g} s ({steps} steps of '
            f'{values["integration_step"]:g} s)' + (', lock-step' if self.lock_step else ''))

    # -- the controller's parameters ----------------------------------------------------------
    def _declare_controller_parameters(self):
        """The controller's parameters as node parameters (``-p name:=value`` at start,
        ``ros2 param set`` later), its class's defaults as theirs; returns their values."""
        controller = self.controller
        specs = [ParameterSpec(name, f'{controller.name} parameter')
                 for name in controller.parameters]
        values = node_parameters.declare(
            self, NODE_NAME, specs, on_change=self._on_controller_parameters,
            defaults={name: float(value) for name, value in controller.parameters.items()})
        for name, value in values.items():
            setattr(controller, name, float(value))
        controller.reset()
        return values

    def _on_controller_parameters(self, parameters):
        self.record.changed(parameters)
        for parameter in parameters:
            if parameter.name in self.controller.parameters:
                setattr(self.controller, parameter.name, float(parameter.value))
                self.get_logger().info(f'{parameter.name} = {parameter.value:g}')

    # -- states -------------------------------------------------------------------------------
    def _on_state(self, topic, msg):
        stamp = conversions.time_ns_of(msg.header.stamp)
        if self.answered is not None and stamp < self.answered[0]:
            # Every state before the tick answered is in (each topic arrives in order): this
            # one is of a run started again (a reset), and the states after it are the old
            # run's, which would otherwise crowd it out of the kept stamps.
            self._forget_states_after(stamp)
        self.states.setdefault(stamp, {})[topic] = msg
        if len(self.states) > KEPT_STAMPS:
            del self.states[min(self.states)]
        if self.lock_step:
            self._answer_pending()

    def _complete_state(self, stamp, time):
        """The state stamped ``stamp`` as the controller sees it at ``time`` [s], once all
        of its messages are in, else ``None``."""
        messages = self.states.get(stamp)
        if messages is None or len(messages) < len(STATE_TOPICS):
            return None
        return conversions.body_state(time, messages['joint_states'], messages['head_pose'],
                                      messages['head_twist'])

    def _command_time(self, stamp):
        """The command instant ``k * command_period`` of a stamp, as offline runs have it."""
        return round(stamp / self.period_ns) * self.controller.command_period

    # -- commands -----------------------------------------------------------------------------
    def _command(self, state):
        try:
            forces = checked_command(self.controller, state.time, state, self.max_force)
        except ControllerError as error:
            self.bad_returns += 1
            self.get_logger().warning(f'{error}; keeping the last good command '
                                      f'({self.bad_returns} bad so far)',
                                      throttle_duration_sec=1.0)
            return self.last_good
        self.last_good = forces
        return forces

    def _publish(self, forces, answers_ns=None):
        self.publisher.publish(conversions.forces_msg(forces, self.command_msg, answers_ns))

    def _on_clock(self, raw):
        tick = conversions.clock_time_ns_from_serialized(raw)
        if self.answered is not None and tick < self.answered[0]:
            self._start_again(tick)
        self.pending_tick_ns = tick
        self._answer_pending()

    def _start_again(self, tick):
        """The simulator went back in time (a reset): the controller starts again, and the
        states stamped after the new time (the old run's) are dropped."""
        self.controller.reset()
        self.answered = None
        self.last_good = [0.0] * len(self.last_good)
        self._forget_states_after(tick)
        self.get_logger().info(f'the simulator went back to t = {tick * 1e-9:g} s: '
                               f'{self.controller.name} starts again')

    def _forget_states_after(self, stamp):
        for later in [kept for kept in self.states if kept > stamp]:
            del self.states[later]

    def _answer_pending(self):
        """Answer the awaited tick: on a command instant with the controller's command for
        the state of that tick, once its messages are all in; between command instants (a
        simulator that asks every few steps) with the command held."""
        tick = self.pending_tick_ns
        last = None if self.answered is None else self.answered[0]
        if tick is None or not may_answer(self.publisher, tick, last):
            return
        if last == tick:
            # Asked again: the same answer, the controller not called twice for one instant.
            self.pending_tick_ns = None
            self._publish(self.answered[1], tick)
            return
        if tick % self.period_ns:
            forces = self.last_good if self.answered is None else self.answered[1]
        else:
            state = self._complete_state(tick, self._command_time(tick))
            if state is None:
                return
            forces = self._command(state)
        self._check_no_instant_skipped(tick)
        self.pending_tick_ns = None
        self.answered = (tick, forces)
        self._publish(forces, tick)

    def _check_no_instant_skipped(self, tick):
        previous = self.answered[0] if self.answered is not None else None
        if previous is None or self.skip_warned or tick <= previous:
            return
        if tick // self.period_ns - previous // self.period_ns > (tick % self.period_ns == 0):
            self.skip_warned = True
            self.get_logger().warning(
                f'the ticks {previous} and {tick} ns skip a command instant of '
                f'{self.controller.command_period:g} s: sim_node\'s steps_per_command x '
                'integration_step must divide the command period')

    def _on_timer(self):
        """Free running: a command from the newest complete state not yet used, at the time
        of its stamp."""
        for stamp in sorted(self.states, reverse=True):
            if stamp == self.last_stamp_used:
                return
            state = self._complete_state(stamp, stamp * 1e-9)
            if state is not None:
                self.last_stamp_used = stamp
                self._publish(self._command(state))
                return


def main(args=None):
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
