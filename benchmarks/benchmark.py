"""Speed of multileg_ros against the plain dense formulation, measured side by side.

Run from the repository with the project's environment:

    .venv/bin/python benchmarks/benchmark.py [--full] [--quick]

Every ratio is baseline time / project time, both measured in this process, the median of
several repetitions.  The baseline is the paper's equation (1) as written: build H and the
other matrices, then ``numpy.linalg.solve`` (``multileg_ros.core.dense``).  Long cases are
measured on a shorter horizon and the ratio reported (per-step costs do not depend on it);
``--full`` runs them at the stated size.
"""

import argparse
import os
from pathlib import Path
import platform
import re
import statistics
import subprocess
import sys
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

from multileg_ros.core import model
from multileg_ros.core.dense import accelerations_dense
from multileg_ros.core.gaits import GAIT_NAMES, make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.simulation import initial_state, simulate, simulate_batch, simulate_many

ROWS = []


def median_time(function, repeat, number=1):
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        samples.append((time.perf_counter() - start) / number)
    return statistics.median(samples)


def paired(baseline, project, repeat, number=1, baseline_number=None):
    """Alternate baseline and project runs so both see the same machine; medians.

    Returns (baseline time, project time, median of the per-pair ratios).
    """
    pairs = []
    for _ in range(repeat):
        b = median_time(baseline, 1, baseline_number or number)
        p = median_time(project, 1, number)
        pairs.append((b, p, b / p))
    b, p, r = zip(*pairs)
    return statistics.median(b), statistics.median(p), statistics.median(r)


def report(case, baseline, project, target, unit='s', note='', ratio=None):
    ratio = baseline / project if ratio is None else ratio
    verdict = 'met' if ratio >= target else 'MISSED'
    ROWS.append((case, baseline, project, ratio, target, verdict, unit, note))
    print(f'{case:<46} {baseline:>11.4g} {project:>11.4g} {unit:<3} {ratio:>8.1f} '
          f'{">= " + str(target):>7} {verdict:<7} {note}', flush=True)


def random_state(n_links, rng):
    q = np.zeros(n_links + 2)
    q[2:] = np.cumsum(0.1 * rng.standard_normal(n_links))
    return q, rng.standard_normal(n_links + 2), np.full(n_links, 1.1)


def bench_rhs(quick):
    rng = np.random.default_rng(0)
    times = {}
    for n_links in (10, 400, 800):
        params = ChainParameters(n_links=n_links)
        q, qd, f = random_state(n_links, rng)
        number = 2000 if n_links == 10 else 50
        if quick:
            number = max(5, number // 10)
        if n_links == 800:
            # Paired with N = 400, for the scaling.
            _, _, scaling = paired(lambda: model.accelerations(q, qd, f, params),
                                   lambda: model.accelerations(q400, qd400, f400, p400), 7,
                                   number)
            times[800] = median_time(lambda: model.accelerations(q, qd, f, params), 7, number)
            continue
        dense_number = number if n_links == 10 else 3
        baseline, project, ratio = paired(lambda: accelerations_dense(q, qd, f, params),
                                          lambda: model.accelerations(q, qd, f, params), 7,
                                          number, dense_number)
        times[n_links] = project
        if n_links == 400:
            q400, qd400, f400, p400 = q, qd, f, params
        report(f'right-hand side, N = {n_links}', baseline * 1e6, project * 1e6,
               3 if n_links == 10 else 30, 'us', ratio=ratio)
    verdict = 'met' if scaling <= 2.5 else 'MISSED'
    print(f'{"time(N = 800) / time(N = 400), project":<46} {times[800] * 1e6:>11.4g} '
          f'{times[400] * 1e6:>11.4g} us  {scaling:>8.2f} {"<= 2.5":>7} {verdict}', flush=True)
    print('  (ratios: medians of alternating baseline/project runs)')


def bench_reproduction(full):
    t_end = 600.0 if full else 120.0
    params = ChainParameters()
    state0 = initial_state(params, perturbation=1e-9)
    sample = np.arange(0.0, t_end + 1e-9, 0.05)

    def baseline():
        for name in GAIT_NAMES:
            gait = make_gait(name)

            def rhs(t, x):
                return np.concatenate((x[12:], accelerations_dense(
                    x[:12], x[12:], gait.forces(t, 10), params)))
            solve_ivp(rhs, (0.0, t_end), state0, method='RK45', t_eval=sample, rtol=1e-3,
                      atol=1e-6)

    def project():
        simulate_many(params, [make_gait(name) for name in GAIT_NAMES], t_end,
                      perturbation=1e-9)

    b, p, ratio = paired(baseline, project, 3)
    report(f'paper reproduction, 3 gaits, t = 0 ... {t_end:g}, ode45', b, p, 5, ratio=ratio)


def bench_batch(full):
    n_bodies = 1000
    t_end = 600.0 if full else 3.0
    params = ChainParameters()
    lags = np.linspace(-np.pi, np.pi, n_bodies)
    gait_list = [make_gait('direct', phase_lag=abs(lag)).with_values(phase_lag=lag)
                 for lag in lags]
    # One-by-one: the same RK4 on single bodies; a sample of bodies, scaled to all of them.
    sample_bodies = 1000 if full else 10
    scale = n_bodies / sample_bodies
    one_by_one, batched, ratio = paired(
        lambda: [simulate(params, g, t_end, method='rk4', perturbation=1e-6)
                 for g in gait_list[:sample_bodies]],
        lambda: simulate_batch(params, gait_list, t_end, perturbation=1e-6), 1 if full else 3)
    note = '' if full else f'(t = 0 ... {t_end:g}; one-by-one from {sample_bodies} bodies)'
    report(f'sweep, {n_bodies} bodies x {600:g} time units, N = 10', one_by_one * scale,
           batched, 20, note=note, ratio=ratio * scale)


def ros_environment(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


LOG_TIME = re.compile(r'\[(\d+\.\d+)\]')


def bench_lock_step(duration):
    """Real-time factor of sim_node + gait_node in lock-step, one command per 0.01 step."""
    env = ros_environment(90)
    bin_dir = Path(sys.executable).parent
    gait = subprocess.Popen([str(bin_dir / 'gait_node'), '--ros-args', '-p', 'gait:=direct',
                             '-p', 'lock_step:=true'], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        sim = subprocess.run([str(bin_dir / 'sim_node'), '--ros-args', '-p', 'lock_step:=true',
                              '-p', f'duration:={duration}'], env=env, capture_output=True,
                             text=True, timeout=600)
    finally:
        gait.send_signal(2)
        gait.wait(10)
    lines = sim.stderr.splitlines()
    start = float(LOG_TIME.search(next(line for line in lines if 'simulating' in line)).group(1))
    end = float(LOG_TIME.search(next(line for line in lines
                                              if 'reached duration' in line)).group(1))
    factor = duration / (end - start)
    verdict = 'met' if factor >= 20 else 'MISSED'
    print(f'{"sim_node lock-step with gait_node, N=10, 0.01":<46} {"":>11} {factor:>11.2f} x   '
          f'{"":>8} {">= 20":>7} {verdict:<7} real-time factor (sim s per wall s)', flush=True)


def bench_publish_jitter(seconds):
    """99th percentile of |receive interval - 1 ms| of joint_states at 1 kHz, real time."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from sensor_msgs.msg import JointState
    from multileg_ros.ros.node_main import make_executor
    env = ros_environment(91)
    bin_dir = Path(sys.executable).parent
    sim = subprocess.Popen([str(bin_dir / 'sim_node'), '--ros-args', '-p',
                            'integration_step:=0.001', '-p', 'publish_rate:=1000.0', '-p',
                            f'duration:={seconds + 2}', '-p', 'wait_for_subscribers:=1'],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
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
        executor = make_executor(context)
        executor.add_node(node)
        deadline = time.monotonic() + seconds + 30
        while sim.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        sim.send_signal(2)
        sim.wait(10)
        context.try_shutdown()
    intervals = np.diff(np.array(arrivals[200:]))
    error_ms = np.abs(intervals - 1e-3) * 1e3
    p99 = float(np.percentile(error_ms, 99))
    verdict = 'met' if p99 <= 1.0 else 'MISSED'
    print(f'{"sim_node real time, 1 kHz joint_states":<46} {"":>11} {p99:>11.3f} ms  '
          f'{"":>8} {"<= 1 ms":>7} {verdict:<7} p99 |interval - 1 ms| over '
          f'{len(intervals)} intervals (median {np.median(error_ms):.3f} ms)', flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--full', action='store_true', help='long cases at their full size')
    parser.add_argument('--quick', action='store_true', help='fewer repetitions')
    parser.add_argument('--no-ros', action='store_true', help='skip the node cases')
    args = parser.parse_args()
    print(f'machine: {os.cpu_count()} cores, {platform.machine()}, Python '
          f'{platform.python_version()}; numpy {np.__version__}, scipy {scipy.__version__}')
    try:
        import threadpoolctl
        for info in threadpoolctl.threadpool_info():
            print(f'  BLAS: {info.get("internal_api")} {info.get("version")} '
                  f'({info.get("architecture")}, {info.get("num_threads")} threads)')
    except ImportError:
        pass
    print(f'  OPENBLAS_CORETYPE={os.environ.get("OPENBLAS_CORETYPE", "(unset)")}')
    print(f'{"case":<46} {"baseline":>11} {"project":>11} {"":<3} {"ratio":>8} '
          f'{"target":>7} verdict')
    bench_rhs(args.quick)
    bench_reproduction(args.full)
    bench_batch(args.full)
    if not args.no_ros:
        bench_lock_step(60.0 if args.full else 20.0)
        bench_publish_jitter(10.0)


if __name__ == '__main__':
    main()
