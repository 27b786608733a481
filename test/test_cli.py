"""The multileg command line as a user types it; the paper's claims on its output."""

import json
import os
import signal
import time

import numpy as np
import pytest

from helpers import fresh_domain_id, multileg, Output, paper_reproduction, start_multileg


def largest(metrics):
    return max(metrics['late_amplitude'].values())


def onset_key(metrics):
    return np.inf if metrics['onset_time'] is None else metrics['onset_time']


def assert_paper_claims(metrics):
    constant, direct, retrograde = metrics['constant'], metrics['direct'], metrics['retrograde']
    assert constant['onset_time'] is not None, 'constant force: the body oscillates'
    assert onset_key(direct) < onset_key(constant) < onset_key(retrograde)
    assert 1.5 <= largest(direct) / largest(constant) <= 3.0
    assert largest(retrograde) < largest(direct)
    assert (retrograde['late_head_speed'] > constant['late_head_speed']
            > direct['late_head_speed'])


@pytest.mark.parametrize('extra', [pytest.param([], marks=pytest.mark.quick),
                                   pytest.param(['--perturbation', '1e-6'],
                                                marks=pytest.mark.slow)])
def test_reproduce_holds_the_papers_claims(tmp_path, extra):
    if extra:
        out = tmp_path
        result = multileg('reproduce', '--out', out, *extra)
    else:
        result, out = paper_reproduction()
    assert result.returncode == 0, result.stderr
    for name in ('fig2.png', 'fig3.png', 'metrics.json'):
        assert (out / name).stat().st_size > 1000 or name == 'metrics.json'
    metrics = json.loads((out / 'metrics.json').read_text())
    assert set(metrics) == {'constant', 'direct', 'retrograde'}
    for gait in metrics.values():
        assert set(gait) == {'onset_time', 'late_amplitude', 'late_head_speed', 'growth_rate',
                             'mean_power'}
        assert set(gait['late_amplitude']) == {'phi1', 'phi5', 'phi9'}
    assert_paper_claims(metrics)
    if extra:
        assert all(m['onset_time'] is not None and m['onset_time'] < 600
                   for m in metrics.values())
    assert 'FAILS' not in result.stdout and 'progress' not in result.stdout
    assert 'done in' in result.stderr


@pytest.mark.quick
def test_simulate_writes_its_outputs(tmp_path):
    result = multileg('simulate', '--gait', 'retrograde', '--t-end', '20', '--out', tmp_path,
                      '--n-links', '5', '--format', 'svg')
    assert result.returncode == 0, result.stderr
    data = np.load(tmp_path / 'trajectory.npz')
    assert data['q'].shape == (401, 7) and data['forces'].shape == (401, 5)
    assert (tmp_path / 'fig2.svg').exists()
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert set(metrics['retrograde']['late_amplitude']) == {'phi1', 'phi2', 'phi4'}


@pytest.mark.quick
@pytest.mark.parametrize('args, message', [
    (['reproduce', '--out', '{tmp}', '--rtol', '-1'], 'argument --rtol: must be positive'),
    (['reproduce', '--out', '{tmp}', '--n-links', '1'], 'n_links must be at least 2'),
    (['reproduce', '--out', '{tmp}', '--mass', 'nan'], 'mass must be finite'),
    (['simulate', '--gait', 'gallop', '--out', '{tmp}'], "invalid choice: 'gallop'"),
    (['reproduce'], 'the following arguments are required: --out'),
    (['reproduce', '--out', '{file}'], 'exists and is not a directory'),
    (['frobnicate'], "invalid choice: 'frobnicate'"),
    (['simulate', '--gait', 'direct', '--out', '{tmp}', '--n-links', '1'],
     'n_links must be at least 2, got 1'),
    (['floquet', '--gait', 'direct', '--lag', 'nan'], 'argument --lag: must be finite, got nan'),
    (['floquet', '--gait', 'direct', '--steps-per-period', '0'],
     'argument --steps-per-period: must be at least 4, got 0'),
    (['sweep', '--axis', 'phase_lag=0,1', '--out', '{tmp}', '--batch-size', '0'],
     'argument --batch-size: must be at least 1, got 0'),
    (['run', '--domain-id', '300'], 'argument --domain-id: must be 0 ... 232, got 300'),
])
def test_bad_arguments_give_one_line(tmp_path, args, message):
    (tmp_path / 'file').write_text('x')
    args = [a.format(tmp=tmp_path / 'out', file=tmp_path / 'file') for a in args]
    result = multileg(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert lines[0].startswith('multileg: error: ')
    assert not (tmp_path / 'out').exists()


@pytest.mark.slow
def test_demo_records_bags_and_holds_the_claims(tmp_path):
    base = fresh_domain_id(3)
    result = multileg('demo', '--out', tmp_path, '--t-end', '300', '--perturbation', '1e-6',
                      '--domain-id', base, timeout=1200)
    assert result.returncode == 0, result.stderr
    for gait in ('constant', 'direct', 'retrograde'):
        assert (tmp_path / gait / 'metadata.yaml').is_file()
    metrics = json.loads((tmp_path / 'metrics.json').read_text())
    assert_paper_claims(metrics)
    assert (tmp_path / 'fig2.png').is_file() and (tmp_path / 'fig3.png').is_file()
    from PIL import Image
    for gait in ('constant', 'direct', 'retrograde'):
        with Image.open(tmp_path / f'snapshots_{gait}.png') as snapshots:
            assert snapshots.format == 'PNG'
        with Image.open(tmp_path / f'walk_{gait}.gif') as walk:
            assert walk.n_frames == 60 * 20 + 1  # the last 60 s at 20 frames per second
    again = multileg('demo', '--out', tmp_path, '--t-end', '1')
    assert again.returncode == 2 and 'exist already' in again.stderr


@pytest.mark.nodes
@pytest.mark.parametrize('processes', [[], ['--one-process']], ids=['two', 'one'])
def test_run_starts_both_nodes_and_ctrl_c_ends_all_with_exit_0(tmp_path, processes):
    domain = fresh_domain_id()
    process = start_multileg('run', '--gait', 'direct', '--real-time-factor', '5',
                             '--domain-id', domain, *processes)
    lines = Output(process)
    # The interruption comes once both nodes run, however slow their start.
    lines.wait_for('[sim_node]: simulating N=10 links', 60.0)
    lines.wait_for('[gait_node]: direct gait for 10 links', 60.0)
    assert process.poll() is None
    os.killpg(process.pid, signal.SIGINT)
    process.wait(30)
    output = lines.text()
    assert process.returncode == 0, output
    assert '[sim_node]: simulating N=10 links' in output
    assert '[gait_node]: direct gait for 10 links' in output
    assert 'Traceback' not in output


@pytest.mark.nodes
@pytest.mark.parametrize('processes', [[], ['--one-process']], ids=['two', 'one'])
def test_run_with_duration_ends_by_itself(tmp_path, processes):
    result = multileg('run', '--gait', 'retrograde', '--duration', '5', '--lock-step',
                      '--domain-id', fresh_domain_id(), *processes, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'reached duration 5 s after publishing 501 states' in result.stderr


@pytest.mark.nodes
@pytest.mark.parametrize('processes', [[], ['--one-process']], ids=['two', 'one'])
def test_run_as_fast_as_possible_is_lock_step(processes):
    """With a gait, real-time factor 0 is lock-step (the time rule), and sim_node says so."""
    result = multileg('run', '--gait', 'direct', '--duration', '2', '--real-time-factor', '0',
                      '--domain-id', fresh_domain_id(), *processes, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'lock-step: 1 step(s) per link_forces command, publishing /clock' in result.stderr
    assert '[gait_node]: direct gait for 10 links, lock-step' in result.stderr
    assert 'reached duration 2 s after publishing 201 states' in result.stderr


def process_state(pid):
    """``(state, parent pid)`` from /proc, or None once the process is gone or a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as stream:
            state, parent = stream.read().rsplit(')', 1)[1].split()[:2]
    except OSError:
        return None
    return None if state == 'Z' else (state, int(parent))


def process_tree(pid):
    """The pids of the live descendants of ``pid``."""
    parents = {}
    for entry in filter(str.isdigit, os.listdir('/proc')):
        found = process_state(entry)
        if found is not None:
            parents[int(entry)] = found[1]
    tree, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier}
        tree |= frontier
    return tree


def wait_until_gone(pids, timeout):
    """The pids of ``pids`` still alive after waiting up to ``timeout`` seconds for all."""
    deadline = time.monotonic() + timeout
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = {pid for pid in alive if process_state(pid) is not None}
    return alive


@pytest.mark.nodes
@pytest.mark.parametrize('command, started', [
    (['run', '--gait', 'direct'], '[gait_node]: direct gait for 10 links'),
    (['demo', '--t-end', '600'], 'progress 10 %'),
], ids=['run', 'demo'])
def test_sigterm_to_the_command_alone_stops_the_nodes_it_started(tmp_path, command, started):
    """A supervisor signals the command, not its process group: no node may be left behind."""
    domain = fresh_domain_id(3)
    if command[0] == 'demo':
        command = command + ['--out', str(tmp_path / 'demo')]
    process = start_multileg(*command, '--domain-id', domain)
    lines = Output(process)
    lines.wait_for(started, 120.0)
    nodes = process_tree(process.pid)
    assert len(nodes) >= 2, lines.text()
    process.send_signal(signal.SIGTERM)
    process.wait(60)
    left = wait_until_gone(nodes, 30.0)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f'left running: {sorted(left)}\n{lines.text()}'
    assert process.returncode in (0, 130), lines.text()
    assert 'Traceback' not in lines.text()
