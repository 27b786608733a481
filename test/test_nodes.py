"""sim_node and gait_node as real processes talking over DDS on loopback."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from multileg_ros.ros import conversions
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.simulation import simulate
from ros_helpers import start_console_script, stop

STATE_TOPICS = ['joint_states', 'head_pose', 'head_twist']
DEEP = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)


def collect(participant, msg_type, topic, matched_timeout=None):
    """Subscribe; with ``matched_timeout``, wait until a publisher has matched."""
    received = []
    subscription = participant.node.create_subscription(msg_type, topic, received.append, DEEP)
    if matched_timeout is not None:
        participant.spin_until(lambda: subscription.get_publisher_count() > 0, matched_timeout,
                               f'a publisher of {topic}')
    return received


def stamp_s(msg):
    return conversions.time_ns_of(msg.header.stamp) * 1e-9


def test_constant_gait_walks_at_f_over_cx(participant, domain_id):
    sim = start_console_script('sim_node', {'real_time_factor': 5.0, 'publish_rate': 20.0},
                               domain_id)
    gait = start_console_script('gait_node', {'gait': 'constant', 'use_sim_time': True},
                                domain_id)
    try:
        joints = collect(participant, JointState, 'joint_states')
        poses = collect(participant, PoseStamped, 'head_pose')
        participant.spin_until(lambda: poses and stamp_s(poses[-1]) >= 30.0, 40.0,
                               'head_pose past t = 30')
    finally:
        sim_status, sim_log = stop(sim)
        gait_status, gait_log = stop(gait)
    assert joints[-1].name == [f'joint{j}' for j in range(1, 10)]
    assert len(joints[-1].position) == len(joints[-1].velocity) == len(joints[-1].effort) == 9
    late = [(stamp_s(m), m.pose.position.x, m.pose.position.y) for m in poses
            if stamp_s(m) >= 15.0]
    t, x, y = np.array(late).T
    speed = np.polyfit(t, np.hypot(x, y), 1)[0]
    assert speed == pytest.approx(1.1 / 0.5, rel=0.02)
    assert (sim_status, gait_status) == (0, 0), sim_log + gait_log


def test_lock_step_matches_offline_zero_order_hold(participant, domain_id):
    sim = start_console_script('sim_node', {'lock_step': True, 'duration': 50.0}, domain_id)
    try:
        joints = collect(participant, JointState, 'joint_states', matched_timeout=20.0)
    except BaseException:
        stop(sim)
        raise
    gait = start_console_script('gait_node', {'gait': 'direct', 'lock_step': True}, domain_id)
    try:
        participant.spin_until(lambda: joints and stamp_s(joints[-1]) >= 50.0 - 1e-9, 120.0,
                               'joint_states up to t = 50')
        participant.spin_for(0.5)
    finally:
        sim_status, sim_log = stop(sim)
        gait_status, gait_log = stop(gait)
    assert (sim_status, gait_status) == (0, 0), sim_log + gait_log
    offline = simulate(ChainParameters(), make_gait('direct'), 50.0, method='rk4', step=0.01,
                       hold_interval=0.01, output_interval=0.01, perturbation=1e-9, seed=0)
    stamps = np.array([conversions.time_ns_of(m.header.stamp) for m in joints])
    # Every step from the first one after the subscription matched, none twice.
    assert stamps[0] <= 10 ** 7 and stamps[-1] == 50 * 10 ** 9
    np.testing.assert_array_equal(np.diff(stamps), 10 ** 7)
    published = np.array([m.position for m in joints])
    expected = offline.joint_angles[np.round(stamps / 1e7).astype(int)]
    assert np.max(np.abs(expected)) > 1e-9
    np.testing.assert_allclose(published, expected, rtol=0, atol=1e-9)


def test_walk_runs_both_nodes_in_one_process_like_two(participant, domain_id, tmp_path):
    """walk hosts sim_node and gait_node on one executor: every step of the lock-step run
    equals the offline zero-order-hold run, and the process ends by itself at the duration."""
    import yaml
    from geometry_msgs.msg import TwistStamped
    params_file = tmp_path / 'walk.yaml'
    params_file.write_text(yaml.safe_dump({
        'sim_node': {'ros__parameters': {'lock_step': True, 'duration': 20.0,
                                         'wait_for_subscribers': 1,
                                         'wait_for_topics': STATE_TOPICS}},
        'gait_node': {'ros__parameters': {'gait': 'direct', 'lock_step': True}}}))
    walk = start_console_script('walk', {}, domain_id, ['--params-file', str(params_file)])
    try:
        joints = collect(participant, JointState, 'joint_states')
        collect(participant, PoseStamped, 'head_pose')
        collect(participant, TwistStamped, 'head_twist')
        participant.spin_until(lambda: walk.poll() is not None, 60.0, 'walk to end by itself')
        participant.spin_for(0.5)
    finally:
        status, log = stop(walk)
    assert status == 0, log
    assert 'gait_node' in log and 'reached duration 20 s' in log
    stamps = np.array([conversions.time_ns_of(m.header.stamp) for m in joints])
    np.testing.assert_array_equal(stamps, np.arange(2001) * 10 ** 7)
    offline = simulate(ChainParameters(), make_gait('direct'), 20.0, method='rk4', step=0.01,
                       hold_interval=0.01, output_interval=0.01, perturbation=1e-9, seed=0)
    np.testing.assert_allclose(np.array([m.position for m in joints]), offline.joint_angles,
                               rtol=0, atol=1e-9)


def test_gait_switch_by_parameter_and_refusal(participant, domain_id):
    gait = start_console_script('gait_node', {'gait': 'constant', 'publish_rate': 50.0},
                                domain_id)
    try:
        commands = collect(participant, Float64MultiArray, 'link_forces')
        participant.spin_until(lambda: len(commands) >= 5, 20.0, 'constant commands')
        assert np.allclose(commands[-1].data, 1.1)
        results = participant.set_parameters('gait_node', gait='direct')
        assert results[0].successful
        switched_at = len(commands)
        # Seen within one period (6 s) of the switch.
        participant.spin_until(lambda: any(np.ptp(c.data) > 0.5 for c in commands[switched_at:]),
                               6.0, 'a direct-wave command after the switch')
        forces = np.array(next(c.data for c in commands[switched_at:]
                               if np.ptp(c.data) > 0.5)) - 1.1
        # A direct wave: f_i - 1.1 = 1.1 sin(w t + 2 pi i / 10) for some w t.
        candidates = np.linspace(0, 2 * math.pi, 3601)
        index = np.arange(1, 11)
        misfit = [np.max(np.abs(1.1 * np.sin(c + 2 * math.pi * index / 10) - forces))
                  for c in candidates]
        assert min(misfit) < 0.02, forces
        refused = participant.set_parameters('gait_node', gait='tripod')
        assert not refused[0].successful
        assert 'constant, direct, retrograde' in refused[0].reason
        assert participant.get_parameter('gait_node', 'gait') == 'direct'
        refused = participant.set_parameters('gait_node', period=-1.0)
        assert not refused[0].successful and 'period' in refused[0].reason
    finally:
        status, log = stop(gait)
    assert status == 0, log


def test_malformed_commands_are_rejected_and_node_keeps_running(participant, domain_id):
    sim = start_console_script('sim_node', {'publish_rate': 20.0}, domain_id)
    try:
        joints = collect(participant, JointState, 'joint_states')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.spin_until(lambda: len(joints) >= 3, 20.0, 'joint_states')
        participant.spin_until(lambda: publisher.get_subscription_count() > 0, 10.0,
                               'sim_node subscribing')
        publisher.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
        participant.spin_for(1.5)
        publisher.publish(Float64MultiArray(data=[1.0, math.nan] + [1.0] * 8))
        seen = len(joints)
        participant.spin_until(lambda: len(joints) >= seen + 10, 10.0,
                               'joint_states after malformed commands')
    finally:
        status, log = stop(sim)
    assert status == 0, log
    assert 'rejected link_forces command (expected 10 forces, got 3)' in log
    assert 'rejected link_forces command (force 2 of 10 is nan)' in log


def test_pause_reset_and_sigint(participant, domain_id):
    sim = start_console_script('sim_node', {'publish_rate': 20.0, 'perturbation': 0.0,
                                            'command_timeout': 100.0}, domain_id)
    try:
        poses = collect(participant, PoseStamped, 'head_pose')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0,
                               'sim_node subscribing')
        publisher.publish(conversions.forces_msg([1.1] * 10))
        participant.spin_until(lambda: poses and poses[-1].pose.position.x > 0.2, 20.0,
                               'the body walking')
        assert participant.call(SetBool, '/sim_node/pause', SetBool.Request(data=True)).success
        participant.spin_for(0.5)
        paused_count = len(poses)
        participant.spin_for(0.5)
        assert len(poses) == paused_count
        answer = participant.call(Trigger, '/sim_node/reset', Trigger.Request())
        assert answer.success
        participant.spin_until(lambda: len(poses) > paused_count, 5.0, 'the reset state')
        reset_pose = poses[paused_count]
        assert (reset_pose.pose.position.x, reset_pose.pose.position.y) == (0.0, 0.0)
        assert conversions.yaw_of(reset_pose.pose.orientation) == pytest.approx(0.01, abs=1e-12)
        assert conversions.time_ns_of(reset_pose.header.stamp) > 0
        assert participant.call(SetBool, '/sim_node/pause', SetBool.Request(data=False)).success
        participant.spin_until(lambda: len(poses) > paused_count + 5, 5.0, 'running again')
    finally:
        status, log = stop(sim)
    assert status == 0, log


@pytest.mark.parametrize('kind', ['malformed', 'valid'])
def test_command_flood_keeps_the_step_and_publish_rate(participant, domain_id, kind):
    """A publisher floods link_forces as fast as it can; the real-time sim keeps >= 95 % of
    its 100 Hz states and answers its services meanwhile."""
    import time
    from geometry_msgs.msg import TwistStamped
    sim = start_console_script('sim_node', {'wait_for_subscribers': 1,
                                            'wait_for_topics': STATE_TOPICS}, domain_id)
    try:
        joints = collect(participant, JointState, 'joint_states')
        collect(participant, PoseStamped, 'head_pose')
        collect(participant, TwistStamped, 'head_twist')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.spin_until(lambda: len(joints) > 50, 30.0, 'the first states')
        commands = ([Float64MultiArray(data=[1.0] * 9), Float64MultiArray(data=[math.nan] * 10),
                     Float64MultiArray(data=[1.0] * 10000), Float64MultiArray(data=[])]
                    if kind == 'malformed' else [Float64MultiArray(data=[1.1] * 10)])
        pause = participant.node.create_client(SetBool, '/sim_node/pause')
        start_ns = time.time_ns()
        sent, answered_after, pending = 0, None, None
        while time.time_ns() - start_ns < 6e9:
            try:
                publisher.publish(commands[sent % len(commands)])
            except Exception:  # a reliable writer the reader cannot keep up with refuses
                pass
            sent += 1
            if sent % 100 == 0:
                participant.executor.spin_once(timeout_sec=0.0)
                if pending is None and time.time_ns() - start_ns > 3e9:
                    pending, asked_ns = pause.call_async(SetBool.Request(data=False)), \
                        time.time_ns()
                if pending is not None and pending.done() and answered_after is None:
                    answered_after = (time.time_ns() - asked_ns) * 1e-9
        end_ns = time.time_ns()
        participant.spin_for(1.0)
    finally:
        status, log = stop(sim)
    assert status == 0, log
    rate = sent / ((end_ns - start_ns) * 1e-9)
    assert rate > 5000, f'the flood was only {rate:.0f} commands/s'
    stamps = [conversions.time_ns_of(m.header.stamp) for m in joints]
    in_window = sum(start_ns <= s <= end_ns for s in stamps)
    due = (end_ns - start_ns) / 1e7
    assert in_window >= 0.95 * due, f'{in_window} of {due:.0f} states at {rate:.0f} commands/s'
    assert answered_after is not None and answered_after < 2.0
    assert ('rejected link_forces' in log) == (kind == 'malformed')


@pytest.mark.parametrize('script, parameters, message', [
    ('sim_node', {'integration_step': 0.0}, 'integration_step must be greater than 0'),
    ('sim_node', {'integration_step': -1.0}, 'integration_step = -1.0 refused'),
    ('sim_node', {'integration_step': 0.003}, 'of integration_step 0.003 s'),
    ('sim_node', {'publish_rate': 30.0}, 'publish_rate 30 Hz does not divide the step rate'),
    ('sim_node', {'marker_rate': 7.0}, 'marker_rate 7 Hz does not divide the step rate 100'),
    ('sim_node', {'mass': 0.0}, 'mass must be greater than 0'),
    ('gait_node', {'gait': 'tripod'}, "gait must be one of constant, direct, retrograde, got"),
    ('gait_node', {'period': -1.0}, 'period = -1.0 refused'),
])
def test_bad_start_parameter_gives_one_line(domain_id, script, parameters, message):
    """One line that names the parameter at fault and its value, and no other parameter."""
    process = start_console_script(script, parameters, domain_id)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 2
    lines = output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'{script}: error: '), output
    assert message in lines[0]
    assert 'frame_id' not in lines[0] and 'Invalid parameter value' not in lines[0]
