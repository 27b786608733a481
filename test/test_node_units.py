"""The node classes in-process: parameter validation, command handling, conversions."""

import math
import time

import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from rclpy.serialization import serialize_message

from multileg_ros.ros import conversions
from multileg_ros.ros.gait_node import GaitNode
from multileg_ros.ros.sim_node import SimNode


@pytest.fixture
def context(ros_context):
    return ros_context


@pytest.fixture
def sim(context):
    node = SimNode(context=context, parameter_overrides=[
        Parameter('real_time_factor', value=0.0), Parameter('perturbation', value=0.0),
        Parameter('command_timeout', value=0.5)])
    node.timer.cancel()
    yield node
    node.destroy_node()


def command(sim, forces):
    """Send ``forces`` as a serialized link_forces command and let the next tick take it."""
    sim._on_command(serialize_message(conversions.forces_msg(forces)))
    sim._apply_pending_command()


@pytest.mark.nodes
def test_a_flood_of_commands_wakes_no_callback_and_the_tick_takes_the_newest(sim, context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    from multileg_ros.ros.sim_node import COMMAND_QOS
    dispatched = []
    sim.command_sub.callback = dispatched.append
    sender = Node('sender', context=context)
    publisher = sender.create_publisher(Float64MultiArray, 'link_forces', COMMAND_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sim)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    for k in range(1, 501):
        publisher.publish(conversions.forces_msg([0.001 * k] * 10))
    publisher.wait_for_all_acked(Duration(seconds=10.0))
    for _ in range(20):
        executor.spin_once(timeout_sec=0.01)
    assert dispatched == [] and sim.accepted_commands == 0
    sim._apply_pending_command()
    assert sim.accepted_commands == 1
    np.testing.assert_array_equal(sim.sim.forces, 0.5)
    sim._apply_pending_command()
    assert sim.accepted_commands == 1
    executor.remove_node(sim)
    executor.shutdown()
    sender.destroy_node()


@pytest.mark.nodes
@pytest.mark.parametrize('name, value, reason', [
    ('command_timeout', 0.0, 'command_timeout must be greater than 0'),
    ('perturbation', 2.0, 'out of range'),
    ('n_links', 12, 'read-only'),
    ('real_time_factor', 2.0, 'read-only'),
    ('initial_angle', math.nan, 'initial_angle out of range'),
])
def test_sim_node_refuses_bad_values_with_a_reason(sim, name, value, reason):
    before = sim.get_parameter(name).value
    result = sim.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert reason in result.reason
    assert sim.get_parameter(name).value == before or math.isnan(value)


@pytest.mark.nodes
def test_sim_node_accepts_a_good_value_and_uses_it(sim):
    assert sim.set_parameters([Parameter('command_timeout', value=0.1)])[0].successful
    assert sim.get_parameter('command_timeout').value == 0.1
    command(sim, [1.1] * 10)
    sim._advance(11)
    assert sim.sim.forces.all() and not sim.schedule.command_timed_out
    sim._advance(1)
    assert not sim.sim.forces.any() and sim.schedule.command_timed_out


@pytest.mark.nodes
def test_command_is_held_then_times_out(sim):
    command(sim, [1.1] * 10)
    np.testing.assert_array_equal(sim.sim.forces, 1.1)
    sim._advance(40)
    np.testing.assert_array_equal(sim.sim.forces, 1.1)
    sim._advance(20)
    assert not sim.sim.forces.any() and sim.schedule.command_timed_out


@pytest.mark.nodes
def test_malformed_command_keeps_last_good_one(sim):
    command(sim, [0.7] * 10)
    for bad in ([1.0] * 9, [1.0] * 9 + [math.inf], [math.nan] * 10):
        command(sim, bad)
    assert sim.rejected_commands == 3 and sim.accepted_commands == 1
    np.testing.assert_array_equal(sim.sim.forces, 0.7)


@pytest.mark.nodes
def test_a_command_beyond_max_force_is_refused(sim):
    command(sim, [1.1] * 10)
    command(sim, [1e308] * 10)
    assert sim.rejected_commands == 1 and np.all(sim.sim.forces == 1.1)
    sim._advance(200)
    assert not sim.sim.failed and sim.sim.step_index == 200


@pytest.mark.nodes
def test_a_state_the_middleware_refuses_is_lost_and_the_run_goes_on(sim, capfd):
    """As Fast DDS now and then refuses a reliable writer's message once its reader's process
    has stopped: the state is not counted, one warning says so, the closing line counts it."""
    from multileg_ros.ros.node_main import PUBLISH_REFUSED, PublishRefused
    joint_pub, offered = sim.joint_pub, []

    class Refusing:
        def publish(self, message):
            offered.append(message)
            if len(offered) <= 3:
                raise PublishRefused('Failed to publish: cannot publish data, at rmw_publish.cpp')
            joint_pub.publish(message)

    sim.joint_pub = Refusing()
    published_before, step_before = sim.published_states, sim.sim.step_index
    capfd.readouterr()
    sim._advance(500)
    assert sim.sim.step_index == step_before + 500 and len(offered) > 3
    assert sim.refused_messages == 3
    assert sim.published_states - published_before == len(offered) - 3
    warnings = [line for line in capfd.readouterr().err.splitlines() if PUBLISH_REFUSED in line]
    assert len(warnings) == 1 and '[WARN]' in warnings[0], warnings
    assert 'cannot publish data;' in warnings[0] and ', at ' not in warnings[0]
    sim._finish()
    assert f'{PUBLISH_REFUSED} 3' in capfd.readouterr().err


@pytest.mark.nodes
def test_non_finite_state_stops_integration_until_reset(sim):
    # A force no command may hold (max_force refuses it), set past the node's checks.
    sim.sim.forces = np.full(10, 1e308)
    sim._advance(200)
    assert sim.sim.failed
    assert sim.sim.failed_coordinate() is not None
    stopped_at = sim.sim.step_index
    sim._advance(10)
    assert sim.sim.step_index == stopped_at
    assert np.all(np.isfinite(sim.sim.state))
    response = sim._on_reset(Trigger.Request(), Trigger.Response())
    assert response.success and not sim.sim.failed and sim.sim.step_index == 0
    command(sim, [1.1] * 10)
    sim._advance(5)
    assert sim.sim.step_index == 5


@pytest.mark.nodes
def test_gait_node_switch_keeps_phase(context):
    node = GaitNode(context=context, parameter_overrides=[Parameter('gait', value='direct')])
    try:
        t_ns = 2_345_000_000
        before = node.gait.forces(t_ns * 1e-9, 10)
        assert node.set_parameters([Parameter('gait', value='retrograde')])[0].successful
        after = node.gait.forces(t_ns * 1e-9, 10)
        np.testing.assert_array_equal(node.forces_at(t_ns * 1e-9), after)
        # Head link: the two waves differ only in the sign of the per-link lag.
        phase = 2 * math.pi * t_ns * 1e-9 / 6
        assert before[0] == pytest.approx(1.1 * math.sin(phase + 2 * math.pi / 10) + 1.1)
        assert after[0] == pytest.approx(1.1 * math.sin(phase - 2 * math.pi / 10) + 1.1)
        refused = node.set_parameters([Parameter('gait', value='gallop')])[0]
        assert not refused.successful and 'gallop' in refused.reason
        assert node.gait.name == 'retrograde'
    finally:
        node.destroy_node()


@pytest.mark.quick
def test_conversions_round_trip():
    forces = [0.5 * i for i in range(10)]
    msg = conversions.forces_msg(forces)
    assert msg.layout.dim[0].size == 10
    np.testing.assert_array_equal(conversions.forces_from_msg(msg, 10), forces)
    with pytest.raises(ValueError, match='expected 12 forces, got 10'):
        conversions.forces_from_msg(msg, 12)
    pose = conversions.head_pose_msg(1_500_000_001, 1.0, -2.0, 2.5)
    assert conversions.time_ns_of(pose.header.stamp) == 1_500_000_001
    assert conversions.yaw_of(pose.pose.orientation) == pytest.approx(2.5)
    assert pose.header.frame_id == 'odom'
    joints = conversions.joint_state_msg(7, ['joint1'], [0.1], [0.2], [0.3])
    assert list(joints.position) == [0.1] and list(joints.effort) == [0.3]
    markers = conversions.body_markers_msg(0, np.zeros((11, 2)))
    assert len(markers.markers[0].points) == 11


@pytest.mark.nodes
def test_lock_step_ignores_a_second_answer_to_an_earlier_tick(context):
    """A tick asked for again is answered twice; the late second answer must not drive the
    next step.  A command that names no tick (a user's own controller) is taken as before."""
    from multileg_ros.core.gaits import make_gait
    node = SimNode(context=context, parameter_overrides=[
        Parameter('lock_step', value=True), Parameter('perturbation', value=0.0)])
    gait = make_gait('direct')

    def answer(time_ns):
        forces = gait.forces(time_ns * 1e-9, 10)
        node._on_command(serialize_message(conversions.forces_msg(forces, answers_ns=time_ns)))

    try:
        # Started as it is once a driver is there; the retry timer is left out.
        node.destroy_timer(node.start_timer)
        node._start()
        node.timer.cancel()
        answer(0)
        assert node.sim.step_index == 1
        answer(0)
        assert node.sim.step_index == 1 and node.stale_answers == 1
        np.testing.assert_array_equal(node.sim.forces, gait.forces(0.0, 10))
        answer(10_000_000)
        assert node.sim.step_index == 2 and node.stale_answers == 1
        np.testing.assert_array_equal(node.sim.forces, gait.forces(0.01, 10))
        node._on_command(serialize_message(conversions.forces_msg(np.full(10, 0.5))))
        assert node.sim.step_index == 3 and node.accepted_commands == 3
    finally:
        node.destroy_node()


class CountedPublisher:
    """A publisher's stand-in: ``readers`` matched, the count asked ``asked`` times, the tick
    each command published answers in ``answered``."""

    def __init__(self, readers=0):
        self.readers, self.asked, self.answered = readers, 0, []

    def get_subscription_count(self):
        self.asked += 1
        return self.readers

    def publish(self, msg):
        self.answered.append(conversions.answered_time_ns(msg))


@pytest.mark.quick
def test_the_readers_of_tf_and_the_head_path_are_counted_once_per_interval():
    from multileg_ros.ros.sim_node import READER_CHECK_WALL, ReadersSeen
    publisher, now = CountedPublisher(), [10.0]
    readers = ReadersSeen(publisher, clock=lambda: now[0])
    assert not readers() and publisher.asked == 1
    publisher.readers = 1
    now[0] += 0.5 * READER_CHECK_WALL
    assert not readers() and publisher.asked == 1  # within the interval: the count before
    now[0] += 0.5 * READER_CHECK_WALL
    assert readers() and readers() and publisher.asked == 2
    publisher.readers = 0
    now[0] += READER_CHECK_WALL
    assert not readers() and publisher.asked == 3


@pytest.mark.nodes
def test_a_lock_step_gait_counts_its_readers_only_for_a_tick_that_does_not_follow(context):
    """The first tick waits for a reader of link_forces (the timer asks again); a tick after
    the last one answered is answered at once; the same tick again, or an earlier one (a
    simulator reset or started anew), is counted first."""
    node = GaitNode(context=context, parameter_overrides=[Parameter('lock_step', value=True)])
    publisher = node.publisher = CountedPublisher()

    def tick(time_ns):
        node._on_clock(serialize_message(conversions.clock_msg(time_ns)))

    try:
        node.timer.cancel()
        tick(0)
        assert publisher.answered == [] and publisher.asked == 1
        publisher.readers = 1
        node._answer_pending()
        assert publisher.answered == [0] and publisher.asked == 2
        tick(10_000_000)
        tick(20_000_000)
        assert publisher.answered == [0, 10_000_000, 20_000_000] and publisher.asked == 2
        tick(20_000_000)
        assert publisher.answered[-1] == 20_000_000 and publisher.asked == 3
        publisher.readers = 0
        tick(0)
        assert len(publisher.answered) == 4 and publisher.asked == 4
    finally:
        node.destroy_node()


@pytest.mark.quick
def test_a_lock_step_answer_names_its_tick():
    msg = conversions.forces_msg(np.ones(10), answers_ns=1_230_000_000)
    assert conversions.answered_time_ns(msg) == 1_230_000_000
    assert msg.layout.dim[0].label == 'links@1230000000' and msg.layout.dim[0].size == 10
    assert conversions.answered_time_ns(conversions.forces_msg(np.ones(10), msg)) is None
    assert msg.layout.dim[0].label == 'links'


@pytest.mark.nodes
@pytest.mark.parametrize('node_class, overrides', [
    (SimNode, [Parameter('lock_step', value=True)]),
    (GaitNode, [Parameter('lock_step', value=True)]),
], ids=['sim_node', 'gait_node'])
def test_a_node_has_exactly_the_topics_and_services_of_its_tables(context, node_class,
                                                                  overrides):
    """The tables the documentation prints are the ones the node is made from."""
    import importlib
    from multileg_ros.ros.interfaces import type_name
    module = importlib.import_module(node_class.__module__)
    node = node_class(context=context, parameter_overrides=overrides)
    try:
        published = {(p.topic_name, type_name(p.msg_type)) for p in node.publishers}
        published -= {('/rosout', 'rcl_interfaces/msg/Log'),
                      ('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')}
        subscribed = {(s.topic_name, type_name(s.msg_type)) for s in node.subscriptions}
        assert published == {(node.resolve_topic_name(t.name), type_name(t.message_type))
                             for t in module.TOPICS if t.publishes}
        assert subscribed == {(node.resolve_topic_name(t.name), type_name(t.message_type))
                              for t in module.TOPICS if not t.publishes}
        # Besides rclpy's parameter services (named <node>/...), as the node created them.
        services = {s.srv_name for s in node.services
                    if not s.srv_name.startswith(f'{node.get_name()}/')}
        assert services == {s.name for s in (getattr(module, 'SERVICES', ())
                                             + getattr(module, 'STANDARD_SERVICES', ()))}
    finally:
        node.destroy_node()


@pytest.mark.quick
def test_a_controller_sees_offline_what_the_node_reads_from_the_messages():
    """The offline observation of a state and the one controller_node builds from sim_node's
    messages are the same numbers, bit for bit: the two runs are one run."""
    from multileg_ros.core.controllers import observe
    from multileg_ros.core.model import ChainParameters
    from multileg_ros.core.stepped_body import ChainSimulator, validate_forces
    from multileg_ros.ros.urdf import joint_names
    params = ChainParameters()
    sim = ChainSimulator(params, 0.01, 0.3, 0.2, 1)
    sim.hold_forces(validate_forces(np.linspace(-1.0, 2.0, 10), sim.params.n_links))
    sim.advance(137)
    stamp = sim.time_ns
    joints = conversions.joint_state_msg(stamp, joint_names(10), *sim.joint_readout())
    pose = conversions.head_pose_msg(stamp, *sim.head_pose())
    twist = conversions.head_twist_msg(stamp, *sim.head_velocity())
    from_messages = conversions.body_state(1.37, joints, pose, twist)
    offline = observe(1.37, sim.q, sim.qd, params)
    for name in ('joint_positions', 'joint_velocities', 'joint_efforts', 'head_position',
                 'head_velocity', 'q', 'qd'):
        np.testing.assert_array_equal(getattr(from_messages, name), getattr(offline, name))
    assert (from_messages.head_yaw, from_messages.head_yaw_rate) == (offline.head_yaw,
                                                                     offline.head_yaw_rate)
    assert np.abs(offline.q - sim.q).max() < 1e-12  # what the topics carry is the state


@pytest.mark.quick
def test_a_serialized_message_written_in_place_holds_each_publish_its_own_values():
    """sim_node writes its joint readout and the head's pose and twist into the messages'
    fields for each publish: every publish is the message of that instant's values, with
    nothing left of an earlier one (nor of the template's marker values)."""
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from sensor_msgs.msg import JointState
    from multileg_ros.core.model import ChainParameters
    from multileg_ros.core.stepped_body import ChainSimulator, validate_forces
    from multileg_ros.ros.urdf import joint_names
    names = joint_names(12)
    sim = ChainSimulator(ChainParameters(n_links=12), 0.01, 0.3, 0.2, 4)
    sim.hold_forces(validate_forces(np.ones(12), sim.params.n_links))
    joint_bytes = conversions.joint_state_serializer(names)
    fields = joint_bytes.fields()
    pose_bytes = conversions.head_pose_serializer()
    twist_bytes = conversions.head_twist_serializer()
    published = set()
    for _ in range(3):
        assert sim.advance(40)
        stamp, pose, velocity = sim.time_ns, sim.head_pose(), sim.head_velocity()
        sim.state_readout(fields, pose_bytes.fields(), twist_bytes.fields())
        joints = joint_bytes.stamped(stamp)
        pose_data, twist_data = pose_bytes.stamped(stamp), twist_bytes.stamped(stamp)
        assert deserialize_message(joints, JointState) == conversions.joint_state_msg(
            stamp, names, *sim.joint_readout())
        assert deserialize_message(pose_data, PoseStamped) == conversions.head_pose_msg(
            stamp, *pose)
        assert deserialize_message(twist_data, TwistStamped) == conversions.head_twist_msg(
            stamp, *velocity)
        published |= {joints, pose_data, twist_data}
    assert len(published) == 9


@pytest.mark.quick
@pytest.mark.parametrize('n_links', [10, 1000])
def test_serialized_states_are_the_messages_they_stand_for(n_links):
    """sim_node publishes its states as bytes serialized once and refilled: they hold the
    messages of the message-building functions, and are the bytes a bag records of them
    (rosbags' serialization, padding zeroed)."""
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import get_typestore
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray
    from multileg_ros.ros.distributions import bag_format, running_distribution
    from multileg_ros.ros.urdf import joint_names, link_names
    store = get_typestore(bag_format(running_distribution()).typestore)
    rng = np.random.default_rng(n_links)
    stamp = 12_345_678_901_234
    positions, velocities, efforts = rng.normal(size=(3, n_links - 1))
    forces, endpoints = rng.normal(size=n_links), rng.normal(size=(n_links + 1, 2))
    cases = [
        (conversions.joint_state_serializer(joint_names(n_links)).fill(
            stamp, position=positions, velocity=velocities, effort=efforts),
         conversions.joint_state_msg(stamp, joint_names(n_links), positions, velocities,
                                     efforts), 'sensor_msgs/msg/JointState'),
        (conversions.joint_state_serializer(link_names(n_links), ('effort',)).fill(
            stamp, effort=forces),
         conversions.joint_state_msg(stamp, link_names(n_links), (), (), forces),
         'sensor_msgs/msg/JointState'),
        (conversions.body_markers_bytes(conversions.body_markers_serializer(n_links + 1),
                                        stamp, endpoints),
         conversions.body_markers_msg(stamp, endpoints), 'visualization_msgs/msg/MarkerArray'),
        (conversions.head_pose_bytes(conversions.head_pose_serializer(), stamp, 1.5, -2.5, 3.0),
         conversions.head_pose_msg(stamp, 1.5, -2.5, 3.0), 'geometry_msgs/msg/PoseStamped'),
        (conversions.head_twist_bytes(conversions.head_twist_serializer('map'), stamp, 0.5, 2.0,
                                      -0.25),
         conversions.head_twist_msg(stamp, 0.5, 2.0, -0.25, 'map'),
         'geometry_msgs/msg/TwistStamped'),
        (conversions.clock_serializer().fill(stamp), conversions.clock_msg(stamp),
         'rosgraph_msgs/msg/Clock'),
    ]
    for data, message, name in cases:
        # Through serialize_message too: a message's float32 fields hold Python floats.
        assert deserialize_message(data, type(message)) == deserialize_message(
            serialize_message(message), type(message))
        assert data == bytes(store.serialize_cdr(store.deserialize_cdr(data, name), name))
    assert len(cases[2][0]) > 48 * n_links  # both markers' points are in the bytes
    assert isinstance(deserialize_message(cases[0][0], JointState), JointState)
    assert len(deserialize_message(cases[2][0], MarkerArray).markers[1].points) == n_links + 1


@pytest.mark.quick
def test_a_command_read_where_it_lies_is_the_deserialized_command():
    """sim_node reads a link_forces command from its CDR bytes without deserializing it: the
    same forces and answered tick as rclpy's deserializer gives, for any dimensions, labels
    and lengths; bytes it cannot read so go to the deserializer, which names the fault."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    rng = np.random.default_rng(5)
    for _ in range(500):
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(
            label=''.join(map(chr, rng.integers(32, 0x2FF, rng.integers(0, 12))))
            + (f'@{rng.integers(0, 10 ** 13)}' if rng.random() < 0.5 else ''),
            size=int(rng.integers(0, 99)), stride=int(rng.integers(0, 99)))
            for _ in range(rng.integers(0, 4))]
        msg.layout.data_offset = int(rng.integers(0, 5))
        msg.data = rng.normal(size=rng.integers(0, 12)).tolist()
        raw = serialize_message(msg)
        data, label = conversions.read_float64_multi_array(raw)
        np.testing.assert_array_equal(data, msg.data)
        expected = conversions.answered_time_ns(msg)
        assert conversions.command_from_serialized(raw, len(msg.data))[1] == expected
        assert (label is None) == (not msg.layout.dim)
    good = serialize_message(conversions.forces_msg([1.1] * 10, answers_ns=20_000_000))
    forces, answered = conversions.command_from_serialized(good, 10)
    assert answered == 20_000_000 and np.array_equal(forces, np.full(10, 1.1))
    for broken in (good[:30], b'\x00\x01\x00\x00' + b'\xff' * 8, good[:2]):
        assert conversions.read_float64_multi_array(broken) is None
        with pytest.raises(ValueError, match='not a Float64MultiArray'):
            conversions.command_from_serialized(broken, 10)


@pytest.mark.nodes
def test_sim_node_stands_on_the_legs_of_its_stance_schedule(context):
    """ground_model stance_legs: sim_node's body is the stepped body with the stance gait's
    wave as its schedule, and steps as that body does, bit for bit."""
    from multileg_ros.core.gaits import make_gait
    from multileg_ros.core.model import ChainParameters
    from multileg_ros.core.stepped_body import ChainSimulator, validate_forces
    node = SimNode(context=context, parameter_overrides=[
        Parameter('real_time_factor', value=0.0), Parameter('n_links', value=6),
        Parameter('ground_model', value='stance_legs'), Parameter('leg_stiffness', value=1.5),
        Parameter('leg_damping', value=0.25), Parameter('stance_gait', value='retrograde'),
        Parameter('stance_period', value=4.0), Parameter('perturbation', value=1e-3)])
    try:
        node.timer.cancel()
        body = ChainParameters(n_links=6, ground_model='stance_legs', leg_stiffness=1.5,
                               leg_damping=0.25)
        alone = ChainSimulator(body, 0.01, perturbation=1e-3,
                               schedule=make_gait('retrograde', period=4.0))
        assert node.sim.params == body
        forces = validate_forces(np.linspace(-1.0, 2.0, 6), 6)
        for simulator in (node.sim, alone):
            simulator.hold_forces(forces)
            simulator.advance(250)
        np.testing.assert_array_equal(node.sim.state, alone.state)
        np.testing.assert_array_equal(node.sim.feet()[0], alone.feet()[0])
        assert node.sim.feet()[1].any() and not node.sim.feet()[1].all()
    finally:
        node.destroy_node()


@pytest.mark.quick
def test_sim_node_refuses_leg_parameters_on_the_viscous_ground():
    from multileg_ros.ros.node_parameters import default_values
    from multileg_ros.ros.sim_node import check_parameters, NODE_NAME
    values = default_values(NODE_NAME)
    assert check_parameters(values) is None
    values['leg_stiffness'] = 1.0
    assert 'leg_stiffness 1 needs ground_model stance_legs' in check_parameters(values)


@pytest.mark.quick
@pytest.mark.parametrize('poses, refused', [(0, False), (1, True), (2, False)])
def test_sim_node_refuses_a_head_path_of_one_pose(poses, refused):
    from multileg_ros.ros.node_parameters import default_values
    from multileg_ros.ros.sim_node import check_parameters, NODE_NAME
    values = dict(default_values(NODE_NAME), head_path_poses=poses)
    problem = check_parameters(values)
    assert (problem is not None and 'head_path_poses 1' in problem) is refused


@pytest.mark.quick
def test_the_head_path_holds_the_last_poses_oldest_first():
    """head_path's bytes, read back by rclpy: the last ``n_poses`` head poses oldest first,
    the oldest repeated until there are that many, and a reset starts it again; nothing
    before the first pose."""
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message
    path = conversions.HeadPathSerializer(4, 'odom')
    assert path.serialized() is None

    def read(data):
        message = deserialize_message(bytes(data), Path)
        return ([conversions.time_ns_of(p.header.stamp) for p in message.poses],
                [(p.pose.position.x, p.pose.position.y,
                  conversions.yaw_of(p.pose.orientation)) for p in message.poses], message)
    path.add(10, 1.0, 2.0, 0.5)
    stamps, poses, message = read(path.serialized())
    assert stamps == [10] * 4 and poses == [pytest.approx((1.0, 2.0, 0.5))] * 4
    assert message.header.frame_id == 'odom' and conversions.time_ns_of(message.header.stamp) == 10
    for k in range(1, 6):
        path.add(10 + k, 1.0 + k, 2.0, 0.5 - 0.1 * k)
        stamps, poses, message = read(path.serialized())
        assert stamps == [max(10, 10 + k - 3 + i) for i in range(4)]
    assert stamps == [12, 13, 14, 15]
    assert [x for x, _, _ in poses] == [3.0, 4.0, 5.0, 6.0]
    assert poses[-1][2] == pytest.approx(0.0, abs=1e-12)
    assert conversions.time_ns_of(message.header.stamp) == 15
    path.clear()
    path.add(99, -1.0, 0.0, 0.0)
    stamps, poses, _ = read(path.serialized())
    assert stamps == [99] * 4 and [x for x, _, _ in poses] == [-1.0] * 4
