"""sim_node: integrates the chain at a fixed step and publishes its state."""

import math
import time as time_module

from rclpy.node import Node
from rclpy.task import Future
from rclpy.qos import (DurabilityPolicy, qos_check_compatible, QoSCompatibility, QoSProfile,
                       ReliabilityPolicy)
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from multileg_ros.ros import conversions, node_parameters
from multileg_ros.core.gaits import GAIT_NAMES, make_gait
from multileg_ros.core.model import ChainParameters, GROUND_MODELS
from multileg_ros.ros import records
from multileg_ros.ros.interfaces import (create_publishers, PARAMETERS_RECORD, ParametersRecord,
                                         PUBLISHES, ServiceSpec, SUBSCRIBES, topic_named,
                                         TopicSpec)
from multileg_ros.ros.node_main import (PolledCallbackGroup, PUBLISH_REFUSED, PublishRefused,
                                        run_node, STEADY_CLOCK, take_held)
from multileg_ros.ros.node_parameters import ParameterSpec
from multileg_ros.ros.urdf import chain_urdf, joint_names, link_names
from multileg_ros.core.stepped_body import ChainSimulator
from multileg_ros.core.time_rule import time_roles
from multileg_ros.core.run_schedule import Event, LOCK_STEP_RETRY_WALL, rate_problem, RunSchedule

try:  # no wheel provides tf2_msgs: `multileg interfaces build` makes it in a venv
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None
try:  # likewise simulation_interfaces
    from multileg_ros.ros import simulation_services
except ImportError:
    simulation_services = None

NODE_NAME = 'sim_node'
# Transient-local: a recorder whose reader matches a moment late still gets the first states.
STATE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The newest command is the one that counts: a reader of depth 1.
COMMAND_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
# A late subscriber (a lock-step gait_node) still gets the current time.  Deeper than one:
# in lock-step the next tick follows the gait's answer at once, and a reliable writer keeps
# only its depth of ticks for a reader that has not acknowledged them yet (a busy recorder).
CLOCK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
# As robot_state_publisher offers it: every later subscriber gets the description.
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
# As tf2_ros's TransformBroadcaster offers /tf.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# As fast as possible, one timer callback runs this long [s] before commands and services
# get their turn.
FAST_SLICE_WALL = 0.005

OWNS_TIME = 'lock_step, publish_clock or a real_time_factor other than 1'
TOPICS = (
    TopicSpec('joint_states', JointState, STATE_QOS, PUBLISHES,
              'joint angles phi_i [rad], their rates [rad/s] and spring + damper torques '
              '(effort), joints joint1 ... joint{N-1}, at publish_rate'),
    TopicSpec('head_pose', PoseStamped, STATE_QOS, PUBLISHES,
              'head point (x_h, y_h) and head link yaw theta_1, in frame_id'),
    TopicSpec('head_twist', TwistStamped, STATE_QOS, PUBLISHES,
              'head point velocity and head link yaw rate, in frame_id'),
    TopicSpec('applied_forces', JointState, STATE_QOS, PUBLISHES,
              'leg force held on each link from its stamp on (effort, links link1 ... linkN)'),
    TopicSpec('body_markers', MarkerArray, 10, PUBLISHES,
              'the links as a line strip and the joints as spheres, for RViz',
              'marker_rate > 0'),
    TopicSpec('head_path', Path, 1, PUBLISHES,
              "the head's last head_path_poses poses, oldest first, with each body_markers",
              'marker_rate > 0 and head_path_poses > 0'),
    TopicSpec('/tf', TFMessage, TF_QOS, PUBLISHES,
              'the transform frame_id -> link1 (the head link): the head pose, with each '
              'state', 'publish_tf, where tf2_msgs is installed'),
    TopicSpec('robot_description', String, DESCRIPTION_QOS, PUBLISHES,
              "the chain's URDF, once at start"),
    TopicSpec('/clock', Clock, CLOCK_QOS, PUBLISHES, 'simulated time, at every publish instant '
              '(in lock_step: every command period, the tick a gait answers)', OWNS_TIME),
    PARAMETERS_RECORD,
    TopicSpec('link_forces', Float64MultiArray, COMMAND_QOS, SUBSCRIBES,
              'the N leg forces to hold; a command of the wrong length, non-finite or beyond '
              'max_force is refused and counted'),
)
SERVICES = (
    ServiceSpec('~/reset', Trigger, 'back to the initial state at time zero (perturbation '
                'drawn again from seed); the same reset as ~/reset_simulation ALL'),
    ServiceSpec('~/pause', SetBool, 'true: hold the integration (time stops); false: go on; '
                'the same as ~/set_simulation_state PAUSED and PLAYING'),
)
# Where simulation_interfaces imports: ROS 2's simulator standard besides.
STANDARD_SERVICES = simulation_services.SERVICES if simulation_services else ()
STANDARD_ACTIONS = simulation_services.ACTIONS if simulation_services else ()
# /tf and head_path go only to readers, counted at most this often [s], not at each state (a
# count takes a few microseconds).
READER_CHECK_WALL = 0.01
# The events of an instant besides its state, markers and tick.
_RARE_EVENTS = (Event.FORCES_TIMED_OUT | Event.FAILED | Event.FELL_BEHIND | Event.PROGRESS
                | Event.END | Event.FINISHED)._value_
# After answering QUITTING, sim_node ends this many wall seconds later (the answer goes out).
QUIT_DELAY_WALL = 0.2
RUN_TOPICS = ('joint_states', 'head_pose', 'head_twist', 'applied_forces', 'link_forces',
              '/clock')
_MODEL = 'model parameter (dimensionless, read-only): '
PARAMETERS = [
    ParameterSpec('n_links', _MODEL + 'number of links N', 2, 100000, read_only=True),
    ParameterSpec('mass', _MODEL + 'mass of each link', 0.0, exclusive_minimum=True,
                  read_only=True),
    ParameterSpec('yaw_inertia', _MODEL + 'yaw moment of inertia of each link', 0.0,
                  exclusive_minimum=True, read_only=True),
    ParameterSpec('link_length', _MODEL + 'length of each link', 0.0, exclusive_minimum=True,
                  read_only=True),
    ParameterSpec('spring_stiffness', _MODEL + 'rotary spring constant k', 0.0,
                  read_only=True),
    ParameterSpec('damper_coefficient', _MODEL + 'rotary damper constant d', 0.0,
                  read_only=True),
    ParameterSpec('drag_along', _MODEL + 'viscous drag along the link c_x', 0.0,
                  read_only=True),
    ParameterSpec('drag_across', _MODEL + 'viscous drag across the link c_y', 0.0,
                  read_only=True),
    ParameterSpec('ground_model', _MODEL + 'viscous (drag alone) or stance_legs (one leg per '
                  'link, standing while its wave of the stance schedule is above its mean)',
                  choices=GROUND_MODELS, read_only=True),
    ParameterSpec('leg_stiffness', _MODEL + 'stance leg spring across the link k_leg (needs '
                  'stance_legs)', 0.0, read_only=True),
    ParameterSpec('leg_damping', _MODEL + 'stance leg damper across the link d_leg (needs '
                  'stance_legs)', 0.0, read_only=True),
    ParameterSpec('stance_gait', 'with stance_legs: the gait whose wave decides the stance '
                  '(the gait that drives the body)', choices=GAIT_NAMES, read_only=True),
    ParameterSpec('stance_period', 'with stance_legs: period of that wave [s]', 0.0, 1e9,
                  exclusive_minimum=True, read_only=True),
    ParameterSpec('stance_phase_lag', "with stance_legs: that wave's phase lag between "
                  'neighbouring links [rad], a magnitude the gait signs', 0.0, math.pi,
                  read_only=True),
    ParameterSpec('integration_step', 'RK4 step [s], a whole number of nanoseconds', 0.0,
                  1.0, exclusive_minimum=True, read_only=True),
    ParameterSpec('publish_rate', 'state messages per simulated second; 1/(rate*step) must '
                  'be a whole number', 0.0, 1e6, exclusive_minimum=True, read_only=True),
    ParameterSpec('marker_rate', 'MarkerArray messages per simulated second (0: none)', 0.0,
                  1e6, read_only=True),
    ParameterSpec('initial_angle', 'yaw of every link at start and on reset [rad]', -math.pi,
                  math.pi),
    ParameterSpec('perturbation', 'std. dev. of the seeded joint-angle perturbation [rad], '
                  'applied at start and on reset', 0.0, 1.0),
    ParameterSpec('seed', 'seed of the perturbation', 0, 2 ** 31 - 1),
    ParameterSpec('max_force', 'largest force on one link [model units] a link_forces command '
                  'may hold; a command beyond it is refused, naming the link', 0.0, 1e12,
                  exclusive_minimum=True),
    ParameterSpec('command_timeout', 'simulated seconds without link_forces before the force '
                  'falls back to zero', 0.0, 1e9, exclusive_minimum=True),
    ParameterSpec('duration', 'simulated seconds to run before the node exits (0: forever)',
                  0.0, 1e12, read_only=True),
    ParameterSpec('real_time_factor', 'simulated seconds per wall second (0: as fast as '
                  'possible)', 0.0, 1e6, read_only=True),
    ParameterSpec('lock_step', 'advance steps_per_command steps per link_forces command, '
                  'waiting for it', read_only=True),
    ParameterSpec('steps_per_command', 'integration steps per command period in lock_step', 1,
                  1000000, read_only=True),
    ParameterSpec('wait_for_subscribers', 'hold the start until each of wait_for_topics has '
                  'this many subscribers besides sim_node (and, on /clock, the gait), e.g. a '
                  'recorder; in lock_step, also until a gait publishes link_forces', 0, 1000,
                  read_only=True),
    ParameterSpec('wait_for_topics', 'the topics wait_for_subscribers applies to (/clock only '
                  'when sim_node publishes it, link_forces once a gait publishes it)',
                  read_only=True, choices=RUN_TOPICS),
    ParameterSpec('publish_clock', 'publish /clock even at real_time_factor 1',
                  read_only=True),
    ParameterSpec('frame_id', 'world frame of head_pose, head_twist, markers, head_path and '
                  'the parent of link1 on /tf (REP-105: odom)', read_only=True),
    ParameterSpec('publish_tf', 'broadcast frame_id -> link1 on /tf with each state (where '
                  'tf2_msgs is installed)', read_only=True),
    ParameterSpec('head_path_poses', "poses of the head's path on head_path, one per "
                  'body_markers (0: no head_path)', 0, 1000000, read_only=True),
]


class ReadersSeen:
    """Whether ``publisher`` has a reader, asked of the middleware at most every
    ``READER_CHECK_WALL`` seconds of ``clock`` (for a volatile topic, whose late reader gets
    nothing from before it matched anyway)."""

    def __init__(self, publisher, clock=time_module.monotonic):
        self.publisher = publisher
        self.clock = clock
        self.seen = False
        self.next_check = -math.inf

    def __call__(self):
        now = self.clock()
        if now >= self.next_check:
            self.seen = self.publisher.get_subscription_count() > 0
            self.next_check = now + READER_CHECK_WALL
        return self.seen


def check_parameters(values):
    """Cross-field checks of sim_node's parameters; returns the reason for refusal or ``None``."""
    try:
        ChainParameters(**{name: values[name] for name in ChainParameters.names()})
    except ValueError as error:
        return str(error)
    step = values['integration_step']
    if abs(round(step * 1e9) - step * 1e9) > 1e-3:
        return f'integration_step {step:g} s is not a whole number of nanoseconds'
    if values['head_path_poses'] == 1:
        return 'head_path_poses 1: a path holds at least 2 poses (0: no head_path)'
    return rate_problem(step, values['publish_rate'], values['marker_rate'], 'integration_step')


def stance_schedule(values):
    """The gait whose wave decides a ``stance_legs`` body's stance, ``None`` for the viscous
    ground."""
    if values['ground_model'] != 'stance_legs':
        return None
    return make_gait(values['stance_gait'], period=values['stance_period'],
                     phase_lag=values['stance_phase_lag'])


class SimNode(Node):
    """Integrates the body, publishes joint_states, head_pose, head_twist, markers, /clock
    and its robot_description."""

    NODE_NAME = NODE_NAME

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        values = node_parameters.declare(self, NODE_NAME, PARAMETERS, check_parameters,
                                         self._on_parameters_set)
        self.max_force = values['max_force']
        params = ChainParameters(**{name: values[name] for name in ChainParameters.names()})
        self.sim = ChainSimulator(params, values['integration_step'], values['initial_angle'],
                                  values['perturbation'], values['seed'],
                                  stance_schedule(values))
        self.schedule = RunSchedule(
            self.sim, values['publish_rate'], values['marker_rate'], values['duration'],
            values['command_timeout'], values['real_time_factor'], values['lock_step'],
            values['steps_per_command'])
        self.lock_step = values['lock_step']
        # The launcher decides lock-step; sim_node on its own at 0 runs as fast as possible.
        self.owns_time = time_roles(values['real_time_factor'], self.lock_step,
                                    publish_clock=values['publish_clock'],
                                    driven=False).sim_publishes_clock
        self.joint_names = joint_names(params.n_links)
        self.frame_id = values['frame_id']

        left_out = [] if self.owns_time else ['/clock']
        self.tf_bytes = None
        if values['publish_tf'] and TFMessage is None:
            left_out.append('/tf')
            self.get_logger().info('tf2_msgs is not installed: no /tf (in a virtual environment '
                                   '`multileg interfaces build` builds it; on a ROS install '
                                   'apt install ros-$ROS_DISTRO-tf2-msgs)')
        elif not values['publish_tf']:
            left_out.append('/tf')
        else:
            self.tf_bytes = conversions.head_transform_serializer(self.frame_id,
                                                                  link_names(params.n_links)[0])
        self.path_bytes = None
        if values['head_path_poses'] > 0 and values['marker_rate'] > 0:
            self.path_bytes = conversions.HeadPathSerializer(values['head_path_poses'],
                                                             self.frame_id)
        else:
            left_out.append('head_path')
        publishers = create_publishers(self, TOPICS, left_out)
        self.tf_pub, self.path_pub = publishers.get('/tf'), publishers.get('head_path')
        self.tf_readers, self.path_readers = (ReadersSeen(publisher) if publisher else None
                                              for publisher in (self.tf_pub, self.path_pub))
        self.joint_pub, self.pose_pub, self.twist_pub, self.applied_pub, self.marker_pub = (
            publishers[name] for name in ('joint_states', 'head_pose', 'head_twist',
                                          'applied_forces', 'body_markers'))
        publishers['robot_description'].publish(String(data=chain_urdf(params)))
        self.description_pub = publishers['robot_description']
        self.record = ParametersRecord(self, NODE_NAME, values, publishers[records.TOPIC])
        self.clock_pub = publishers.get('/clock')
        # One message per topic, serialized once; before each publish its stamps and numbers
        # are rewritten in the bytes (no Python object per joint or marker point); the joints
        # and the head's pose and twist are written straight into their messages.
        self.joint_bytes = conversions.joint_state_serializer(self.joint_names)
        self.joint_fields = self.joint_bytes.fields()  # position, velocity, effort
        self.link_names = link_names(params.n_links)
        self.applied_bytes = conversions.joint_state_serializer(self.link_names, ('effort',))
        self.applied_effort = self.applied_bytes.field('effort')
        self.marker_bytes = conversions.body_markers_serializer(params.n_links + 1,
                                                                self.frame_id)
        self.pose_bytes = conversions.head_pose_serializer(self.frame_id)
        self.twist_bytes = conversions.head_twist_serializer(self.frame_id)
        self.head_pose_fields = self.pose_bytes.fields()  # position, orientation
        self.head_twist_fields = self.twist_bytes.fields()  # linear, angular
        self.clock_bytes = conversions.clock_serializer()
        # Serialized commands: a callback costs the same whatever a sender puts in them.  In
        # lock-step a command drives the next steps at once; otherwise the executor never
        # wakes for one: each tick takes the newest from the reader (of depth 1), so a flood
        # of commands costs the node nothing.
        self.command_sub = topic_named(TOPICS, 'link_forces').subscribe(
            self, self._on_command, raw=True,
            callback_group=None if self.lock_step else PolledCallbackGroup())
        self.pending_command = None
        handlers = {'~/reset': self._on_reset, '~/pause': self._on_pause}
        for service in SERVICES:
            service.serve(self, handlers[service.name])
        self.stopped = False
        self.quit_requested = False
        self.steps_future = None
        self.steps_before_start = 0
        if simulation_services is None:
            self.get_logger().info(
                'simulation_interfaces is not installed: only ~/reset and ~/pause are served '
                '(in a virtual environment `multileg interfaces build` builds it; on a ROS '
                'install apt install ros-$ROS_DISTRO-simulation-interfaces)')
            self.standard = None
        else:
            self.standard = simulation_services.SimulationServices(self)

        self.rejected_commands = 0
        self.accepted_commands = 0
        self.stale_answers = 0
        self.published_states = 0
        self.published_applied = 0
        self.published_clock = 0
        self.refused_messages = 0
        self.timer = None
        self.wall_origin_ns = None
        self.wait_for_subscribers = values['wait_for_subscribers']
        self.wait_for_topics = [topic for topic in values['wait_for_topics']
                                if topic != '/clock' or self.clock_pub is not None]
        if self.wait_for_subscribers > 0:
            self.get_logger().info(f'waiting for {self.wait_for_subscribers} subscriber(s) of '
                                   f'{", ".join(self.wait_for_topics)}')
        elif self.lock_step:
            self.get_logger().info('lock-step: waiting for a driver (a publisher of '
                                   'link_forces)')
        if self.wait_for_subscribers > 0 or self.lock_step:
            self.start_timer = self.create_timer(0.05, self._start_when_subscribed,
                                                 clock=STEADY_CLOCK)
        else:
            self._start()

    def _states_reach_every_reader(self):
        """Whether each state topic's writer has matched every reader of it discovered so
        far whose QoS it can serve: a controller must hear the first state, which is not
        published again when its tick is."""
        for publisher in (self.joint_pub, self.pose_pub, self.twist_pub):
            readers = [info for info in self.get_subscriptions_info_by_topic(publisher.topic_name)
                       if qos_check_compatible(publisher.qos_profile, info.qos_profile)[0]
                       != QoSCompatibility.ERROR]
            if publisher.get_subscription_count() < len(readers):
                return False
        return True

    def _start_when_subscribed(self):
        """Start once each awaited topic has its subscribers (a recorder), so that a
        recording holds every message from the first state on; in lock-step, once a driver
        publishes link_forces and the states reach every reader found."""
        gaits = {(info.node_namespace, info.node_name)
                 for info in self.get_publishers_info_by_topic('link_forces')}
        if self.lock_step and not (gaits and self._states_reach_every_reader()):
            return
        this_node = {(self.get_namespace(), self.get_name())}
        for topic in self.wait_for_topics:
            if topic == 'link_forces' and not gaits:
                continue  # a recorder subscribes once a gait publishes
            # A gait listens to /clock to follow the simulator: it is no recorder.
            own = this_node | gaits if topic == '/clock' else this_node
            others = [info for info in self.get_subscriptions_info_by_topic(topic)
                      if (info.node_namespace, info.node_name) not in own]
            if len(others) < self.wait_for_subscribers:
                return
        self.destroy_timer(self.start_timer)
        self._start()

    def _start(self):
        schedule, step = self.schedule, self.sim.step_size
        schedule.start()
        self.wall_origin_ns = time_module.time_ns()
        self._publish_state(markers=schedule.marker_every is not None)
        self._publish_applied_forces()
        if self.steps_before_start:
            steps, self.steps_before_start = self.steps_before_start, 0
            self._publish_due(schedule.step_paused(steps))
        if self.lock_step:
            self._await_command()
            self.timer = self.create_timer(LOCK_STEP_RETRY_WALL, self._repeat_clock,
                                           clock=STEADY_CLOCK)
            mode = f'lock-step: {schedule.steps_per_command} step(s) per link_forces command'
        elif schedule.real_time_factor == 0.0:
            self.timer = self.create_timer(0.0, self._run_fast, clock=STEADY_CLOCK)
            mode = 'as fast as possible'
        else:
            period = schedule.publish_every * step / schedule.real_time_factor
            self.timer = self.create_timer(period, self._run_paced, clock=STEADY_CLOCK)
            mode = f'real-time factor {schedule.real_time_factor:g}'
        self.get_logger().info(
            f'simulating N={self.sim.params.n_links} links, step {step:g} s, publishing every '
            f'{schedule.publish_every} steps, {mode}'
            + (', publishing /clock' if self.owns_time else ''))

    def _stamp_ns(self):
        if self.owns_time:
            return self.sim.time_ns
        return self.wall_origin_ns + self.sim.time_ns

    # -- events to messages -----------------------------------------------------------------
    def _advance(self, n_steps):
        """Advance up to ``n_steps`` steps, publishing what falls due on the way."""
        self._publish_due(self.schedule.steps(n_steps))

    def _publish_due(self, dues, record=None):
        """Turn the events of a stretch of the run into messages and log lines; ``record``
        (:meth:`_applied_forces_record`), the force held over it, goes out after the tick
        that ends it, which a lock-step gait answers meanwhile."""
        sim, schedule = self.sim, self.schedule
        for due in dues:
            # Most instants are a state and, in lock-step, a tick: the rest is tested once.
            rare = due.bits & _RARE_EVENTS
            if rare:
                if record is not None and (Event.FORCES_TIMED_OUT in due
                                           or Event.FINISHED in due):
                    self._publish_applied_forces(record)
                    record = None
                if Event.FORCES_TIMED_OUT in due:
                    self._publish_applied_forces()
                    waited = (due.step_index - schedule.last_command_step) * sim.step_size
                    self.get_logger().warning(
                        f'no link_forces for {waited:.3g} s (command_timeout); force set to '
                        'zero')
                if Event.FAILED in due:
                    self.get_logger().error(
                        f'state became non-finite at t = {sim.time:.6g} s (first '
                        f'{sim.failed_coordinate()}); integration stopped, the last finite '
                        'state is kept (call ~/reset to start again)')
                if Event.FELL_BEHIND in due:
                    self.get_logger().warning(
                        f'cannot keep real-time factor {schedule.real_time_factor:g}: '
                        f'{due.steps_behind} steps behind, skipping ahead',
                        throttle_duration_sec=5.0)
            if Event.COMMAND_DUE in due:
                # Asked before the states go out: the gait node computes the command
                # meanwhile.
                self._publish_clock()
                if record is not None:
                    self._publish_applied_forces(record)
                    record = None
            if Event.STATE in due:
                self._publish_state(markers=Event.MARKERS in due)
            if rare:
                if Event.PROGRESS in due:
                    self.get_logger().info(f'progress {10 * (schedule.next_progress - 1)} % '
                                           f'(t = {sim.time:g} s)')
                if Event.END in due:
                    self.get_logger().info(f'reached duration {sim.time:g} s after '
                                           f'publishing {self.published_states} states; '
                                           'stopping')
                if Event.FINISHED in due:
                    self._finish()
        if record is not None:
            self._publish_applied_forces(record)
        self._settle_steps()

    def _finish(self):
        """End of the run: say what was published, for a check of a recording."""
        clock = f', /clock {self.published_clock}' if self.clock_pub is not None else ''
        self.get_logger().info(
            f'published joint_states, head_pose, head_twist {self.published_states} each, '
            f'applied_forces {self.published_applied}{clock}; link_forces taken '
            f'{self.accepted_commands}, rejected {self.rejected_commands}'
            + (f'; ticks asked again {self.schedule.asked_again}, answers to an earlier tick '
               f'ignored {self.stale_answers}' if self.lock_step else '')
            + (f'; messages {PUBLISH_REFUSED} {self.refused_messages}'
               if self.refused_messages else ''))

    @property
    def finished(self):
        return self.schedule.finished or self.quit_requested

    def _repeat_clock(self):
        """Publish the awaited time again when no command came for it (a lost first answer)."""
        events = self.schedule.retry()
        if Event.COMMAND_DUE in events:
            self._publish_clock()
        elif Event.FINISHED in events:
            self._finish()

    def _run_fast(self):
        """As fast as possible: publish intervals back to back for a slice of wall time, so
        that the executor's cost per callback is paid once per slice, not per interval."""
        self._apply_pending_command()
        self._publish_due(self.schedule.fast(FAST_SLICE_WALL))

    def _run_paced(self):
        self._apply_pending_command()
        self._publish_due(self.schedule.paced())

    # -- callbacks --------------------------------------------------------------------------
    def _on_command(self, raw):
        """A serialized link_forces command dispatched by the executor: in lock-step it drives
        the next steps at once; otherwise (an executor that ignores the polled group) the
        newest one is kept for the next tick."""
        if self.lock_step:
            self._apply_command(raw)
        else:
            self.pending_command = raw

    def _apply_pending_command(self):
        """At a tick: apply the newest command received since the last one."""
        raw, self.pending_command = self.pending_command, None
        held = list(take_held(self.command_sub, COMMAND_QOS.depth + 1))
        if held:
            raw = held[-1]
        if raw is not None:
            self._apply_command(raw)

    def _apply_command(self, raw):
        try:
            forces, answers_ns = conversions.command_from_serialized(
                raw, self.sim.params.n_links, self.max_force)
        except ValueError as error:
            self.rejected_commands += 1
            self.get_logger().warning(
                f'rejected link_forces command ({error}); {self.rejected_commands} rejected so '
                'far, keeping the last good command', throttle_duration_sec=1.0)
            return
        if self.lock_step and answers_ns is not None and answers_ns != self._stamp_ns():
            # A gait node answers every time it is asked: the second answer to a tick that
            # was asked for again comes after the first has driven it.
            self.stale_answers += 1
            return
        taken = self.schedule.take_command(forces)
        self.accepted_commands += 1
        record = self._applied_forces_record() if self.schedule.started else None
        # One event or none (enum.Flag's ``in`` costs a microsecond).
        if taken is Event.RESUMED:
            self.get_logger().info('link_forces resumed')
        if self.lock_step and taken is not Event.FINISHED:
            self._publish_due(self.schedule.command_steps(), record)
            return
        if record is not None:
            self._publish_applied_forces(record)
        if taken is Event.FINISHED:
            self._finish()

    def _on_parameters_set(self, parameters):
        self.record.changed(parameters)
        for parameter in parameters:
            if parameter.name == 'command_timeout':
                self.schedule.command_timeout = parameter.value
            elif parameter.name == 'max_force':
                self.max_force = parameter.value

    def _on_reset(self, request, response):
        self.reset()
        response.success = True
        response.message = self.reset_message(True, True)
        return response

    def _on_pause(self, request, response):
        problem = self.set_paused(request.data)
        response.success = problem is None
        response.message = problem or (f'{"paused" if self.schedule.paused else "running"} '
                                       f'at t = {self.sim.time:g} s')
        return response

    # -- the simulation's state, for ~/reset, ~/pause and the simulator standard ------------
    def simulation_state(self):
        """``simulation_interfaces`` SimulationState value: STOPPED, PAUSED or PLAYING (before
        the start too: the run plays once its subscribers are there)."""
        if self.stopped:
            return 0
        return 2 if self.schedule.paused else 1

    def set_paused(self, paused, stopped=False):
        """Hold the run (``paused``; ``stopped``: reset already, held at time 0) or let it go
        on; the reason it cannot, or ``None``."""
        if paused and self.stopped and not stopped:
            return 'a stopped simulation is played, not paused'
        if not paused and not self.schedule.started:
            self.stopped = False
            self.schedule.pause(False)
            return None
        self.stopped = stopped
        self.schedule.pause(paused)
        self._settle_steps()
        if not paused and self.lock_step and self.schedule.started:
            # The held command's steps that a pause interrupted go on at once.
            self._publish_due(self.schedule.command_steps())
        return None

    def reset(self, time=True, state=True):
        """Back to the initial state (``state``) at time 0 (``time``), as ``~/reset`` does with
        both; the initial state and its perturbation drawn from the current parameters.  In
        lock-step the command for the new time is asked for: a driver starts again."""
        self.schedule.reset(self.get_parameter('initial_angle').value,
                            self.get_parameter('perturbation').value,
                            self.get_parameter('seed').value, time=time, state=state)
        if time:
            self.wall_origin_ns = time_module.time_ns()
            if self.path_bytes is not None:
                self.path_bytes.clear()
        self._settle_steps()
        if not self.schedule.started:
            return
        self._publish_state(markers=self.schedule.marker_every is not None)
        self._publish_applied_forces()
        if self.lock_step:
            self._await_command(again=True)

    @staticmethod
    def reset_message(time, state):
        if time and state:
            return 'reset to the initial state at t = 0'
        return 'time reset to t = 0, the state kept' if time else (
            'reset to the initial state, the time kept')

    def quit(self):
        """End as on SIGINT, once the answer that asked for it has gone out."""
        self.quit_timer = self.create_timer(QUIT_DELAY_WALL, self._quit, clock=STEADY_CLOCK)

    def _quit(self):
        self.destroy_timer(self.quit_timer)
        self.quit_requested = True
        self.get_logger().info(f'quitting at t = {self.sim.time:g} s (simulation state '
                               'QUITTING)')
        self._finish()

    async def request_steps(self, n_steps, yield_turn=False):
        """While paused: take ``n_steps`` integration steps (in lock-step each command period
        waits for the driver's answer; before the start, they are taken from the start on);
        the reason the steps could not all be taken, or ``None``.  ``yield_turn``: let the
        executor take a turn after them (for a cancel)."""
        problem = None
        if n_steps > 0:
            future = Future(executor=self.executor)
            self.steps_future = future
            if self.schedule.started:
                self._publish_due(self.schedule.step_paused(n_steps))
            else:
                self.steps_before_start = n_steps
            problem = await future
        if yield_turn:
            await self.executor.create_task(lambda: None)
        return problem

    def _settle_steps(self):
        """Complete the stepping asked for once its steps are done, or can be done no more."""
        future, schedule = self.steps_future, self.schedule
        if future is None or self.steps_before_start:
            return
        if schedule.step_budget == 0 and (schedule.paused or schedule.finished):
            problem = None if not self.sim.failed else 'the state became non-finite'
        elif self.sim.failed:
            problem = 'the state became non-finite'
        elif schedule.finished or schedule.final_command_pending:
            problem = f'the run reached its duration at t = {self.sim.time:g} s'
        elif not schedule.paused:
            problem = 'the simulation was set playing'
        else:
            return
        self.steps_future = None
        schedule.step_budget = 0
        future.set_result(problem)

    def head_state(self):
        """``(time [ns], (x, y, yaw), (vx, vy, yaw rate))`` of the head now."""
        return self._stamp_ns(), self.sim.head_pose(), self.sim.head_velocity()

    def place_head(self, x, y, yaw, vx, vy, yaw_rate):
        """Move the body as a whole
        (:meth:`~multileg_ros.core.stepped_body.ChainSimulator.place_head`) and publish it."""
        self.sim.place_head(x, y, yaw, vx, vy, yaw_rate)
        if self.schedule.started:
            self._publish_state(markers=self.schedule.marker_every is not None)

    # -- output -----------------------------------------------------------------------------
    def _publish_state(self, markers):
        try:
            self._send_state(markers)
        except PublishRefused as error:
            self._refused('a state', error)
        else:
            self.published_states += 1

    def _send_state(self, markers):
        sim = self.sim
        stamp = self._stamp_ns()
        sim.state_readout(self.joint_fields, self.head_pose_fields, self.head_twist_fields)
        self.joint_pub.publish(self.joint_bytes.stamped(stamp))
        self.pose_pub.publish(self.pose_bytes.stamped(stamp))
        self.twist_pub.publish(self.twist_bytes.stamped(stamp))
        # /tf and head_path are volatile: with no reader a message would go nowhere.
        if self.tf_bytes is not None and self.tf_readers():
            self.tf_pub.publish(conversions.head_transform_bytes(self.tf_bytes, stamp,
                                                                 *sim.head_pose()))
        if markers:
            self.marker_pub.publish(conversions.body_markers_bytes(
                self.marker_bytes, stamp, sim.link_endpoints()))
            if self.path_bytes is not None:
                self.path_bytes.add(stamp, *sim.head_pose())
                if self.path_readers():
                    self.path_pub.publish(self.path_bytes.serialized())
        if not self.lock_step:
            self._publish_clock()

    def _refused(self, what, error):
        """A message the middleware would not take is lost, and the run goes on: one warning
        every few seconds, and the count in the closing line."""
        self.refused_messages += 1
        reason = str(error).split(', at ')[0]
        self.get_logger().warning(
            f'{PUBLISH_REFUSED} {what} at t = {self.sim.time:g} s ({reason}; a reader that has '
            'just gone?); the run goes on', throttle_duration_sec=5.0)

    def _applied_forces_record(self):
        """The force held from now on, stamped: the record that makes a bag's power exact."""
        self.applied_effort[:] = self.sim.forces
        return self.applied_bytes.stamped(self._stamp_ns())

    def _publish_applied_forces(self, record=None):
        """Publish ``record`` (``None``: :meth:`_applied_forces_record` of now)."""
        try:
            self.applied_pub.publish(self._applied_forces_record() if record is None else record)
        except PublishRefused as error:
            self._refused('an applied_forces record', error)
        else:
            self.published_applied += 1

    def _await_command(self, again=False):
        """Lock-step: publish the current time once, which the gait node answers."""
        if self.schedule.ask_for_command(again):
            self._publish_clock()

    def _publish_clock(self):
        """Publish the current time; in lock-step a tick that is lost is sent again
        (``LOCK_STEP_RETRY_WALL``)."""
        if self.clock_pub is not None:
            try:
                self.clock_pub.publish(self.clock_bytes.stamped(self._stamp_ns()))
            except PublishRefused as error:
                self._refused('a /clock message', error)
            else:
                self.published_clock += 1


def main(args=None):
    return run_node(SimNode, args, until=lambda node: node.finished)


if __name__ == '__main__':
    raise SystemExit(main())
