"""sim_node: integrates the chain at a fixed step and publishes its state."""

import math
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from multileg_ros import conversions, node_parameters
from multileg_ros.model import ChainParameters
from multileg_ros.node_main import run_node
from multileg_ros.node_parameters import ParameterSpec
from multileg_ros.simulator import ChainSimulator

NODE_NAME = 'sim_node'
STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# A late subscriber (a lock-step gait_node) still gets the current time.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
MAX_CATCH_UP_WALL = 0.1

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
    ParameterSpec('command_timeout', 'simulated seconds without link_forces before the force '
                  'falls back to zero', 0.0, 1e9, exclusive_minimum=True),
    ParameterSpec('duration', 'simulated seconds to run before the node exits (0: forever)',
                  0.0, 1e12, read_only=True),
    ParameterSpec('real_time_factor', 'simulated seconds per wall second (0: as fast as '
                  'possible)', 0.0, 1e6, read_only=True),
    ParameterSpec('lock_step', 'advance one step per link_forces command, waiting for it',
                  read_only=True),
    ParameterSpec('publish_clock', 'publish /clock even at real_time_factor 1',
                  read_only=True),
    ParameterSpec('frame_id', 'world frame of head_pose, head_twist and markers',
                  read_only=True),
]


def _steps_per(rate, step):
    """Whole number of steps in one period of ``rate``, or ``None``."""
    steps = 1.0 / (rate * step)
    return int(round(steps)) if abs(steps - round(steps)) < 1e-6 and round(steps) >= 1 else None


def check_parameters(values):
    """Cross-field checks of sim_node's parameters; returns the reason for refusal or ``None``."""
    try:
        ChainParameters(**{name: values[name] for name in ChainParameters.names()})
    except ValueError as error:
        return str(error)
    step = values['integration_step']
    if abs(round(step * 1e9) - step * 1e9) > 1e-3:
        return f'integration_step must be a whole number of nanoseconds, got {step}'
    if _steps_per(values['publish_rate'], step) is None:
        return (f'publish_rate {values["publish_rate"]:g} Hz must divide the step rate '
                f'{1.0 / step:g} Hz')
    if values['marker_rate'] > 0.0 and _steps_per(values['marker_rate'], step) is None:
        return (f'marker_rate {values["marker_rate"]:g} Hz must divide the step rate '
                f'{1.0 / step:g} Hz')
    return None


class SimNode(Node):
    """Integrates the body, publishes joint_states, head_pose, head_twist, markers, /clock."""

    NODE_NAME = NODE_NAME

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        values = node_parameters.declare(self, NODE_NAME, PARAMETERS, check_parameters)
        self.config = values
        params = ChainParameters(**{name: values[name] for name in ChainParameters.names()})
        self.sim = ChainSimulator(params, values['integration_step'], values['initial_angle'],
                                  values['perturbation'], values['seed'])
        step = values['integration_step']
        self.publish_every = _steps_per(values['publish_rate'], step)
        self.marker_every = (_steps_per(values['marker_rate'], step)
                             if values['marker_rate'] > 0.0 else None)
        self.real_time_factor = values['real_time_factor']
        self.lock_step = values['lock_step']
        self.owns_time = (self.lock_step or values['publish_clock']
                          or self.real_time_factor != 1.0)
        self.duration_steps = (math.ceil(values['duration'] / step - 1e-9)
                               if values['duration'] > 0.0 else None)
        self.joint_names = self.sim.joint_names()
        self.frame_id = values['frame_id']

        self.joint_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self.pose_pub = self.create_publisher(PoseStamped, 'head_pose', STATE_QOS)
        self.twist_pub = self.create_publisher(TwistStamped, 'head_twist', STATE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, 'body_markers', 10)
        self.clock_pub = (self.create_publisher(Clock, '/clock', CLOCK_QOS)
                          if self.owns_time else None)
        self.create_subscription(Float64MultiArray, 'link_forces', self._on_command,
                                 COMMAND_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)

        self.paused = False
        self.finished = False
        self.rejected_commands = 0
        self.accepted_commands = 0
        self.last_command_step = None
        self.command_timed_out = False
        self.wall_origin_ns = time.time_ns()
        self._anchor()
        self._publish_state()
        if self.lock_step:
            self._publish_clock()
            self.timer = None
            mode = 'lock-step: one step per link_forces command'
        elif self.real_time_factor == 0.0:
            self.timer = self.create_timer(0.0, self._run_fast)
            mode = 'as fast as possible'
        else:
            period = self.publish_every * step / self.real_time_factor
            self.timer = self.create_timer(period, self._run_paced)
            mode = f'real-time factor {self.real_time_factor:g}'
        self.get_logger().info(
            f'simulating N={params.n_links} links, step {step:g} s, publishing every '
            f'{self.publish_every} steps, {mode}'
            + (', publishing /clock' if self.owns_time else ''))

    # -- time -------------------------------------------------------------------------------
    def _anchor(self):
        """Tie the current simulated time to now on the wall clock."""
        self.anchor_wall = time.monotonic()
        self.anchor_step = self.sim.step_index

    def _stamp_ns(self):
        if self.owns_time:
            return self.sim.time_ns
        return self.wall_origin_ns + self.sim.time_ns

    # -- stepping ---------------------------------------------------------------------------
    def _advance(self, n_steps):
        """Advance up to ``n_steps`` steps, publishing at every publish instant passed."""
        sim = self.sim
        for _ in range(n_steps):
            if self.finished or sim.failed:
                return
            self._check_command_timeout()
            if not sim.advance(1):
                self.get_logger().error(
                    f'state became non-finite at t = {sim.time:.6g} s; integration stopped '
                    '(call ~/reset to start again)')
                return
            if sim.step_index % self.publish_every == 0:
                self._publish_state()
            if self.duration_steps is not None and sim.step_index >= self.duration_steps:
                if sim.step_index % self.publish_every:
                    self._publish_state()
                self.finished = True
                self.get_logger().info(f'reached duration {sim.time:g} s; stopping')
                return

    def _run_fast(self):
        if not self.paused:
            self._advance(self.publish_every)

    def _run_paced(self):
        if self.paused:
            return
        elapsed = time.monotonic() - self.anchor_wall
        target = self.anchor_step + int(elapsed * self.real_time_factor / self.sim.step_size
                                        + 1e-9)
        behind = target - self.sim.step_index
        limit = max(self.publish_every, int(MAX_CATCH_UP_WALL * self.real_time_factor
                                            / self.sim.step_size))
        if behind > limit:
            self.get_logger().warning(
                f'cannot keep real-time factor {self.real_time_factor:g}: '
                f'{behind} steps behind, skipping ahead', throttle_duration_sec=5.0)
            self.anchor_wall = time.monotonic()
            self.anchor_step = self.sim.step_index + limit
            behind = limit
        self._advance(behind)

    def _check_command_timeout(self):
        if self.last_command_step is None or self.command_timed_out:
            return
        waited = (self.sim.step_index - self.last_command_step) * self.sim.step_size
        if waited > self.config['command_timeout']:
            self.sim.zero_forces()
            self.command_timed_out = True
            self.get_logger().warning(
                f'no link_forces for {waited:.3g} s (command_timeout); force set to zero')

    # -- callbacks --------------------------------------------------------------------------
    def _on_command(self, msg):
        try:
            forces = conversions.forces_from_msg(msg, self.sim.params.n_links)
        except ValueError as error:
            self.rejected_commands += 1
            self.get_logger().warning(
                f'rejected link_forces command ({error}); {self.rejected_commands} rejected so '
                'far, keeping the last good command', throttle_duration_sec=1.0)
            return
        self.sim.forces = forces
        self.accepted_commands += 1
        self.last_command_step = self.sim.step_index
        if self.command_timed_out:
            self.command_timed_out = False
            self.get_logger().info('link_forces resumed')
        if self.lock_step and not self.paused:
            self._advance(1)
            self._publish_clock()

    def _on_reset(self, request, response):
        self.sim.reset(self.get_parameter('initial_angle').value,
                       self.get_parameter('perturbation').value,
                       self.get_parameter('seed').value)
        self.sim.zero_forces()
        self.last_command_step = None
        self.command_timed_out = False
        self.finished = False
        self._anchor()
        self._publish_state()
        if self.lock_step:
            self._publish_clock()
        response.success = True
        response.message = 'reset to the initial state at t = 0'
        return response

    def _on_pause(self, request, response):
        self.paused = bool(request.data)
        if not self.paused:
            self._anchor()
        response.success = True
        response.message = f'{"paused" if self.paused else "running"} at t = {self.sim.time:g} s'
        return response

    # -- output -----------------------------------------------------------------------------
    def _publish_state(self):
        sim = self.sim
        stamp = self._stamp_ns()
        positions, velocities, efforts = sim.joint_readout()
        self.joint_pub.publish(conversions.joint_state_msg(stamp, self.joint_names, positions,
                                                           velocities, efforts))
        self.pose_pub.publish(conversions.head_pose_msg(stamp, *sim.head_pose(),
                                                        frame_id=self.frame_id))
        self.twist_pub.publish(conversions.head_twist_msg(stamp, *sim.head_velocity(),
                                                          frame_id=self.frame_id))
        if self.marker_every and sim.step_index % self.marker_every == 0:
            self.marker_pub.publish(conversions.body_markers_msg(stamp, sim.link_endpoints(),
                                                                 self.frame_id))
        if not self.lock_step:
            self._publish_clock()

    def _publish_clock(self):
        if self.clock_pub is not None:
            self.clock_pub.publish(conversions.clock_msg(self._stamp_ns()))


def main(args=None):
    return run_node(SimNode, args, until=lambda node: node.finished)


if __name__ == '__main__':
    raise SystemExit(main())
