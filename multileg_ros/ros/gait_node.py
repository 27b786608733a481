"""gait_node: publishes the per-link force commands of a gait on ``link_forces``."""

import math

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from multileg_ros.ros import conversions, node_parameters
from multileg_ros.core import gaits
from multileg_ros.ros import records
from multileg_ros.ros.interfaces import (create_publishers, PARAMETERS_RECORD, ParametersRecord,
                                         PUBLISHES, SUBSCRIBES, topic_named, TopicSpec)
from multileg_ros.ros.node_main import may_answer, run_node, STEADY_CLOCK
from multileg_ros.ros.node_parameters import ParameterSpec

NODE_NAME = 'gait_node'
# Transient-local: a recorder whose reader matches a moment late still gets the first commands.
COMMAND_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
LOCK_STEP_CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
TOPICS = (
    TopicSpec('link_forces', Float64MultiArray, COMMAND_QOS, PUBLISHES,
              'the N leg forces of the gait at the node clock\'s time (in lock_step: at each '
              '/clock tick, labelled links@<tick ns>)'),
    TopicSpec('/clock', Clock, LOCK_STEP_CLOCK_QOS, SUBSCRIBES,
              "the lock-step simulator's ticks, each answered once", 'lock_step'),
    PARAMETERS_RECORD,
)
WAVE_FIELDS = ('amplitude', 'offset', 'period', 'phase_lag')
CLOCK_CHECK_PERIOD = 0.5

PARAMETERS = [
    ParameterSpec('gait', 'force pattern; switching keeps the phase of the wave',
                  choices=gaits.GAIT_NAMES),
    ParameterSpec('n_links', 'number of links N (one force each)', 2, 100000, read_only=True),
    ParameterSpec('amplitude', 'amplitude of the force wave (ignored by constant); amplitude + '
                  '|offset| at most max_force', 0.0, gaits.MAX_FORCE),
    ParameterSpec('offset', 'mean force on each link', -gaits.MAX_FORCE, gaits.MAX_FORCE),
    ParameterSpec('period', 'period of the force wave [s]', 0.0, 1e9, exclusive_minimum=True),
    ParameterSpec('phase_lag', 'phase difference between neighbouring links [rad]; its sign '
                  'comes from the gait', 0.0, math.pi),
    ParameterSpec('publish_rate', 'commands per second of the node clock (ignored in '
                  'lock_step)', 0.0, 1e6, exclusive_minimum=True, read_only=True),
    ParameterSpec('max_force', 'the max_force of the sim_node this gait drives: a gait whose '
                  'peak force amplitude + |offset| exceeds it is refused', 0.0, gaits.MAX_FORCE,
                  exclusive_minimum=True, read_only=True),
    ParameterSpec('lock_step', 'answer each /clock tick of a lock-step sim_node with the '
                  'command for that time', read_only=True),
]


def gait_from_values(values):
    return gaits.make_gait(values['gait'], *(values[field] for field in WAVE_FIELDS))


def check_parameters(values):
    try:
        gait = gait_from_values(values)
    except ValueError as error:
        return str(error)
    if gait.peak_force > values['max_force']:
        amplitude = f'amplitude {gait.amplitude:g} + ' if gait.amplitude else ''
        return (f'{amplitude}|offset| {abs(gait.offset):g} = peak force {gait.peak_force:g} '
                f'exceeds max_force {values["max_force"]:g}')
    return None


class GaitNode(Node):
    """Evaluates the gait at the node clock's time and publishes ``link_forces``."""

    NODE_NAME = NODE_NAME

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        values = node_parameters.declare(self, NODE_NAME, PARAMETERS, check_parameters,
                                         self._on_parameters_set)
        self.n_links = values['n_links']
        self._use_gait(gait_from_values(values))
        # The compiled wave is loaded (on a first start, compiled) now rather than in the first
        # answer, which a lock-step sim_node would otherwise ask for again.
        self.forces_at(0.0)
        publishers = create_publishers(self, TOPICS)
        self.publisher = publishers['link_forces']
        self.record = ParametersRecord(self, NODE_NAME, values, publishers[records.TOPIC])
        self.command_msg = Float64MultiArray()
        self.published = 0
        if values['lock_step']:
            self.pending_clock_ns = None
            self.answered_ns = None  # the time of the last tick answered
            topic_named(TOPICS, '/clock').subscribe(self, self._on_clock, raw=True)
            self.timer = self.create_timer(0.01, self._answer_pending, clock=STEADY_CLOCK)
        else:
            self.timer = self.create_timer(1.0 / values['publish_rate'], self._on_timer)
            if not self.get_parameter('use_sim_time').value:
                self.clock_check = self.create_timer(CLOCK_CHECK_PERIOD, self._check_clock,
                                                     clock=STEADY_CLOCK)
        self.get_logger().info(f'{self.gait.name} gait for {self.n_links} links'
                               + (', lock-step' if values['lock_step'] else ''))

    def _on_parameters_set(self, parameters):
        self.record.changed(parameters)
        changed = {parameter.name: parameter.value for parameter in parameters}
        if changed.keys() & {'gait', *WAVE_FIELDS}:
            values = {name: changed.get(name, self.get_parameter(name).value)
                      for name in ('gait', 'max_force') + WAVE_FIELDS}
            self._use_gait(gait_from_values(values))
            self.get_logger().info(f'switched to the {self.gait.name} gait')

    def _use_gait(self, gait):
        """Drive the commands with ``gait`` from now on."""
        self.gait = gait
        self.forces_at = gait.sampler(self.n_links)

    def publish_at(self, time_ns, answers=False):
        """Publish the command for ``time_ns``; ``answers``: naming it as the answer to the
        lock-step tick of that time."""
        forces = self.forces_at(time_ns * 1e-9)
        self.publisher.publish(conversions.forces_msg(
            forces, self.command_msg, answers_ns=time_ns if answers else None))
        self.published += 1

    def _check_clock(self):
        """Warn once when a /clock is published while this gait runs on wall time."""
        if self.count_publishers('/clock') == 0:
            return
        self.clock_check.cancel()
        self.get_logger().warning(
            'a /clock is published but gait_node runs on wall time (use_sim_time false): the '
            "wave's period in simulated time is scaled by the simulator's real-time factor; "
            'start gait_node with use_sim_time:=true')

    def _on_timer(self):
        self.publish_at(self.get_clock().now().nanoseconds)

    def _on_clock(self, raw):
        self.pending_clock_ns = conversions.clock_time_ns_from_serialized(raw)
        self._answer_pending()

    def _answer_pending(self):
        """Answer each clock tick once a subscriber of link_forces has matched
        (:func:`~multileg_ros.ros.node_main.may_answer`)."""
        time_ns = self.pending_clock_ns
        if time_ns is None or not may_answer(self.publisher, time_ns, self.answered_ns):
            return
        self.pending_clock_ns = None
        self.answered_ns = time_ns
        self.publish_at(time_ns, answers=True)


def main(args=None):
    return run_node(GaitNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
