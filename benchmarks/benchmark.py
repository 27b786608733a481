"""Speed of multileg_ros against the plain implementation a user would write, side by side.

Run from the repository with the project's environment:

    .venv/bin/python benchmarks/benchmark.py [--full] [--quick] [--no-ros]

Every ratio is baseline time / project time, both measured in this run; where a case is
repeated, the median of alternating baseline/project pairs.  The yardstick (baseline a) is
the careful plain dense form of ``baselines.py`` (vectorised numpy, one solve), driven by
``solve_ivp`` or a plain Python RK4 loop.  For the record, the literal matrix form of the
paper (b, ``multileg_ros.core.dense``) and the project's numpy O(N) reference (c,
``multileg_ros.core.model``) are timed beside it.
"""

import argparse
import json
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numba
import numpy as np
import scipy
from scipy.integrate import solve_ivp

from baselines import DenseChain, rk4_run, wave_forces
from multileg_ros.core import kernel, model
from multileg_ros.core.dense import accelerations_dense
from multileg_ros.core.gaits import GAIT_NAMES, make_gait, WaveGait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.core.states import initial_state

REPOSITORY = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
# The last commit before the compiled kernel: "today" of the performance issue.
BEFORE_KERNEL = 'f1302a7'


def median_time(function, repeat, number=1):
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        samples.append((time.perf_counter() - start) / number)
    return statistics.median(samples)


def paired(baseline, project, repeat, number=1, baseline_number=None):
    """Alternate baseline and project runs so both see the same machine.

    Returns the medians of the baseline times, the project times and the per-pair ratios.
    """
    pairs = []
    for _ in range(repeat):
        b = median_time(baseline, 1, baseline_number or number)
        p = median_time(project, 1, number)
        pairs.append((b, p, b / p))
    b, p, r = zip(*pairs)
    return statistics.median(b), statistics.median(p), statistics.median(r)


def row(case, baseline_name, baseline, project, unit, ratio=None, target=None, note='',
        at_most=False):
    """One line of the table; ``at_most``: the target is an upper bound on the ratio."""
    if ratio is None and baseline is not None:
        ratio = baseline / project
    verdict = ''
    if target is not None:
        verdict = 'met' if (ratio <= target if at_most else ratio >= target) else 'MISSED'
        target = f'{"<=" if at_most else ">="} {target:g}'
    fmt = (lambda v: '' if v is None else f'{v:.4g}')
    print(f'{case:<44} {baseline_name:<22} {fmt(baseline):>10} {fmt(project):>10} {unit:<4} '
          f'{fmt(ratio):>8} {target or "":>8} {verdict:<7} {note}', flush=True)


def random_state(n_links, rng):
    q = np.concatenate((rng.normal(size=2), np.cumsum(0.1 * rng.normal(size=n_links))))
    return q, rng.normal(size=n_links + 2), np.full(n_links, 1.1)


def check_baseline():
    """The yardstick computes what the project computes (else no ratio means anything)."""
    rng = np.random.default_rng(1)
    for n_links in (10, 57):
        q, qd, f = random_state(n_links, rng)
        expected = kernel.accelerations(q, qd, f, ChainParameters(n_links=n_links))
        got = DenseChain(n_links).accelerations(q, qd, f)
        assert np.max(np.abs(got - expected)) <= 1e-10 * np.max(np.abs(expected)), n_links


def bench_rhs(quick):
    rng = np.random.default_rng(0)
    project_times = {}
    for n_links in (10, 400, 800):
        params = ChainParameters(n_links=n_links)
        chain = DenseChain(n_links)
        q, qd, f = random_state(n_links, rng)
        number = 2000 if n_links == 10 else 200
        base_number = 2000 if n_links == 10 else 5
        if quick:
            number, base_number = max(20, number // 10), max(2, base_number // 2)

        def project():
            kernel.accelerations(q, qd, f, params)
        if n_links == 800:
            project_times[800] = median_time(project, 7, number)
            continue
        b, p, ratio = paired(lambda: chain.accelerations(q, qd, f), project, 7, number,
                             base_number)
        project_times[n_links] = p
        row(f'right-hand side from Python, N = {n_links}', '(a) careful dense', b * 1e6,
            p * 1e6, 'us', ratio, 10 if n_links == 10 else 300)
        literal = median_time(lambda: accelerations_dense(q, qd, f, params), 3,
                              base_number if n_links == 10 else 1)
        row('', '(b) literal paper form', literal * 1e6, p * 1e6, 'us')
        reference = median_time(lambda: model.accelerations(q, qd, f, params), 5, number)
        row('', '(c) numpy O(N), project', reference * 1e6, p * 1e6, 'us')
    scaling = project_times[800] / project_times[400]
    row('time(N = 800) / time(N = 400), project', '', None, project_times[800] * 1e6, 'us',
        scaling, 2.2, at_most=True)


def bench_reproduction_integration(full):
    """The three gaits, t = 0 ... 600, ode45 tolerances, samples every 0.05."""
    t_end = 600.0
    params = ChainParameters()
    state0 = initial_state(params, perturbation=1e-9)
    sample = np.arange(0.0, t_end + 1e-9, 0.05)
    chain = DenseChain()
    gait_list = [make_gait(name) for name in GAIT_NAMES]

    def baseline():
        for gait in gait_list:
            wave = (gait.amplitude, gait.offset, gait.period, gait.phase_lag)
            solve_ivp(lambda t, y: chain.derivative(y, wave_forces(t, 10, *wave)),
                      (0.0, t_end), state0, method='RK45', t_eval=sample, rtol=1e-3,
                      atol=1e-6)

    def project():
        run_offline(params, gait_list, t_end, perturbation=1e-9)

    b, p, ratio = paired(baseline, project, 3 if full else 1, 1)
    row('integration: paper reproduction, 3 gaits,', '(a) + solve_ivp RK45', b, p, 's', ratio,
        30)
    print(f'{"  t = 0 ... 600, ode45 tolerances":<44}', flush=True)


def bench_closed_loop():
    """600 time units of the phase-feedback gait (sigma = 1), commands every 0.05, RK4 at
    0.01: the Python method and the compiled form against the plain loop."""
    from baselines import closed_loop_rk4_run
    from multileg_ros.controller_loader import load_controller
    from multileg_ros.core.controllers import observe
    spec, t_end = 'multileg_ros.example_controllers.phase_feedback:PhaseFeedbackGait', 600.0
    params = ChainParameters()
    chain = DenseChain()
    state0 = initial_state(params, perturbation=1e-3)
    plain_controller = load_controller(spec, 10, {'sigma': 1.0})

    def plain():
        plain_controller.reset()
        return closed_loop_rk4_run(
            chain, state0, lambda t, q, qd: plain_controller.command(t, observe(t, q, qd,
                                                                                params)),
            0.05, 0.01, t_end)

    def project(compiled):
        controller = load_controller(spec, 10, {'sigma': 1.0})
        return run_offline(params, controller, t_end, step=0.01, perturbation=1e-3,
                           compiled=compiled).q

    # The yardstick computes what the project computes.
    started = time.perf_counter()
    first = project(True)
    compile_seconds = time.perf_counter() - started
    baseline_q = plain()[:, :12]
    assert np.max(np.abs(baseline_q[:200] - first[:200])) < 1e-6
    for compiled, name in ((False, 'Python method'), (True, 'compiled form')):
        b, p, ratio = paired(plain, lambda: project(compiled), 3, 1)
        note = (f'first call {compile_seconds:.1f} s (compiles the loop, once per process)'
                if compiled else 'the controller in Python, the body in the compiled kernel')
        row(f'closed loop 600 s, {name}', 'plain loop: (a) + RK4', b, p, 's', ratio,
            note=note)


def run_seconds(command, env=None):
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=env)
    return time.perf_counter() - start


def bench_reproduce_process():
    """Whole process, imports and figures included; cold = an empty numba cache, as after a
    fresh install (each cold run its own); alternating pairs with the plain script."""
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        plain = [sys.executable, str(Path(__file__).parent / 'plain_reproduction.py')]
        project = [str(BIN / 'multileg'), 'reproduce']
        run_seconds(project + ['--out', str(scratch / 'warm')])  # the cache in place
        warm_pairs, cold_pairs = [], []
        for k in range(3):
            cold_env = dict(os.environ, NUMBA_CACHE_DIR=str(scratch / f'empty_cache{k}'))
            b = run_seconds(plain + ['--out', str(scratch / f'plain{k}')])
            c = run_seconds(project + ['--out', str(scratch / f'cold{k}')], cold_env)
            p = run_seconds(project + ['--out', str(scratch / f'warm{k}')])
            warm_pairs.append((b, p, b / p))
            cold_pairs.append((b, c, b / c))
    for label, pairs, target, note in (
            ('warm', warm_pairs, 2.5, 'benchmarks/plain_reproduction.py'),
            ('cold', cold_pairs, 1.0, 'first start: compiles the kernel (an empty '
                                      'NUMBA_CACHE_DIR per run)')):
        b, p, ratio = (statistics.median(values) for values in zip(*pairs))
        row(f'whole process: multileg reproduce, {label}', 'plain script', b, p, 's', ratio,
            target, note=note)


def sim_node_first_states(domain_id, env, cold=False, attempts=5):
    """Seconds from sim_node's start (real time, 100 states a second) to the arrival of its
    first state, of the state from which they keep coming (no gap of five periods or more
    after it) and of its 100th, at a listener in another process; and the number of starts
    repeated because the listener missed states (it discovered sim_node late: seen here
    now and then, after a second or two).  ``cold``: each start with an empty numba cache
    (a new folder in ``env``'s ``NUMBA_CACHE_DIR``)."""
    for repeated in range(attempts):
        start_env = (dict(env, NUMBA_CACHE_DIR=str(Path(env['NUMBA_CACHE_DIR']) / str(repeated)))
                     if cold else env)
        heard, started, run = run_with_listener(
            domain_id, [str(BIN / 'sim_node'), '--ros-args', '-p', 'duration:=3.0'], start_env,
            120)
        run.check_returncode()
        if heard['counts']['joint_states'] == 301:
            break
    else:
        raise SystemExit(f'sim_node first start: the listener missed states in {attempts} '
                         'starts in a row')
    early = [arrival - started for arrival in heard['early']]
    gaps = [later - earlier for earlier, later in zip(early, early[1:])]
    flowing = max([k + 1 for k, gap in enumerate(gaps) if gap >= 0.05], default=0)
    return early[0], early[flowing], early[99], repeated


def bench_sim_node_first_start():
    """sim_node's first start (an empty numba cache) and a warm one, by arrival: medians of
    three starts each, alternating."""
    starts = {'cold': [], 'warm': []}
    with tempfile.TemporaryDirectory() as scratch:
        warm_env = dict(ros_environment(96), NUMBA_CACHE_DIR=str(Path(scratch) / 'warm'))
        sim_node_first_states(96, warm_env)  # fills the warm cache
        for k in range(3):
            cold_env = dict(warm_env, NUMBA_CACHE_DIR=str(Path(scratch) / f'cold{k}'))
            starts['cold'].append(sim_node_first_states(96, cold_env, cold=True))
            starts['warm'].append(sim_node_first_states(96, warm_env))
    for label, runs in starts.items():
        *times, repeats = zip(*runs)
        first, flowing, hundredth = (statistics.median(values) for values in times)
        repeated = sum(repeats)
        row(f'sim_node start, {label}: states flowing', '', None, flowing, 's', flowing, 2.5,
            note=f'first state at {first:.2f} s (median of 3)'
                 + (f'; {repeated} more starts, where the listener discovered sim_node late'
                    if repeated else ''), at_most=True)
        row(f'sim_node start, {label}: 100th state', '', None, hundredth, 's', hundredth,
            3.5, note='at 100 Hz, at a listener in another process', at_most=True)


def bench_sweep(full):
    """1000 bodies x 600 time units, N = 10, RK4 at 0.01, run at full size."""
    n_bodies, t_end, step = 1000, 600.0, 0.01
    params = ChainParameters()
    lags = np.linspace(-np.pi, np.pi, n_bodies)
    gait_list = [WaveGait(phase_lag=lag) for lag in lags]
    start = time.perf_counter()
    run_offline(params, gait_list, t_end, method='rk4', step=step, output_interval=0.1,
                perturbation=1e-6)
    project = time.perf_counter() - start
    # One by one with the plain RK4 loop: 10 bodies over t_end_sample, scaled up.
    sample_bodies, t_sample = 10, (t_end if full else 6.0)
    chain = DenseChain()
    state0 = initial_state(params, perturbation=1e-6)
    start = time.perf_counter()
    for gait in gait_list[:sample_bodies]:
        rk4_run(chain, state0, (gait.amplitude, gait.offset, gait.period, gait.phase_lag),
                step, int(round(t_sample / step)))
    baseline = (time.perf_counter() - start) * (n_bodies / sample_bodies) * (t_end / t_sample)
    row(f'sweep: {n_bodies} bodies x {t_end:g}, N = 10', '(a) + Python RK4, 1 by 1',
        baseline, project, 's', target=100,
        note=f'project {project:.1f} s wall at full size; baseline from {sample_bodies} '
             f'bodies x t = {t_sample:g}')


def bench_sweep_command():
    """``multileg sweep`` of 20 phase lags at t = 600 against the code before the kernel."""
    arguments = ['sweep', '--axis', 'phase_lag=-3.1416:3.1416:20']
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        archive = subprocess.run(['git', '-C', str(REPOSITORY), 'archive', BEFORE_KERNEL],
                                 capture_output=True)
        if archive.returncode != 0:
            print(f'  (sweep command: no git history with {BEFORE_KERNEL}; skipped)')
            return
        old_tree = scratch / 'before'
        old_tree.mkdir()
        subprocess.run(['tar', '-x', '-C', str(old_tree)], input=archive.stdout, check=True)
        old_env = dict(os.environ, PYTHONPATH=str(old_tree))
        before = run_seconds([sys.executable, '-m', 'multileg_ros.cli'] + arguments
                             + ['--out', str(scratch / 'old')], old_env)
        now = run_seconds([str(BIN / 'multileg')] + arguments + ['--out', str(scratch / 'new')])
    row('whole process: multileg sweep, 20 lags, 600', f'project at {BEFORE_KERNEL}', before,
        now, 's', target=5, note='the code before the kernel, run now')


def ros_environment(domain_id, executor=None):
    """The nodes' environment; ``executor`` chooses their executor (``None``: the nodes' own;
    ``single`` rclpy's single-threaded one, ``events`` its experimental events executor, for
    the side-by-side rows)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    if executor is not None:
        env['MULTILEG_ROS_EXECUTOR'] = executor
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


# The nodes' own executor, then rclpy's two, side by side.
EXECUTORS = (None, 'single', 'events')


def executor_choice(executor):
    """The name ``--executor`` and ``MULTILEG_ROS_EXECUTOR`` give ``executor`` (``None``, the
    nodes' own, is ``wait-set``)."""
    return executor or 'wait-set'


EXECUTOR_NAMES = tuple(map(executor_choice, EXECUTORS))
# Another checkout whose nodes run beside this one's (--compare-with), or None.
COMPARED_TREE = None


def node_command(executable, tree=None):
    """The command that starts a console script of this checkout's package, or with ``tree``
    of another checkout (benchmarks/tree_runner.py)."""
    if tree is None:
        return [str(BIN / executable)]
    return [sys.executable, str(Path(__file__).parent / 'tree_runner.py'), str(tree),
            f'multileg_ros.ros.{executable}']


def executor_name(executor, tree=None):
    """The name of a row's executor column."""
    if tree is not None:
        return 'code before'
    return executor or 'wait set (nodes\')'


def medians(measure, runs=3):
    """The median of ``runs`` results of ``measure()`` (each a float or a tuple whose first
    entry is the float), with the results: ``(median, [values], the median run's result)``."""
    results = [measure() for _ in range(runs)]
    values = [r[0] if isinstance(r, tuple) else r for r in results]
    middle = sorted(range(runs), key=values.__getitem__)[runs // 2]
    return values[middle], values, results[middle]


# Simulated seconds of a lock-step run (at 0.01 per command), and as many steps of each floor
# run: equal windows of a few wall seconds, longer than the machine's speed takes to move.
LOCK_STEP_SECONDS = 100.0
LOCK_STEP_STEPS = int(round(LOCK_STEP_SECONDS / 0.01))


def lock_step_floor(mode, bare=False, steps=LOCK_STEP_STEPS, layers=()):
    """benchmarks/lock_step_floor.py in ``mode`` (``two`` processes or ``one``), with the
    ``layers`` of a node's work it adds (``physics``, ``executor``): its JSON."""
    command = [sys.executable, str(Path(__file__).parent / 'lock_step_floor.py'), mode,
               str(steps)] + (['--bare'] if bare else []) + [f'--{layer}' for layer in layers]
    run = subprocess.run(command, env=ros_environment(96), capture_output=True, text=True,
                         timeout=300)
    if run.returncode != 0:
        raise RuntimeError(f'{" ".join(command)}: exit {run.returncode}\n{run.stderr[-2000:]}')
    return json.loads(run.stdout.strip().splitlines()[-1])


def bench_lock_step_floor():
    """The floor of lock-step: its own traffic, no physics, no executor, medians of 3; the
    real-time factors by arrival at a listener in another process."""
    for mode, label in (('two', '2 processes'), ('one', 'one process')):
        factor, values, _ = medians(lambda: (floor_factor(mode),))
        row(f'floor lock-step, {label}', '', None, factor, 'x', note=(
            'tick + command + the states, markers and applied_forces of a step, wait sets '
            f'built once; real-time factor by arrival ({min(values):.3g} ... '
            f'{max(values):.3g})'))
        trip, values, _ = medians(lambda: (lock_step_floor(mode, bare=True)['round_trip_us'],))
        row(f'  bare round trip, {label}', '', None, trip, 'us', note=(
            f'the tick and the command alone ({min(values):.3g} ... {max(values):.3g})'))
    # What the layers of the nodes' work under the traffic cost: each run right after a run of
    # the floor in its mode, its fraction of it.
    physics = "the compiled step, readouts and wave, none of the nodes' Python"
    for mode, layers, label, what in (
            ('two', ('physics',), 'floor + physics, 2 processes', physics),
            ('one', ('physics',), 'floor + physics, one process', physics),
            ('one', ('physics', 'executor'), '  + the executor',
             "both readers served by the nodes' executor's turns")):
        def paired():
            floor = floor_factor(mode)
            factor = lock_step_floor(mode, layers=layers)['real_time_factor_by_arrival']
            return factor / floor, factor
        fraction, fractions, (_, factor) = medians(paired)
        row(label, '', None, factor, 'x', note=(
            f'{fraction:.3g} of the floor run just before it, median of 3 '
            f'({min(fractions):.3g} ... {max(fractions):.3g}); {what}'))


def run_with_listener(domain_id, command, env, timeout=900):
    """Run ``command`` (a sim_node, or a process that hosts one) with :func:`start_listener`
    on every topic it publishes: what the listener heard (its JSON line), the monotonic time
    the command started and the finished process."""
    listener = start_listener(domain_id)
    started = time.monotonic()
    run = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
    heard = json.loads(listener.communicate(timeout=120)[0].strip().splitlines()[-1])
    return heard, started, run


def arrival_real_time_factor(domain_id, command, env, duration):
    """:func:`run_with_listener` for a run of ``duration`` simulated seconds (``command``
    waiting for its subscriber): simulated seconds per wall second between the first and the
    last joint_states to arrive, the listener's counts per topic and the finished process."""
    heard, _, run = run_with_listener(domain_id, command, env)
    return duration / (heard['last'] - heard['first']), heard['counts'], run


def free_running_sim_node(duration, n_links, *parameters, tree=None):
    """The command of a sim_node as fast as it goes for ``duration`` simulated seconds, its
    first state held until the listener subscribes; ``parameters`` as ``name:=value``."""
    command = node_command('sim_node', tree) + ['--ros-args']
    for parameter in ('real_time_factor:=0.0', f'duration:={duration}', f'n_links:={n_links}',
                      'wait_for_subscribers:=1', *parameters):
        command += ['-p', parameter]
    return command


def arrived(counts, duration, marker_rate=0.0):
    """The note of what arrived, against what a run of ``duration`` at 100 Hz publishes."""
    text = f'joint_states {counts["joint_states"]}/{int(round(duration * 100)) + 1}'
    if marker_rate:
        text += f', markers {counts["body_markers"]}/{int(round(duration * marker_rate)) + 1}'
    return text + f', /clock {counts["/clock"]}'


# The topics a lock-step sim_node waits for the listener on (it publishes no link_forces).
LISTENED_STATES = '[joint_states, head_pose, head_twist, /clock]'


def lock_step_factors(duration, executor, tree=None):
    """One lock-step run of sim_node and gait_node in two processes, one of walk: their
    real-time factors by arrival, and the arrival counts of each."""
    env = ros_environment(90, executor)
    gait = subprocess.Popen(node_command('gait_node', tree) + [
        '--ros-args', '-p', 'gait:=direct', '-p', 'lock_step:=true'], env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        two, two_counts, _ = arrival_real_time_factor(
            90, node_command('sim_node', tree) + [
                '--ros-args', '-p', 'lock_step:=true', '-p', f'duration:={duration}', '-p',
                'wait_for_subscribers:=1', '-p', f'wait_for_topics:={LISTENED_STATES}'],
            env, duration)
    finally:
        gait.send_signal(2)
        gait.wait(10)
    with tempfile.NamedTemporaryFile('w', suffix='.yaml') as params:
        params.write(f'sim_node:\n  ros__parameters:\n    lock_step: true\n    duration: '
                     f'{duration}\n    wait_for_subscribers: 1\n    wait_for_topics: '
                     f'{LISTENED_STATES}\ngait_node:\n'
                     '  ros__parameters:\n    lock_step: true\n    gait: direct\n')
        params.flush()
        one, one_counts, _ = arrival_real_time_factor(
            92, node_command('walk', tree) + ['--ros-args', '--params-file', params.name],
            ros_environment(92, executor), duration)
    return two, one, two_counts, one_counts


def floor_factor(mode):
    """One run of the floor in ``mode``: its real-time factor by arrival."""
    return lock_step_floor(mode)['real_time_factor_by_arrival']


# Lock-step runs per case, each after a run of its floor (--lock-step-runs): the machine's
# speed moves by a quarter from one second to the next, and a run lasts a few.
LOCK_STEP_RUNS = 5


def median_interval(values, seed=0, resamples=10000):
    """The 95 % bootstrap interval of the median of ``values``."""
    values = np.asarray(values)
    medians_drawn = np.median(np.random.default_rng(seed).choice(
        values, (resamples, values.size)), axis=1)
    return tuple(np.percentile(medians_drawn, (2.5, 97.5)))


def bench_lock_step(duration, executor, tree=None, runs=LOCK_STEP_RUNS):
    """sim_node + gait_node in lock-step, one command per 0.01 step, as fast as they go, in
    two processes and in one (walk), medians of ``runs``; each run right after a run of its
    floor in each mode.  The fraction of the floor is the median of the runs' own fractions,
    with its 95 % interval and, beside it, the median run over the median floor (the steadier
    figure where a run and its floor hardly correlate)."""
    measured = []
    for _ in range(runs):
        floors = {mode: floor_factor(mode) for mode in ('two', 'one')}
        measured.append((lock_step_factors(duration, executor, tree), floors))
    name = executor_name(executor, tree)
    for index, (label, mode) in enumerate((('2 processes', 'two'), ('one process (walk)',
                                                                    'one'))):
        values = [factors[index] for factors, _ in measured]
        fractions = [factors[index] / floors[mode] for factors, floors in measured]
        paired_floors = [floors[mode] for _, floors in measured]
        counts = measured[0][0][2 + index]
        factor, floor = statistics.median(values), statistics.median(paired_floors)
        fraction = statistics.median(fractions)
        low, high = median_interval(fractions)
        row(f'lock-step, {label}', name, None, factor, 'x', note=(
            f'real-time factor by arrival, N = 10, 0.01 per command, median of {runs} '
            f'({min(values):.3g} ... {max(values):.3g}); {arrived(counts, duration)}'))
        row('  the same, a fraction of its floor', f'floor {floor:.3g}', floor, factor, 'x',
            fraction, 0.8, note=(
                f'each run against the floor run just before it, median of the {runs} '
                f'fractions (95 % {low:.3g} ... {high:.3g}; all {min(fractions):.3g} ... '
                f'{max(fractions):.3g}); median run / median floor {factor / floor:.3g}; '
                f'floors {min(paired_floors):.3g} ... {max(paired_floors):.3g}'))


def bench_fast_mode(duration, n_links, target, executor, tree=None):
    """sim_node as fast as it goes, a listener on every topic, median of 3."""
    factor, values, (_, counts, _) = medians(lambda: arrival_real_time_factor(
        93, free_running_sim_node(duration, n_links, tree=tree),
        ros_environment(93, executor), duration))
    row(f'sim_node free-running, N = {n_links}, 100 Hz out', executor_name(executor, tree),
        None, factor, 'x', factor, target, note=(
            f'real-time factor by arrival, step 0.01, median of 3 ({min(values):.3g} ... '
            f'{max(values):.3g}); {arrived(counts, duration)}'))
    return factor


def start_listener(domain_id):
    """benchmarks/listener.py on ``domain_id``, once it listens."""
    listener = subprocess.Popen([sys.executable, str(Path(__file__).parent / 'listener.py'),
                                 '3.0'], env=ros_environment(domain_id), text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    assert listener.stdout.readline().strip() == 'listening'
    return listener


def publish_floor(n_links, domain_id):
    """Microseconds of one publish of each message sim_node sends, to a listener in another
    process: as sim_node builds them now (bytes) and as before (messages)."""
    import rclpy
    from rclpy.context import Context
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray
    from multileg_ros.ros import conversions
    from multileg_ros.ros.sim_node import STATE_QOS, CLOCK_QOS
    from multileg_ros.ros.urdf import joint_names
    listener = start_listener(domain_id)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node('floor', context=context)
    publishers = {topic: node.create_publisher(kind, topic, qos) for topic, kind, qos in (
        ('joint_states', JointState, STATE_QOS), ('head_pose', PoseStamped, STATE_QOS),
        ('head_twist', TwistStamped, STATE_QOS), ('/clock', Clock, CLOCK_QOS),
        ('body_markers', MarkerArray, 10))}
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        time.sleep(0.05)
    rng = np.random.default_rng(0)
    names = joint_names(n_links)
    angles = rng.normal(size=(3, n_links - 1))
    endpoints = rng.normal(size=(n_links + 1, 2))
    joint_bytes = conversions.joint_state_serializer(names)
    for field, values in zip(joint_bytes.fields(), angles):
        field[:] = values  # as sim_node's readout writes them
    marker_bytes = conversions.body_markers_serializer(n_links + 1)
    pose_bytes = conversions.head_pose_serializer()
    twist_bytes = conversions.head_twist_serializer()
    clock_bytes = conversions.clock_serializer()
    messages = {'joint_states': JointState(), 'head_pose': PoseStamped(),
                'head_twist': TwistStamped(), '/clock': Clock()}
    cases = {
        'joint_states': lambda k: publishers['joint_states'].publish(joint_bytes.stamped(k)),
        'joint_states (message)': lambda k: publishers['joint_states'].publish(
            conversions.joint_state_msg(k, names, *angles, messages['joint_states'])),
        'head_pose': lambda k: publishers['head_pose'].publish(conversions.head_pose_bytes(
            pose_bytes, k, 1.0, 2.0, 0.3)),
        'head_twist': lambda k: publishers['head_twist'].publish(conversions.head_twist_bytes(
            twist_bytes, k, 1.0, 2.0, 0.3)),
        '/clock': lambda k: publishers['/clock'].publish(clock_bytes.stamped(k)),
        'head_pose (message)': lambda k: publishers['head_pose'].publish(
            conversions.head_pose_msg(k, 1.0, 2.0, 0.3, msg=messages['head_pose'])),
        'head_twist (message)': lambda k: publishers['head_twist'].publish(
            conversions.head_twist_msg(k, 1.0, 2.0, 0.3, msg=messages['head_twist'])),
        '/clock (message)': lambda k: publishers['/clock'].publish(conversions.clock_msg(
            k, messages['/clock'])),
        'body_markers': lambda k: publishers['body_markers'].publish(
            conversions.body_markers_bytes(marker_bytes, k, endpoints)),
        'body_markers (message)': lambda k: publishers['body_markers'].publish(
            conversions.body_markers_msg(k, endpoints)),
    }
    costs = {}
    for name, publish in cases.items():
        count = 50 if 'markers (message)' in name else 400
        started = time.perf_counter()
        for k in range(count):
            publish(k * 10_000_000)
        costs[name] = (time.perf_counter() - started) / count * 1e6
    node.destroy_node()
    rclpy.shutdown(context=context)
    listener.send_signal(2)
    listener.wait(20)
    return costs


def bench_long_bodies(executor, tree=None):
    """sim_node free-running (real-time factor 0) at N = 400 and 1000, 100 states and 10
    marker arrays per simulated second, a listener on every topic in another process: the
    real-time factor by arrival, as a fraction of the floor (RK4 alone, one publish of each
    message) measured in the same run."""
    from multileg_ros.core.stepped_body import ChainSimulator
    from multileg_ros.ros import conversions
    from multileg_ros.ros.urdf import joint_names
    for n_links, duration, domain_id in ((400, 60.0, 94), (1000, 30.0, 95)):
        sim = ChainSimulator(ChainParameters(n_links=n_links), 0.01)
        sim.advance(10)
        rk4_ms = median_time(lambda: sim.advance(100), 5) * 1e3
        fields = [conversions.joint_state_serializer(joint_names(n_links)).fields(),
                  conversions.head_pose_serializer().fields(),
                  conversions.head_twist_serializer().fields()]
        readout_us = 1e6 * (median_time(lambda: sim.state_readout(*fields), 5, 1000)
                            + median_time(sim.link_endpoints, 5, 100) / 10)
        costs = publish_floor(n_links, domain_id)
        per_second_ms = rk4_ms + 1e-3 * (100 * sum(costs[t] for t in (
            'joint_states', 'head_pose', 'head_twist', '/clock')) + 10 * costs['body_markers'])
        label = f'N = {n_links}'
        row(f'floor {label}: RK4, 1 s simulated (100 steps)', '', None, rk4_ms, 'ms')
        row(f'sim_node N = {n_links}: readouts of a state', '', None, readout_us, 'us',
            note='joints written into their message, head pose and twist; link ends / 10')
        for name in ('joint_states', 'body_markers'):
            row(f'floor {label}: publish {name}', 'a message (before)',
                costs[f'{name} (message)'], costs[name], 'us',
                note='serialized once, numbers rewritten in the bytes')
        small = ('head_pose', 'head_twist', '/clock')
        row(f'floor {label}: publish pose, twist, clock', 'messages (before)',
            sum(costs[f'{t} (message)'] for t in small), sum(costs[t] for t in small), 'us',
            note='the three together')
        factor, factors, (_, counts, run) = medians(lambda: arrival_real_time_factor(
            domain_id, free_running_sim_node(duration, n_links, 'marker_rate:=10.0', tree=tree),
            ros_environment(domain_id, executor), duration))
        floor = 1e3 / per_second_ms
        row(f'sim_node N = {n_links}, a listener on every topic', 'floor: RK4 + publishes',
            floor, factor, 'x', factor / floor,
            note=f'real-time factor by arrival ({executor_name(executor, tree)}), median of 3 '
                 f'runs of {duration:g} s ({min(factors):.1f} ... {max(factors):.1f}), a '
                 f'fraction of the floor; arrived (median run): '
                 f'{arrived(counts, duration, 10.0)}; sim_node exit {run.returncode}')


def publish_jitter(seconds, executor, tree=None):
    """99th percentile and median of |receive interval - 1 ms| [ms] of joint_states at
    1 kHz, real time, at a probe on rclpy's single-threaded executor (the same probe for
    every row); and the number of intervals."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from sensor_msgs.msg import JointState
    from multileg_ros.ros.node_main import make_executor
    sim = subprocess.Popen(node_command('sim_node', tree) + [
        '--ros-args', '-p', 'integration_step:=0.001', '-p', 'publish_rate:=1000.0', '-p',
        f'duration:={seconds + 2}', '-p', 'wait_for_subscribers:=1', '-p',
        'wait_for_topics:=[joint_states, head_pose, head_twist]'],
        env=ros_environment(91, executor), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = Context()
    rclpy.init(context=context, domain_id=91)
    arrivals = []
    try:
        node = Node('jitter_probe', context=context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(JointState, 'joint_states',
                                 lambda _: arrivals.append(time.monotonic()), qos)
        # sim_node starts once each state topic has a subscriber.
        node.create_subscription(PoseStamped, 'head_pose', lambda _: None, qos)
        node.create_subscription(TwistStamped, 'head_twist', lambda _: None, qos)
        probe = make_executor(context, 'single')
        probe.add_node(node)
        deadline = time.monotonic() + seconds + 30
        while sim.poll() is None and time.monotonic() < deadline:
            probe.spin_once(timeout_sec=0.1)
    finally:
        sim.send_signal(2)
        sim.wait(10)
        context.try_shutdown()
    error_ms = np.abs(np.diff(np.array(arrivals[200:])) - 1e-3) * 1e3
    return float(np.percentile(error_ms, 99)), float(np.median(error_ms)), len(error_ms)


def bench_publish_jitter(seconds, executor, tree=None):
    p99, values, (_, median, count) = medians(lambda: publish_jitter(seconds, executor, tree))
    row('sim_node real time, 1 kHz joint_states', executor_name(executor, tree), None, p99,
        'ms', p99, 1.0, at_most=True, note=(
            f'p99 |interval - 1 ms| over {count} intervals, median of 3 runs '
            f'({min(values):.3f} ... {max(values):.3f}; median interval error '
            f'{median:.3f} ms)'))
    return p99


def cpu_seconds(pid):
    """User plus system CPU time [s] that process ``pid`` has used so far (Linux)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_flood(seconds=5.0):
    """sim_node at real time under a flood of link_forces from other processes, as fast as
    rclpy publishes: the 100 Hz states counted by arrival at this process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool
    for flooders in (1, 2):
        for kind in ('malformed', 'out_of_range', 'valid'):
            domain = 94 + flooders
            env = ros_environment(domain)
            sim = subprocess.Popen([str(BIN / 'sim_node')], env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
            context = Context()
            rclpy.init(context=context, domain_id=domain)
            arrivals, flood = [], []
            try:
                node = Node('flood_probe', context=context)
                node.create_subscription(
                    JointState, 'joint_states', lambda _: arrivals.append(time.monotonic()),
                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
                pause = node.create_client(SetBool, '/sim_node/pause')
                probe = SingleThreadedExecutor(context=context)
                probe.add_node(node)
                while len(arrivals) < 100:
                    probe.spin_once(timeout_sec=0.1)
                flood = [subprocess.Popen([sys.executable, str(Path(__file__).parent /
                                                               'flooder.py'),
                                           kind, str(seconds)], env=env,
                                          stdout=subprocess.PIPE, text=True)
                         for _ in range(flooders)]
                lines = [[] for _ in flood]
                readers = [threading.Thread(target=lambda p=p, out=out: out.extend(p.stdout),
                                            daemon=True) for p, out in zip(flood, lines)]
                for reader in readers:
                    reader.start()
                # Keep taking states while the flooders start, so no backlog is counted.
                while not all(lines):
                    probe.spin_once(timeout_sec=0.01)
                start = time.monotonic()
                sim_cpu_at_start = cpu_seconds(sim.pid)
                while time.monotonic() - start < 1.0:
                    probe.spin_once(timeout_sec=0.01)
                asked = time.monotonic()
                answer = pause.call_async(SetBool.Request(data=False))
                while not answer.done():
                    probe.spin_once(timeout_sec=0.01)
                answered_ms = (time.monotonic() - asked) * 1e3
                while any(process.poll() is None for process in flood):
                    probe.spin_once(timeout_sec=0.01)
                end = time.monotonic()
                sim_cpu = (cpu_seconds(sim.pid) - sim_cpu_at_start) / (end - start)
                for reader in readers:
                    reader.join(10.0)
                sent = sum(int(out[1].split()[1]) for out in lines)
            finally:
                for process in flood:
                    process.kill()
                sim.send_signal(2)
                sim.wait(10)
                context.try_shutdown()
            window = [t for t in arrivals if start <= t <= end]
            due = (end - start) / 0.01
            gaps = np.diff([start] + window + [end]) * 1e3
            share = len(window) / due
            row(f'flood, {kind}, {flooders} flooder(s)', '', None, 100 * share, '%', 100 * share,
                95, note=f'{len(window)} of {due:.0f} states arrived; p99 gap '
                         f'{np.percentile(gaps, 99):.1f} ms (target <= 20); ~/pause '
                         f'{answered_ms:.1f} ms; {sent / seconds:.0f} commands/s; sim_node CPU '
                         f'{100 * sim_cpu:.0f} %')


def bench_animate():
    """multileg animate on a 600 s demo bag (the direct gait) at 20 frames per second."""
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get(
            'ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'))
        subprocess.run([str(BIN / 'multileg'), 'demo', '--out', str(scratch / 'demo')],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       env=env)
        seconds = run_seconds([str(BIN / 'multileg'), 'animate', str(scratch / 'demo' / 'direct'),
                               '--fps', '20', '--out', str(scratch / 'walk.gif')])
        size_mb = (scratch / 'walk.gif').stat().st_size / 1e6
    row('multileg animate: 600 s demo bag at 20 fps', 'the run in real time', 600.0, seconds,
        's', target=1, note=f'12 001 frames of 640x480 to a {size_mb:.0f} MB GIF, bag reading '
                            'included')


def bench_node_rows(args, long_bodies=True):
    """The floor, then lock-step, free running and the 1 kHz jitter: the nodes' own
    executor, rclpy's two beside it, and with ``--compare-with`` the other checkout's nodes;
    each row a median of 3.  Against the other checkout, free running and the jitter are
    measured in alternating pairs (the machine's speed drifts over minutes)."""
    bench_lock_step_floor()
    duration = LOCK_STEP_SECONDS
    cases = [(executor, None) for executor in EXECUTORS
             if executor_choice(executor) in (args.executor or EXECUTOR_NAMES)]
    if args.compare_with is not None:
        cases.append((None, args.compare_with.resolve()))
    for executor, tree in cases:
        bench_lock_step(duration, executor, tree, args.lock_step_runs)
        if tree is None:
            bench_fast_mode(300.0, 10, 50, executor)
            if long_bodies:
                bench_long_bodies(executor)
            bench_publish_jitter(10.0, executor)
    if args.compare_with is not None:
        before = args.compare_with.resolve()
        fast = {tree: [] for tree in (None, before)}
        jitter = {tree: [] for tree in (None, before)}
        for _ in range(3):
            for tree in (before, None):
                fast[tree].append(arrival_real_time_factor(
                    93, free_running_sim_node(300.0, 10, tree=tree), ros_environment(93),
                    300.0)[0])
                jitter[tree].append(publish_jitter(10.0, None, tree)[0])
        for name, values, unit, at_most in (('sim_node free-running, N = 10', fast, 'x', False),
                                            ('1 kHz p99', jitter, 'ms', True)):
            b, p = statistics.median(values[before]), statistics.median(values[None])
            ratio = p / b
            row(f'{name}: against before', 'code before', b, p, unit, ratio,
                1.05 if at_most else 0.95, at_most=at_most, note=(
                    f'alternating pairs, medians of 3 (before {min(values[before]):.3g} ... '
                    f'{max(values[before]):.3g}; now {min(values[None]):.3g} ... '
                    f'{max(values[None]):.3g}); the ratio is now / before'))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--full', action='store_true',
                        help='repeat the integration, run the sweep baseline at full length')
    parser.add_argument('--quick', action='store_true', help='fewer repetitions')
    parser.add_argument('--no-ros', action='store_true', help='skip the node cases')
    parser.add_argument('--ros-only', action='store_true', help='only the node cases')
    parser.add_argument('--flood-only', action='store_true', help='only the flood rows')
    parser.add_argument('--animate-only', action='store_true', help='only the animation row')
    parser.add_argument('--closed-loop-only', action='store_true',
                        help='only the closed-loop rows')
    parser.add_argument('--long-bodies-only', action='store_true',
                        help='only the rows of long bodies (N = 400 and 1000)')
    parser.add_argument('--first-start-only', action='store_true',
                        help='only the first-start rows (multileg reproduce and sim_node, '
                             'cold and warm)')
    parser.add_argument('--lock-step-only', action='store_true',
                        help='only the floor and the lock-step, free-running and 1 kHz rows')
    parser.add_argument('--lock-step-runs', metavar='RUNS', type=int, default=LOCK_STEP_RUNS,
                        help='lock-step runs per executor, each after a run of its floor '
                             f'(default {LOCK_STEP_RUNS}; 20 or more settle a fraction on a '
                             'noisy machine)')
    parser.add_argument('--executor', action='append', choices=EXECUTOR_NAMES,
                        help="only this executor's node rows (repeatable; default all)")
    parser.add_argument('--compare-with', metavar='TREE', type=Path,
                        help='another checkout of this package (a git worktree of an older '
                             'commit): its nodes run beside these, row for row')
    args = parser.parse_args()
    if args.lock_step_runs < 1:
        parser.error(f'--lock-step-runs must be at least 1, got {args.lock_step_runs}')
    print(f'machine: {os.cpu_count()} cores, {platform.machine()}, Python '
          f'{platform.python_version()}; numpy {np.__version__}, scipy {scipy.__version__}, '
          f'numba {numba.__version__} (batches on {numba.config.NUMBA_NUM_THREADS} threads)')
    print(f'  OPENBLAS_CORETYPE={os.environ.get("OPENBLAS_CORETYPE", "(unset)")}')
    check_baseline()
    print(f'{"case":<44} {"baseline":<22} {"base":>10} {"project":>10} {"unit":<4} '
          f'{"ratio":>8} {"target":>8} verdict')
    if args.flood_only:
        bench_flood()
        return
    if args.animate_only:
        bench_animate()
        return
    if args.closed_loop_only:
        bench_closed_loop()
        return
    if args.long_bodies_only:
        bench_long_bodies(None)
        return
    if args.first_start_only:
        bench_reproduce_process()
        bench_sim_node_first_start()
        return
    if args.lock_step_only:
        bench_node_rows(args, long_bodies=False)
        return
    if not args.ros_only:
        bench_rhs(args.quick)
        bench_reproduction_integration(args.full)
        bench_reproduce_process()
        bench_sweep(args.full)
        bench_sweep_command()
        bench_closed_loop()
    if not args.no_ros:
        bench_sim_node_first_start()
        bench_node_rows(args)
        bench_flood()
        bench_animate()
    print('  (ratios: baseline / project; medians of alternating pairs where repeated)')


if __name__ == '__main__':
    main()
