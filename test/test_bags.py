"""Recording with bag_recorder and analysing the bags offline."""

import json
import re
import shutil
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.duration import Duration
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from multileg_ros.core import analysis
from multileg_ros.ros import conversions
from multileg_ros.ros.bags import read_run
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from helpers import (bag_counts, finish, gait_recording, multileg, Output, read_bag,
                     recorder_counts, start_console_script, start_recorder, stop)

TYPESTORE = get_typestore(Stores.ROS2_KILTED)


@pytest.mark.nodes
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_of_every_recorded_type(tmp_path, participant, domain_id, storage):
    bag = tmp_path / 'bag'
    recorder = start_recorder(bag, domain_id, storage=storage, label='roundtrip')
    node = participant.node
    publishers = {
        'joint_states': node.create_publisher(JointState, 'joint_states', 10),
        'head_pose': node.create_publisher(PoseStamped, 'head_pose', 10),
        'head_twist': node.create_publisher(TwistStamped, 'head_twist', 10),
        'applied_forces': node.create_publisher(JointState, 'applied_forces', 10),
        'link_forces': node.create_publisher(Float64MultiArray, 'link_forces', 10),
        '/clock': node.create_publisher(Clock, '/clock', 10),
    }
    try:
        participant.spin_until(lambda: all(p.get_subscription_count() > 0
                                           for p in publishers.values()), 20.0,
                               'the recorder subscribing to every topic')
        for k in range(3):
            stamp = 1_000_000_000 * k + 250
            publishers['joint_states'].publish(conversions.joint_state_msg(
                stamp, ['joint1', 'joint2'], [0.1 * k, -0.2], [1.5, 2.5 * k], [3.0, -4.0]))
            publishers['head_pose'].publish(conversions.head_pose_msg(stamp, k, -1.0, 0.3))
            publishers['head_twist'].publish(conversions.head_twist_msg(stamp, 2.2, 0.1, -0.4))
            publishers['applied_forces'].publish(conversions.joint_state_msg(
                stamp, ['link1', 'link2', 'link3'], [], [], [1.1, 2.2, 3.3 + k]))
            publishers['link_forces'].publish(conversions.forces_msg([0.5, 1.5, 2.5 + k]))
            publishers['/clock'].publish(conversions.clock_msg(stamp))
        # Acknowledged is in the recorder's readers, which it writes to the bag on its stop.
        for topic, publisher in publishers.items():
            assert publisher.wait_for_all_acked(Duration(seconds=20)), topic
    finally:
        status, log = stop(recorder)
    assert status == 0, log
    recorded = read_bag(bag)
    assert sorted(recorded) == sorted(['/joint_states', '/head_pose', '/head_twist',
                                       '/applied_forces', '/link_forces', '/clock'])
    for k in range(3):
        stamp = 1_000_000_000 * k + 250
        joints = recorded['/joint_states'][k][1]
        assert (joints.header.stamp.sec, joints.header.stamp.nanosec) == (k, 250)
        assert list(joints.name) == ['joint1', 'joint2']
        np.testing.assert_array_equal(joints.position, [0.1 * k, -0.2])
        np.testing.assert_array_equal(joints.velocity, [1.5, 2.5 * k])
        np.testing.assert_array_equal(joints.effort, [3.0, -4.0])
        pose = recorded['/head_pose'][k][1]
        assert (pose.pose.position.x, pose.pose.position.y) == (k, -1.0)
        assert pose.header.frame_id == 'odom'
        assert conversions.yaw_of(pose.pose.orientation) == pytest.approx(0.3, abs=1e-15)
        twist = recorded['/head_twist'][k][1].twist
        assert (twist.linear.x, twist.linear.y, twist.angular.z) == (2.2, 0.1, -0.4)
        np.testing.assert_array_equal(recorded['/applied_forces'][k][1].effort,
                                      [1.1, 2.2, 3.3 + k])
        np.testing.assert_array_equal(recorded['/link_forces'][k][1].data, [0.5, 1.5, 2.5 + k])
    # /clock is recorded best-effort (clock sources usually are): what arrived is exact.
    clocks = [m.clock.sec * 10 ** 9 + m.clock.nanosec for _, m in recorded['/clock']]
    assert clocks and set(clocks) <= {10 ** 9 * k + 250 for k in range(3)}
    assert clocks == sorted(clocks)
    metadata = (bag / 'metadata.yaml').read_text()
    assert 'version: 9' in metadata and 'roundtrip' in metadata
    assert metadata.count('RIHS01_') >= 5


@pytest.mark.slow
def test_bag_metrics_equal_offline_simulation(tmp_path, domain_id):
    bag, _ = gait_recording(tmp_path, domain_id, 'direct', 40.0, 1e-3)
    out = tmp_path / 'metrics.json'
    analyzed = multileg('analyze', bag, '--json', out)
    assert analyzed.returncode == 0, analyzed.stderr
    from_bag = json.loads(out.read_text())['direct']
    offline = run_offline(ChainParameters(), make_gait('direct'), 40.0, method='rk4', step=0.01,
                          hold_interval=0.05, output_interval=0.05, perturbation=1e-3, seed=0)
    expected = analysis.result_metrics(offline)
    assert from_bag['onset_time'] is not None and from_bag['growth_rate'] is not None
    assert from_bag['onset_time'] == pytest.approx(expected['onset_time'], abs=1e-6)
    for key in ('late_head_speed', 'growth_rate', 'mean_power'):
        assert from_bag[key] == pytest.approx(expected[key], abs=1e-6), key
    for joint, value in expected['late_amplitude'].items():
        assert from_bag['late_amplitude'][joint] == pytest.approx(value, abs=1e-6)
    run = read_run(bag)
    assert len(run.time) == len(offline.time)
    np.testing.assert_allclose(run.q, offline.q, rtol=0, atol=1e-9)


@pytest.mark.nodes
def test_nothing_lost_at_1khz(tmp_path, domain_id):
    """Four seconds at 1 kHz in real time: four times the states a publisher of sim_node
    holds for a reader (its QoS depth, 1000), every one of them in the bag."""
    bag = tmp_path / 'fast'
    recorder = start_recorder(bag, domain_id)
    sim = start_console_script('sim_node', {
        'integration_step': 0.001, 'publish_rate': 1000.0, 'duration': 4.0,
        'wait_for_subscribers': 1}, domain_id)
    try:
        sim_output = finish(sim, 120)
    finally:
        recorder_status, recorder_log = stop(recorder)
    assert sim.returncode == 0 and recorder_status == 0, sim_output + recorder_log
    published = int(re.search(r'after publishing (\d+) states', sim_output).group(1))
    assert published == 4001
    recorded = read_bag(bag)
    assert len(recorded['/joint_states']) == published
    stamps = [conversions.time_ns_of(m.header.stamp) for _, m in recorded['/joint_states']]
    assert len(set(stamps)) == published


@pytest.mark.nodes
def test_a_stopping_recorder_writes_what_it_has_received(tmp_path, ros_context):
    """Messages a reliable publisher saw acknowledged are in the bag, even when the recorder
    stops before its executor took them."""
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from multileg_ros.ros.bag_recorder import BagRecorder
    bag = tmp_path / 'stopped'
    talker = Node('talker', context=ros_context)
    publisher = talker.create_publisher(
        JointState, 'joint_states', QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    recorder = BagRecorder(context=ros_context, parameter_overrides=[
        Parameter('output', value=str(bag)), Parameter('topics', value=['joint_states'])])
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(recorder)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() == 0:
        assert time.monotonic() < deadline, 'the recorder never subscribed'
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(recorder)
    for k in range(50):
        msg = JointState(name=['joint1'], position=[float(k)])
        msg.header.stamp.sec = k
        publisher.publish(msg)
    assert publisher.wait_for_all_acked(Duration(seconds=30.0))
    recorder.destroy_node()
    talker.destroy_node()
    executor.shutdown()
    recorded = read_bag(bag)['/joint_states']
    assert [m.header.stamp.sec for _, m in recorded] == list(range(50))


@pytest.mark.nodes
@pytest.mark.parametrize('signal_number', [2, 15])
def test_interrupted_recorder_leaves_a_whole_bag(tmp_path, domain_id, signal_number):
    """A second into its recording, the recorder is interrupted: the bag holds every message
    its closing line counts (at least the first it said it recorded), each state whole."""
    bag = tmp_path / 'interrupted'
    recorder = start_recorder(bag, domain_id)
    sim = start_console_script('sim_node', {'publish_rate': 100.0}, domain_id)
    lines = Output(recorder)
    try:
        # The interruption comes once the recording has begun, however slow the start.
        lines.wait_for('first message recorded on /joint_states', 60.0)
        time.sleep(1.0)
        recorder.send_signal(signal_number)
        recorder.wait(20)
        output = lines.text()
    finally:
        stop(sim)
    assert recorder.returncode == 0, output
    written = recorder_counts(output)
    assert bag_counts(bag) == written and written['/joint_states'] >= 1
    joints = read_bag(bag)['/joint_states']
    assert all(len(m.position) == 9 and len(m.name) == 9 for _, m in joints)


@pytest.mark.nodes
def test_recorder_refuses_to_overwrite(tmp_path, domain_id):
    bag = tmp_path / 'taken'
    bag.mkdir()
    (bag / 'keep.txt').write_text('precious')
    recorder = start_recorder(bag, domain_id)
    output, _ = recorder.communicate(timeout=30)
    assert recorder.returncode == 2
    assert 'exists already; refusing to overwrite it' in output
    assert (bag / 'keep.txt').read_text() == 'precious'


def make_bag(path, topics):
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, msgtype, messages in topics:
            connection = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            for k, msg in enumerate(messages):
                writer.write(connection, k, TYPESTORE.serialize_cdr(msg, msgtype))


@pytest.mark.slow
def test_bad_bags_give_one_readable_line(tmp_path, domain_id):
    String = TYPESTORE.types['std_msgs/msg/String']
    Float64MultiArray_ = TYPESTORE.types['std_msgs/msg/Float64MultiArray']
    layout = TYPESTORE.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    wrong_type = tmp_path / 'wrong_type'
    make_bag(wrong_type, [('/joint_states', 'std_msgs/msg/String', [String(data='x')])])
    no_state = tmp_path / 'no_state'
    make_bag(no_state, [('/link_forces', 'std_msgs/msg/Float64MultiArray',
                         [Float64MultiArray_(layout=layout, data=np.array([1.0]))])])
    good, _ = gait_recording(tmp_path, domain_id, 'constant', 2.0, 0.0)
    truncated = tmp_path / 'truncated'
    shutil.copytree(good, truncated)
    for mcap in truncated.glob('*.mcap'):
        data = mcap.read_bytes()
        mcap.write_bytes(data[:len(data) // 2])
    not_a_bag = tmp_path / 'not_a_bag'
    not_a_bag.mkdir()
    cases = {
        str(tmp_path / 'missing'): 'no such bag',
        str(not_a_bag): 'not a rosbag2 bag',
        str(wrong_type): 'topic /joint_states is std_msgs/msg/String, expected '
                         'sensor_msgs/msg/JointState',
        str(no_state): 'no joint_states, head_pose, head_twist recorded',
        str(truncated): 'unreadable or truncated bag',
    }
    for path, message in cases.items():
        for command in (['analyze', path], ['plot', path, '--out', str(tmp_path / 'figs')]):
            result = multileg(*command)
            assert result.returncode == 2, (command, result.stderr)
            lines = result.stderr.strip().splitlines()
            assert len(lines) == 1 and message in lines[0], (command, result.stderr)
    ok = multileg('analyze', good)
    assert ok.returncode == 0 and 'constant' in ok.stdout


@pytest.mark.nodes
def test_lock_step_recording_holds_every_message_with_its_qos(tmp_path, domain_id):
    """Recorder first, then a lock-step run that waits for it: every message of every topic
    is in the bag, and each topic carries the QoS its publisher offered (for replay)."""
    from multileg_ros.ros.gait_node import COMMAND_QOS
    from multileg_ros.ros.interfaces import RECORD_QOS
    from multileg_ros.ros.sim_node import CLOCK_QOS, STATE_QOS
    bag = tmp_path / 'bag'
    recorder = start_recorder(bag, domain_id, use_sim_time=True)
    sim = start_console_script('sim_node', {'lock_step': True, 'duration': 20.0,
                                            'wait_for_subscribers': 1}, domain_id)
    sim_lines, recorder_lines = Output(sim), Output(recorder)
    gait = None
    try:
        # The gait comes last, as the slowest starter would: once the recorder has sim_node's
        # run_parameters, so that it finds that topic with sim_node's publisher alone.
        recorder_lines.wait_for('first message recorded on /run_parameters', 60.0)
        gait = start_console_script('gait_node', {'lock_step': True, 'gait': 'direct'},
                                    domain_id)
        sim.wait(120)
    finally:
        # Stopped, the gait first waits for the recorder to acknowledge its last command.
        gait_status, gait_output = stop(gait) if gait else (None, '')
        recorder_status, recorder_output = stop(recorder, output=recorder_lines)
        stop(sim, output=sim_lines)
    sim_output = sim_lines.text()
    assert (sim.returncode, gait_status, recorder_status) == (0, 0, 0), sim_output
    summary = re.search(r'published joint_states, head_pose, head_twist (\d+) each, '
                        r'applied_forces (\d+), /clock (\d+); link_forces taken (\d+), '
                        r'rejected (\d+); ticks asked again \d+, answers to an earlier tick '
                        r'ignored (\d+)', sim_output)
    assert summary, sim_output
    states, applied, ticks, taken, rejected, stale = map(int, summary.groups())
    assert states == 2001 and rejected == 0
    with Reader(bag) as reader:
        counts = {c.topic.lstrip('/'): c.msgcount for c in reader.connections}
        offered = {c.topic.lstrip('/'): c.ext.offered_qos_profiles for c in reader.connections}
    assert counts == {'joint_states': states, 'head_pose': states, 'head_twist': states,
                      'applied_forces': applied, 'clock': ticks, 'link_forces': taken + stale,
                      'run_parameters': 2}
    # Each topic's publishers as the recorder discovered them: run_parameters's first (sim_node's).
    for topic, qos in [('joint_states', STATE_QOS), ('applied_forces', STATE_QOS),
                       ('clock', CLOCK_QOS), ('link_forces', COMMAND_QOS),
                       ('run_parameters', RECORD_QOS)]:
        assert len(offered[topic]) == 1, topic
        for profile in offered[topic]:
            assert profile.reliability.value == int(qos.reliability), topic
            assert profile.durability.value == int(qos.durability), topic


def record_a_short_run(bag, domain_id, **recorder_parameters):
    """One simulated second of sim_node at 20 states/s, recorded from the first state to the
    last: sim_node starts once the recorder has matched, and exits once the recorder has
    acknowledged every state.  Returns the recorder's log and the states sim_node published."""
    recorder = start_recorder(bag, domain_id, **recorder_parameters)
    sim = start_console_script('sim_node', {'publish_rate': 20.0, 'duration': 1.0,
                                            'wait_for_subscribers': 1}, domain_id)
    try:
        sim_output, _ = sim.communicate(timeout=120)
    finally:
        status, log = stop(recorder)
        stop(sim)
    assert (sim.returncode, status) == (0, 0), sim_output + log
    published = re.search(r'published joint_states, head_pose, head_twist (\d+) each',
                          sim_output)
    assert published, sim_output
    return log, int(published.group(1))


@pytest.mark.nodes
def test_a_bag_for_humble_is_what_humbles_reader_opens(tmp_path, domain_id):
    import humble_rosbag2
    bag = tmp_path / 'humble'
    log, published = record_a_short_run(bag, domain_id, distribution='humble')
    assert 'sqlite3, metadata version 8, for humble' in log
    metadata = humble_rosbag2.read_metadata(bag)
    assert metadata['storage_identifier'] == 'sqlite3'
    by_topic = {topic['name']: topic for topic in metadata['topics']}
    qos = humble_rosbag2.decode_qos_profiles(by_topic['/joint_states']['offered_qos_profiles'])
    # Reliable (1), transient local (1); discovery does not carry the depth.
    assert [(q['reliability'], q['durability']) for q in qos] == [(1, 1)]
    messages = humble_rosbag2.read_messages(bag, metadata)
    counted = {}
    stamps = {}
    for topic, _, data in messages:
        counted[topic] = counted.get(topic, 0) + 1
        if topic in ('/joint_states', '/head_pose', '/head_twist'):
            header = TYPESTORE.deserialize_cdr(bytes(data), by_topic[topic]['type']).header
            stamps.setdefault(topic, set()).add(header.stamp.sec * 10**9 + header.stamp.nanosec)
    assert counted == {name: t['message_count'] for name, t in by_topic.items()
                       if t['message_count']}
    assert counted['/joint_states'] == counted['/head_pose'] == published == 21
    whole_states = sorted(set.intersection(*stamps.values()))
    assert len(whole_states) == published
    run = read_run(bag)
    offsets_ns = np.round((run.time - run.time[0]) * 1e9).astype(np.int64)
    assert offsets_ns.tolist() == [s - whole_states[0] for s in whole_states]


@pytest.mark.nodes
def test_the_humble_reader_refuses_what_humble_cannot_open(tmp_path, domain_id):
    """This distribution's default bag (metadata 9: QoS as a list; MCAP) is no Humble bag."""
    import humble_rosbag2
    bag = tmp_path / 'newest'
    record_a_short_run(bag, domain_id, distribution='kilted')
    with pytest.raises(humble_rosbag2.HumbleCannotRead, match='offered_qos_profiles'):
        humble_rosbag2.read_metadata(bag)
    document = (bag / 'metadata.yaml').read_text()
    assert 'storage_identifier: mcap' in document
    patched = tmp_path / 'patched'
    shutil.copytree(bag, patched)
    (patched / 'metadata.yaml').write_text(re.sub(r'version: 9', 'version: 3', document, 1))
    with pytest.raises(humble_rosbag2.HumbleCannotRead, match='only sqlite3'):
        humble_rosbag2.read_messages(patched, humble_rosbag2.read_metadata(patched))


@pytest.mark.quick
@pytest.mark.parametrize('environ, expected', [({'ROS_DISTRO': 'humble'}, 'humble'),
                                               ({'ROS_DISTRO': 'Jazzy '}, 'jazzy')])
def test_the_running_distribution_is_ros_distro_where_set(environ, expected):
    from multileg_ros.ros.distributions import running_distribution
    assert running_distribution(environ) == expected


@pytest.mark.quick
def test_without_ros_distro_it_is_the_installed_rclpys():
    """rclpy's own version names the distribution: 7.x Jazzy, 9.x Kilted (3.x Humble)."""
    import importlib.metadata
    from multileg_ros.ros.distributions import running_distribution
    major = int(importlib.metadata.version('rclpy').split('.')[0])
    assert running_distribution({}) == {3: 'humble', 7: 'jazzy', 9: 'kilted'}[major]
