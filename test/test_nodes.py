"""sim_node and gait_node as real processes talking over DDS on loopback."""

import math
import re
import time
from pathlib import Path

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
from multileg_ros.core.offline import run as run_offline
from helpers import Output, start_console_script, stop

pytestmark = pytest.mark.nodes

STATE_TOPICS = ['joint_states', 'head_pose', 'head_twist']
FLOODER = Path(__file__).resolve().parent.parent / 'benchmarks' / 'flooder.py'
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
    # At five times real time, a delivery pause of 0.2 s would pass the default command_timeout
    # of one simulated second and zero the force: this test is about the walk, not the timeout.
    sim = start_console_script('sim_node', {'real_time_factor': 5.0, 'publish_rate': 20.0,
                                            'command_timeout': 20.0}, domain_id)
    gait = start_console_script('gait_node', {'gait': 'constant', 'use_sim_time': True},
                                domain_id)
    try:
        joints = collect(participant, JointState, 'joint_states')
        poses = collect(participant, PoseStamped, 'head_pose')
        applied = collect(participant, JointState, 'applied_forces')
        # The walk is measured from the gait's first force on, however late the gait starts:
        # 12 simulated seconds to settle, then 15.
        def pushing(msg):
            return bool(msg.effort) and msg.effort[0] > 0.0
        participant.spin_until(lambda: any(map(pushing, applied)), 60.0,
                               "the gait's force applied")
        pushed_from = stamp_s(next(filter(pushing, applied)))
        participant.spin_until(lambda: poses and stamp_s(poses[-1]) >= pushed_from + 27.0,
                               60.0, f'head_pose past t = {pushed_from + 27.0:g}')
    finally:
        sim_status, sim_log = stop(sim)
        gait_status, gait_log = stop(gait)
    assert joints[-1].name == [f'joint{j}' for j in range(1, 10)]
    assert len(joints[-1].position) == len(joints[-1].velocity) == len(joints[-1].effort) == 9
    late = [(stamp_s(m), m.pose.position.x, m.pose.position.y) for m in poses
            if pushed_from + 12.0 <= stamp_s(m) <= pushed_from + 27.0]
    t, x, y = np.array(late).T
    speed = np.polyfit(t, np.hypot(x, y), 1)[0]
    assert 'command_timeout' not in sim_log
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
    offline = run_offline(ChainParameters(), make_gait('direct'), 50.0, method='rk4', step=0.01,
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
        # sim_node waits for its readers' acknowledgements before it exits: every state is in
        # this reader, to be taken.
        participant.spin_until(lambda: joints and stamp_s(joints[-1]) >= 20.0 - 1e-9, 30.0,
                               'the state at t = 20 s')
    finally:
        status, log = stop(walk)
    assert status == 0, log
    assert 'gait_node' in log and 'reached duration 20 s' in log
    stamps = np.array([conversions.time_ns_of(m.header.stamp) for m in joints])
    np.testing.assert_array_equal(stamps, np.arange(2001) * 10 ** 7)
    offline = run_offline(ChainParameters(), make_gait('direct'), 20.0, method='rk4', step=0.01,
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


def test_bad_commands_are_rejected_and_node_keeps_running(participant, domain_id):
    """Malformed commands and one beyond max_force are refused with the reason; the node
    keeps the last good command and its state stays finite.  Each command goes on being sent
    until the node shows it took it (applied_forces) or refused it (its warning, throttled to
    one a second)."""
    sim = start_console_script('sim_node', {'publish_rate': 20.0, 'command_timeout': 100.0},
                               domain_id)
    output = Output(sim)
    try:
        joints = collect(participant, JointState, 'joint_states')
        applied = collect(participant, JointState, 'applied_forces')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.spin_until(lambda: len(joints) >= 3, 20.0, 'joint_states')
        participant.publish_until(
            publisher, conversions.forces_msg([1.1] * 10),
            lambda: any(m.effort and m.effort[0] == 1.1 for m in applied), 20.0,
            'the good command applied')
        for data, reason in (([1.0, 2.0, 3.0], 'expected 10 forces, got 3'),
                             ([1.0, math.nan] + [1.0] * 8, 'force 2 of 10 is nan'),
                             ([1.1, 1.1, 1e308] + [1.1] * 7,
                              'force on link 3 is 1e+308, beyond max_force 2000')):
            line = f'rejected link_forces command ({reason})'
            participant.publish_until(publisher, Float64MultiArray(data=data),
                                      lambda: output.has(line), 20.0, line)
        seen = len(joints)
        participant.spin_until(lambda: len(joints) >= seen + 10, 10.0,
                               'joint_states after the bad commands')
    finally:
        status, log = stop(sim, output=output)
    assert status == 0, log
    assert all(max(m.effort, default=0.0) <= 1.1 for m in applied)
    assert all(math.isfinite(p) for m in joints for p in m.position)


def test_pause_reset_and_sigint(participant, domain_id):
    """Paused, no state beyond the pause's instant is published; a reset publishes the initial
    state at once; unpaused, the states go on.  States are told apart by their stamps: at
    real-time factor 1 a stamp is the wall time of the run's start plus the simulated time."""
    # sim_node starts once it has heard this test's reader.  Joining a running sim_node, this
    # test's reader was seen on Jazzy (about one run in two on one machine) to get the first
    # states of the run 2 s late and then none (a late listener alone does not show it).
    sim = start_console_script('sim_node', {'publish_rate': 20.0, 'perturbation': 0.0,
                                            'command_timeout': 100.0,
                                            'wait_for_subscribers': 1,
                                            'wait_for_topics': ['head_pose']}, domain_id)
    try:
        # Matched, hearing the states live and the clients ready before the run is driven:
        # no discovery runs beside the part that is timed.
        poses = collect(participant, PoseStamped, 'head_pose', matched_timeout=20.0)
        participant.spin_until(lambda: poses, 20.0, 'the first state')
        participant.client(SetBool, '/sim_node/pause')
        participant.client(Trigger, '/sim_node/reset')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.publish_until(publisher, conversions.forces_msg([1.1] * 10),
                                  lambda: poses and poses[-1].pose.position.x > 0.2, 20.0,
                                  'the body walking')
        answer = participant.call(SetBool, '/sim_node/pause', SetBool.Request(data=True))
        assert answer.success
        paused_at = float(re.search(r'paused at t = (\S+) s', answer.message).group(1))
        # The first state (t = 0), published once this reader was heard.
        origin = conversions.time_ns_of(poses[0].header.stamp)
        assert (poses[0].pose.position.x, poses[0].pose.position.y) == (0.0, 0.0)

        def simulated(pose):
            return (conversions.time_ns_of(pose.header.stamp) - origin) * 1e-9

        last_due = math.floor(paused_at / 0.05 + 1e-6) * 0.05
        participant.spin_until(lambda: simulated(poses[-1]) >= last_due - 1e-6, 10.0,
                               f'the last state before the pause (t = {last_due:g})')
        # Nothing comes while paused (a window a running node would fill with 10 states).
        participant.spin_for(0.5)
        assert max(simulated(p) for p in poses) <= paused_at + 1e-6
        paused_count = len(poses)
        answer = participant.call(Trigger, '/sim_node/reset', Trigger.Request())
        assert answer.success
        participant.spin_until(lambda: len(poses) > paused_count, 5.0, 'the reset state')
        reset_pose = poses[paused_count]
        assert (reset_pose.pose.position.x, reset_pose.pose.position.y) == (0.0, 0.0)
        assert conversions.yaw_of(reset_pose.pose.orientation) == pytest.approx(0.01, abs=1e-12)
        assert conversions.time_ns_of(reset_pose.header.stamp) > origin
        assert participant.call(SetBool, '/sim_node/pause', SetBool.Request(data=False)).success
        participant.spin_until(lambda: len(poses) > paused_count + 5, 5.0, 'running again')
    finally:
        status, log = stop(sim)
    assert status == 0, log


@pytest.mark.parametrize('kind, flooders', [('malformed', 1), ('out_of_range', 1),
                                             ('valid', 1), ('malformed', 2)])
def test_command_flood_keeps_the_step_and_publish_rate(participant, domain_id, kind, flooders):
    """Other processes flood link_forces as fast as they can; at a listener that does
    nothing else, the real-time sim's 100 Hz states keep arriving (counted by arrival, not by
    stamp: a node that stalled and caught up in a burst fails) and ~/pause answers, asked once
    every ten states through the flood.  Its subject is timing: its margins (95 % of the states
    due, no gap of 0.5 s, the median answer within 0.5 s) are what it tests.  A request can
    wait for the middleware: when the flood fills sim_node's shared-memory queue, the request
    is dropped there and sent again at its writer's next heartbeat (Fast DDS: every 3 s), so
    one answer in a few hundred takes up to 3 s, and more if it is dropped again; every
    answer is to come within 10 s."""
    import subprocess
    import sys
    from multileg_ros.cli.processes import ros_environment
    sim = start_console_script('sim_node', {}, domain_id)
    flood_s = 5.0
    try:
        arrivals = []
        participant.node.create_subscription(
            JointState, 'joint_states', lambda _: arrivals.append(time.monotonic()),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        participant.spin_until(lambda: len(arrivals) > 50, 30.0, 'the first states')
        flood = [subprocess.Popen([sys.executable, str(FLOODER),
                                   kind, str(flood_s)], env=ros_environment(domain_id),
                                  stdout=subprocess.PIPE, text=True)
                 for _ in range(flooders)]
        outputs = [Output(process) for process in flood]
        # The listener keeps taking states while the flooders start: no backlog is counted.
        participant.spin_until(lambda: all(o.lines for o in outputs), 30.0, 'the flood')
        start = time.monotonic()
        pause = participant.node.create_client(SetBool, '/sim_node/pause')
        participant.spin_until(pause.service_is_ready, 10.0, '~/pause during the flood')

        def flooding():
            return any(process.poll() is None for process in flood)

        answer_times = []
        while flooding():
            asked, states_then = time.monotonic(), len(arrivals)
            answer = pause.call_async(SetBool.Request(data=False))
            participant.spin_until(answer.done, 10.0, 'an answer of ~/pause during the flood')
            answer_times.append(time.monotonic() - asked)
            participant.spin_until(lambda: len(arrivals) >= states_then + 10 or not flooding(),
                                   30.0, 'ten more states')
        end = time.monotonic()
        reports = [output.text().split('\n')[1].split() for output in outputs]
    finally:
        status, log = stop(sim)
    assert status == 0, log
    sent = sum(int(report[1]) for report in reports)
    rate = sent / flood_s
    assert rate > 2000, f'the flood was only {rate:.0f} commands/s'
    window = [t for t in arrivals if start <= t <= end]
    due = (end - start) / 0.01
    gaps = np.diff([start] + window + [end])
    assert len(window) >= 0.95 * due, (f'{len(window)} of {due:.0f} states arrived at '
                                       f'{rate:.0f} commands/s')
    assert np.max(gaps) < 0.5, f'states stopped for {np.max(gaps):.2f} s'
    assert np.median(answer_times) < 0.5, f'answers of ~/pause: {np.round(answer_times, 3)}'
    if kind == 'valid':
        assert 'rejected link_forces' not in log
    else:
        reason = 'beyond max_force 2000' if kind == 'out_of_range' else 'rejected'
        assert 'rejected link_forces command' in log and reason in log, log


def test_lock_step_asks_again_after_a_command_beyond_max_force(participant, domain_id):
    """The participant plays the gait: it answers the first /clock tick with a refused
    command, again until sim_node says it refused one (sim_node may hear this writer only
    after it matched sim_node's reader); sim_node takes no step for it, asks for the same
    instant again and then takes the good answers to the end."""
    from rclpy.qos import DurabilityPolicy
    from rosgraph_msgs.msg import Clock
    sim = start_console_script('sim_node', {'lock_step': True, 'duration': 0.05}, domain_id)
    output = Output(sim)
    ticks = []
    refusal = 'force on link 1 is 3000, beyond max_force 2000'
    try:
        participant.node.create_subscription(
            Clock, '/clock', ticks.append,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.spin_until(lambda: ticks, 20.0, 'the first /clock tick')
        first = conversions.time_ns_of(ticks[0].clock)
        participant.publish_until(publisher, conversions.forces_msg([3000.0] * 10),
                                  lambda: output.has(refusal), 20.0, 'sim_node refusing')
        refused_by = len(ticks)
        participant.spin_until(lambda: len(ticks) > refused_by, 10.0, 'the tick asked again')
        assert [conversions.time_ns_of(tick.clock) for tick in ticks] == [first] * len(ticks)
        answered = 0
        while sim.poll() is None and answered < 100:
            count = len(ticks)
            publisher.publish(conversions.forces_msg([1.1] * 10))
            answered += 1
            participant.spin_until(lambda: len(ticks) > count or sim.poll() is not None, 10.0,
                                   'the next tick')
    finally:
        status, log = stop(sim, output=output)
    assert status == 0, log
    assert 'reached duration 0.05 s' in log
    assert conversions.time_ns_of(ticks[-1].clock) > first


def test_a_state_that_turns_non_finite_is_reported_once_and_reset_recovers(participant,
                                                                           domain_id):
    """A step far too long for a stiff body (RK4 unstable: h c_y = 10^4) makes the state
    overflow within a few steps of a valid command: the node names the first bad coordinate
    once, keeps its last finite state (no state beyond it is published) and answers ~/reset.
    Unforced and unperturbed, the straight body at rest is an exact equilibrium, so after the
    reset it stays finite.  At real-time factor 1 a stamp is the wall time of the run's
    start plus the simulated time."""
    sim = start_console_script('sim_node', {'integration_step': 0.1, 'publish_rate': 10.0,
                                            'drag_across': 1e5, 'perturbation': 0.0,
                                            'command_timeout': 100.0},
                               domain_id)
    output = Output(sim)
    failure = 'state became non-finite'
    try:
        joints = collect(participant, JointState, 'joint_states')
        publisher = participant.node.create_publisher(Float64MultiArray, 'link_forces', 10)
        participant.publish_until(publisher, conversions.forces_msg([1.1] * 10),
                                  lambda: output.has(failure), 30.0, 'the state failing')
        failed_at = float(re.search(r'non-finite at t = (\S+) s', output.text_so_far())
                          .group(1))
        participant.spin_for(0.5)  # a window a node that kept going would fill with 5 states
        publisher.publish(conversions.forces_msg([0.0] * 10))
        reset_asked_ns = time.time_ns()
        answer = participant.call(Trigger, '/sim_node/reset', Trigger.Request())
        assert answer.success
        participant.spin_until(lambda: joints and conversions.time_ns_of(joints[-1].header.stamp)
                               >= reset_asked_ns + 10 ** 9, 10.0,
                               'joint_states a second after ~/reset')
    finally:
        status, log = stop(sim, output=output)
    assert status == 0, log
    failures = [line for line in log.splitlines() if failure in line]
    assert len(failures) == 1, log
    assert '(first ' in failures[0] and 'call ~/reset' in failures[0]
    # The first state (t = 0) is in the history a late subscriber gets.
    stamps = np.array([conversions.time_ns_of(m.header.stamp) for m in joints])
    before_reset = stamps[stamps < reset_asked_ns]
    assert np.all((before_reset - stamps[0]) * 1e-9 <= failed_at + 1e-6)
    assert len(stamps) - len(before_reset) >= 10
    assert all(math.isfinite(p) for m in joints for p in m.position)


@pytest.mark.parametrize('script, parameters, message', [
    ('sim_node', {'integration_step': 0.0}, 'integration_step must be greater than 0'),
    ('sim_node', {'integration_step': -1.0}, 'integration_step = -1.0 refused'),
    ('sim_node', {'integration_step': 0.003}, 'of integration_step 0.003 s'),
    ('sim_node', {'publish_rate': 30.0}, 'publish_rate 30 Hz does not divide the step rate'),
    ('sim_node', {'marker_rate': 7.0}, 'marker_rate 7 Hz does not divide the step rate 100'),
    ('sim_node', {'mass': 0.0}, 'mass must be greater than 0'),
    ('gait_node', {'gait': 'tripod'}, "gait must be one of constant, direct, retrograde, got"),
    ('gait_node', {'period': -1.0}, 'period = -1.0 refused'),
    ('gait_node', {'gait': 'direct', 'amplitude': 1500.0, 'offset': -800.0},
     'amplitude 1500 + |offset| 800 = peak force 2300 exceeds max_force 2000'),
    ('gait_node', {'gait': 'constant', 'offset': 2500.0}, 'offset = 2500.0 refused'),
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


def test_sim_node_without_its_interface_packages_says_so_and_runs_on(participant, domain_id,
                                                                    tmp_path):
    # A package on PYTHONPATH that fails to import stands for one that is not installed.
    for package in ('tf2_msgs', 'simulation_interfaces'):
        (tmp_path / package).mkdir()
        (tmp_path / package / '__init__.py').write_text(
            f"raise ImportError('{package} left out by the test')\n")
    sim = start_console_script('sim_node', {'real_time_factor': 0.0, 'duration': 2.0,
                                            'wait_for_subscribers': 1,
                                            'wait_for_topics': ['joint_states']}, domain_id,
                               extra_env={'PYTHONPATH': str(tmp_path)})
    output = Output(sim)
    try:
        joints = collect(participant, JointState, 'joint_states')
        participant.spin_until(lambda: joints, 60.0, 'a joint state')
        participant.spin_until(lambda: sim.poll() is not None, 60.0, 'sim_node to finish')
    finally:
        status, log = stop(sim, output=output)
    assert status == 0, log
    assert 'tf2_msgs is not installed: no /tf' in log, log
    assert 'simulation_interfaces is not installed: only ~/reset and ~/pause are served' in log
    assert joints[0].name == [f'joint{j}' for j in range(1, 10)]
