"""States keep flowing while a gait drives the body, and both nodes exit promptly on SIGINT.

A round: sim_node at real time and gait_node (direct wave) in their own processes, a listener
in the test process.  Once the gait's forces are applied, the listener counts joint_states for
a window; then both nodes get SIGINT.  A round passes when at least 95 % of the states due in
the window arrive, no gap between arrivals (the window's ends included) exceeds 10 publish
periods, and both processes exit 0 within 5 s.
"""

import gc
import time

import pytest

from ros_helpers import Output, start_console_script

# Run by hand with --count 25: Kilted 50 of 50, Jazzy 46 of 50 (one 0.34 s pause each, see the
# README's 'A known pause on Jazzy').
ROUNDS = 2
WINDOW_S = 3.0
PUBLISH_PERIOD_S = 0.01
EXIT_TIMEOUT_S = 5.0


def count_states(participant, window_s):
    """Arrival times of joint_states during ``window_s`` seconds from the moment the gait's
    forces are first applied, on the monotonic clock, with the window's start and end."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    arrivals, forced = [], []
    participant.node.create_subscription(JointState, 'joint_states',
                                         lambda _: arrivals.append(time.monotonic()), qos)
    participant.node.create_subscription(
        JointState, 'applied_forces',
        lambda msg: forced.append(any(abs(f) > 0.0 for f in msg.effort)), qos)
    participant.spin_until(lambda: any(forced) and arrivals, 60.0, 'the gait driving the body')
    # The test process has made many objects by now: its full collections took 0.3 s, which
    # the listener would count as the node's gaps.
    gc.collect()
    gc.disable()
    try:
        start = time.monotonic()
        participant.spin_for(window_s)
        end = time.monotonic()
    finally:
        gc.enable()
    return [t for t in arrivals if start <= t <= end], start, end


@pytest.mark.parametrize('round_index', range(ROUNDS))
def test_states_flow_under_a_gait_and_both_nodes_exit_on_sigint(participant, domain_id,
                                                                round_index):
    sim = start_console_script('sim_node', {}, domain_id)
    gait = start_console_script('gait_node', {'gait': 'direct'}, domain_id)
    outputs = [Output(sim), Output(gait)]
    try:
        arrivals, start, end = count_states(participant, WINDOW_S)
    finally:
        interrupted = time.monotonic()
        for process in (sim, gait):
            process.send_signal(2)
    statuses = []
    for process, output in zip((sim, gait), outputs):
        remaining = max(0.0, interrupted + EXIT_TIMEOUT_S - time.monotonic())
        try:
            statuses.append(process.wait(remaining))
        except Exception:
            process.kill()
            pytest.fail(f'no exit within {EXIT_TIMEOUT_S} s of SIGINT:\n{output.text()}')
    due = (end - start) / PUBLISH_PERIOD_S
    edges = [start] + arrivals + [end]
    gaps = [(b - a, a - start) for a, b in zip(edges[:-1], edges[1:])]
    largest_gap, gap_at = max(gaps)
    log = ''.join(output.text() for output in outputs)
    assert len(arrivals) >= 0.95 * due, f'{len(arrivals)} of {due:.0f} states arrived:\n{log}'
    assert largest_gap <= 10 * PUBLISH_PERIOD_S, (f'a gap of {largest_gap:.3f} s, '
                                                  f'{gap_at:.3f} s into the window:\n{log}')
    assert statuses == [0, 0], f'exit statuses {statuses}:\n{log}'
