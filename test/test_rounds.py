"""States keep flowing while a gait drives the body, and both nodes exit promptly on SIGINT.

A round: sim_node at real time, gait_node (direct wave) and a listener, each in its own
process.  Once the gait's forces are applied, the listener counts joint_states for a window;
then both nodes get SIGINT.  A round passes when at least 95 % of the states due in the window
arrive, no gap between arrivals (the window's ends included) exceeds 10 publish periods, and
both processes exit 0 within 5 s.

The rounds run under two middleware settings.  ``localhost``: the suite's own,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, under which Fast DDS adds its shared-memory
transport.  There one failure has a known signature and a cause outside the package ("A
known pause" in docs/nodes.md): every state arrives, but once in the window they all arrive
0.30-0.37 s late (``KNOWN_PAUSE_S``), at the first periodic announcement of sim_node's
participant.  Such a round, and only such a round, is reported as an expected failure (``x``,
with the pause's size), never as a pass.  ``udp``: the package's profile
``config/fastdds_localhost_udp.xml`` (UDP on loopback, no shared memory), under which every
round must pass, the known pause included.
"""

import json
from pathlib import Path
import subprocess
import sys
import time

import pytest

from multileg_ros.ros.distributions import running_distribution
from helpers import (abort_showing_stacks, kill_showing_stacks, Output,
                         start_console_script, start_process)

pytestmark = pytest.mark.nodes

HERE = Path(__file__).resolve().parent
UDP_PROFILE = HERE.parent / 'config' / 'fastdds_localhost_udp.xml'
# Fast DDS 2 (Humble, Jazzy) reads the first name, Fast DDS 3 (Kilted) the second.
PROFILE_VARIABLE = {'humble': 'FASTRTPS_DEFAULT_PROFILES_FILE',
                    'jazzy': 'FASTRTPS_DEFAULT_PROFILES_FILE'}
MIDDLEWARE = {
    'localhost': {},
    'udp': {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
            PROFILE_VARIABLE.get(running_distribution(), 'FASTDDS_DEFAULT_PROFILES_FILE'):
                str(UDP_PROFILE)},
}
# Run by hand with --count 25 (see "A known pause" in docs/nodes.md for the counts).
ROUNDS = 2
WINDOW_S = 3.0
PUBLISH_PERIOD_S = 0.01
EXIT_TIMEOUT_S = 5.0
KNOWN_PAUSE_S = (0.30, 0.37)


def count_states(domain_id, window_s, middleware, after_s=KNOWN_PAUSE_S[1]):
    """Arrival times of joint_states at a listener in its own process, from the moment the
    gait's forces are first applied until ``after_s`` beyond a window of ``window_s``
    seconds, on the monotonic clock, with the window's start and end."""
    listener = start_process([sys.executable, str(HERE / 'round_listener.py'), str(window_s),
                              str(after_s)], domain_id, middleware)
    try:
        output, _ = listener.communicate(timeout=90.0 + window_s + after_s)
    except subprocess.TimeoutExpired:
        abort_showing_stacks(listener)
        pytest.fail('the listener did not finish:\n' + listener.communicate()[0])
    assert listener.returncode == 0, output
    counted = json.loads([line for line in output.splitlines() if line.startswith('{')][-1])
    return counted['arrivals'], counted['start'], counted['end']


@pytest.mark.parametrize('middleware', sorted(MIDDLEWARE))
@pytest.mark.parametrize('round_index', range(ROUNDS))
def test_states_flow_under_a_gait_and_both_nodes_exit_on_sigint(domain_id, middleware,
                                                                round_index):
    settings = MIDDLEWARE[middleware]
    sim = start_console_script('sim_node', {}, domain_id, extra_env=settings)
    gait = start_console_script('gait_node', {'gait': 'direct'}, domain_id, extra_env=settings)
    outputs = [Output(sim), Output(gait)]
    try:
        arrivals_and_after, start, end = count_states(domain_id, WINDOW_S, settings)
    finally:
        interrupted = time.monotonic()
        for process in (sim, gait):
            process.send_signal(2)
    statuses = []
    for process, output in zip((sim, gait), outputs):
        remaining = max(0.0, interrupted + EXIT_TIMEOUT_S - time.monotonic())
        try:
            statuses.append(process.wait(remaining))
        except subprocess.TimeoutExpired:
            pytest.fail(f'no exit within {EXIT_TIMEOUT_S} s of SIGINT:\n'
                        + kill_showing_stacks(process, output))
    log = ''.join(output.text() for output in outputs)
    assert statuses == [0, 0], f'exit statuses {statuses}:\n{log}'
    verdict, detail = judge_arrivals(arrivals_and_after, start, end)
    if verdict == 'known pause' and middleware == 'localhost':
        pytest.xfail(detail)
    assert verdict == 'pass', f'{detail}:\n{log}'


def judge_arrivals(arrivals_and_after, start, end, period=PUBLISH_PERIOD_S):
    """``('pass' | 'known pause' | 'fail', what was seen)`` for the arrival times of a window
    from ``start`` to ``end`` and of the moments after it."""
    due = (end - start) / period
    arrivals = [t for t in arrivals_and_after if start <= t <= end]
    edges = [start] + arrivals + [end]
    largest_gap, gap_at = max((b - a, a - start) for a, b in zip(edges[:-1], edges[1:]))
    if len(arrivals) >= 0.95 * due and largest_gap <= 10 * period:
        return 'pass', f'{len(arrivals)} of {due:.0f} states, largest gap {largest_gap:.3f} s'
    # The known pause, also where it crosses the window's end: the one long gap between
    # arrivals, the states it held arriving in a burst at its end.
    edges = [start] + [t for t in arrivals_and_after if t >= start]
    pauses = [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b - a > 10 * period and a < end]
    if len(pauses) == 1:
        (paused, resumed), = pauses
        held = (min(resumed, end) - paused) / period
        held_past_end = held if resumed > end else 0.0
        burst = sum(1 for t in arrivals_and_after if resumed <= t <= resumed + 0.1)
        if (KNOWN_PAUSE_S[0] <= resumed - paused <= KNOWN_PAUSE_S[1]
                and len(arrivals) + held_past_end >= 0.95 * due and burst >= 0.9 * held):
            return 'known pause', (f'the known pause: {resumed - paused:.3f} s, '
                                   f'{paused - start:.3f} s into the window')
    pauses = ', '.join(f'{b - a:.3f} s from {a - start:.3f} s' for a, b in pauses)
    return 'fail', (f'{len(arrivals)} of {due:.0f} states arrived, largest gap {largest_gap:.3f} '
                    f's at {gap_at:.3f} s into the window; gaps over 10 periods counting the '
                    f'{KNOWN_PAUSE_S[1]} s after it: {pauses or "none"}')


def steady(start, end, period=PUBLISH_PERIOD_S):
    return [start + period * (k + 0.5) for k in range(int(round((end - start) / period)))]


def held(arrivals, paused, resumed):
    """``arrivals`` with those in ``[paused, resumed)`` arriving at ``resumed`` instead."""
    return sorted(resumed if paused <= t < resumed else t for t in arrivals)


@pytest.mark.parametrize('arrivals, verdict', [
    (steady(0.0, 3.37), 'pass'),
    (held(steady(0.0, 3.37), 1.0, 1.34), 'known pause'),
    (held(steady(0.0, 3.37), 2.8, 3.14), 'known pause'),
    (held(steady(0.0, 3.37), 1.0, 1.2), 'fail'),
    (held(held(steady(0.0, 3.37), 0.5, 0.84), 2.0, 2.34), 'fail'),
    ([t for t in steady(0.0, 3.37) if not 1.0 <= t < 1.34], 'fail'),
    ([t for t in steady(0.0, 3.37) if not 2.8 <= t < 3.14], 'fail'),
    (held(steady(0.0, 3.37), 1.0, 1.6), 'fail'),
], ids=['steady', 'pause inside', 'pause over the end', 'short stall', 'two pauses',
        'states lost in a pause', 'states lost at the end', 'long stall'])
def test_only_the_known_pause_is_an_expected_failure(arrivals, verdict):
    assert judge_arrivals(arrivals, 0.0, 3.0)[0] == verdict
