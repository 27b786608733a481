"""The compiled kernel against the numpy reference, the paper's dense form and scipy."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from multileg_ros.core import integrators, kernel, model
from multileg_ros.core.dense import accelerations_dense, equation_of_motion_matrices
from multileg_ros.core.gaits import make_gait, wave_array, WaveGait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.core.results import RunFailed
from multileg_ros.core.states import initial_state
from multileg_ros.core.stepped_body import ChainSimulator, validate_forces

pytestmark = pytest.mark.quick

UNUSUAL_BODY = dict(mass=1.3, yaw_inertia=0.2, link_length=0.8, spring_stiffness=1.7,
                    damper_coefficient=0.4, drag_along=0.6, drag_across=7.0)


def walking_state(rng, n_links):
    """Head anywhere, bends of a few tenths of a radian per joint, any rates and forces."""
    q = np.concatenate((rng.normal(size=2), np.cumsum(0.3 * rng.normal(size=n_links))))
    return q, rng.normal(size=n_links + 2), rng.normal(size=n_links)


@pytest.mark.parametrize('n_links', [2, 3, 10, 57, 200])
@pytest.mark.parametrize('body', [{}, UNUSUAL_BODY])
def test_compiled_equals_numpy_and_dense(n_links, body):
    """1e-12 relative to the largest acceleration against the numpy O(N) reference; against
    the dense form too, or the dense form's own rounding where that is larger: forming H and
    solving it loses about eps * cond(H) (seen: at most 0.44 eps cond(H); cond(H) ~ 1e5 at
    N = 200, where a curled body gives ~1e-10)."""
    rng = np.random.default_rng(n_links)
    params = ChainParameters(n_links=n_links, **body)
    work = kernel.new_workspace(n_links)
    for _ in range(4):
        q, qd, forces = walking_state(rng, n_links)
        compiled = kernel.accelerations(q, qd, forces, params, work=work)
        reference = model.accelerations(q, qd, forces, params)
        dense = accelerations_dense(q, qd, forces, params)
        scale = np.max(np.abs(reference))
        np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-12 * scale)
        mass_matrix = equation_of_motion_matrices(q, qd, params)['H']
        dense_rounding = np.finfo(float).eps * np.linalg.cond(mass_matrix)
        np.testing.assert_allclose(compiled, dense, rtol=0,
                                   atol=max(1e-12, dense_rounding) * scale)


def test_the_wave_is_the_papers_travelling_wave():
    """f_i(t) = a sin(2 pi t / T + i lag) + b, i = 1 (head) ... N, written here with numpy."""
    gait = WaveGait(0.7, 1.3, 4.5, -0.9)
    times = np.array([0.0, 1.234, 599.99])
    link = np.arange(1, 13)
    expected = 0.7 * np.sin(2 * np.pi * times[:, None] / 4.5 + link * -0.9) + 1.3
    np.testing.assert_allclose(gait.forces(times, 12), expected, rtol=0, atol=1e-13)
    out = np.empty(12)
    kernel.wave_forces_into(wave_array([gait])[0], 1.234, out)
    np.testing.assert_array_equal(out, gait.forces(1.234, 12))
    assert gait.forces(2.0, 12).shape == (12,) and gait.forces(times[:2], 5).shape == (2, 5)
    forces_at = gait.sampler(12)
    for time, forces in zip(times, gait.forces(times, 12)):
        np.testing.assert_array_equal(forces_at(time), forces)
    assert forces_at(0.5) is forces_at(1.5)  # one array, written again at each call


@pytest.mark.parametrize('hold_interval', [0.01, 0.05])
def test_the_recorded_forces_are_those_that_drove_the_body(hold_interval):
    """An RK4 run records the force of each step; stepping a body command by command with
    those records (as sim_node does) gives the same states, bit for bit.  Held over five
    steps, the record changes only at the hold instants."""
    params = ChainParameters(n_links=6)
    run = run_offline(params, make_gait('direct'), 2.0, method='rk4', step=0.01,
                      output_interval=0.01, hold_interval=hold_interval, perturbation=1e-3)
    stepper = ChainSimulator(params, 0.01, perturbation=1e-3)
    for k in range(len(run.time) - 1):
        stepper.hold_forces(validate_forces(run.forces[k], 6))
        stepper.advance(1)
        np.testing.assert_array_equal(stepper.q, run.q[k + 1])
    every = round(hold_interval / 0.01)
    changes = np.flatnonzero(np.any(np.diff(run.forces, axis=0) != 0.0, axis=1)) + 1
    np.testing.assert_array_equal(changes, np.arange(every, len(run.time), every))


def test_first_non_finite_names_the_entry():
    values = np.zeros(5)
    assert kernel.first_non_finite(values) == -1
    values[3] = np.inf
    values[4] = np.nan
    assert kernel.first_non_finite(values) == 3


def wave_rhs(gait, params):
    """The plain right-hand side a user would hand solve_ivp: numpy O(N) dynamics."""
    def rhs(t, y):
        n = params.n_coordinates
        return np.concatenate((y[n:], model.accelerations(y[:n], y[n:],
                                                          gait.forces(t, params.n_links),
                                                          params)))
    return rhs


@pytest.mark.parametrize('rtol, atol, tolerance', [(1e-10, 1e-12, 1e-10), (1e-3, 1e-6, 1e-6)])
def test_dormand_prince_is_solve_ivp_rk45_per_body(rtol, atol, tolerance):
    params = ChainParameters()
    gait_list = [make_gait(name) for name in ('constant', 'direct', 'retrograde')]
    time = np.arange(0.0, 20.0 + 1e-9, 0.05)
    state0 = initial_state(params, perturbation=1e-3)
    states0 = np.tile(state0, (3, 1))
    out = np.empty((len(time), 3, state0.size))
    outcome = integrators.BatchOutcome.empty(3)
    integrators.dopri_batch(states0, wave_array(gait_list), np.tile(params.physical, (3, 1)),
                            0.0, time, rtol, atol, out, *outcome.arrays())
    assert not outcome.status.any() and np.isnan(outcome.failed_time).all()
    for body, gait in enumerate(gait_list):
        scipy_run = solve_ivp(wave_rhs(gait, params), (0.0, time[-1]), state0, method='RK45',
                              t_eval=time, rtol=rtol, atol=atol)
        assert outcome.evaluations[body] == scipy_run.nfev
        np.testing.assert_allclose(out[:, body], scipy_run.y.T, rtol=0, atol=tolerance)


def test_a_batch_by_rk45_is_each_body_run_alone():
    params = ChainParameters(n_links=7)
    gait_list = [make_gait('direct'), make_gait('retrograde', period=4.0)]
    together = run_offline(params, gait_list, 30.0, perturbation=1e-3)
    for gait, result in zip(gait_list, together):
        alone = run_offline(params, gait, 30.0, perturbation=1e-3)
        np.testing.assert_array_equal(result.q, alone.q)
        assert result.gait_name == gait.name
        assert result.settings == alone.settings and result.outcome == alone.outcome


@pytest.mark.parametrize('method', ['rk4', 'RK45'])
def test_batch_equals_bodies_one_by_one_bitwise_with_1_and_2_threads(method):
    params = ChainParameters(n_links=8)
    lags = np.linspace(-3.0, 3.0, 7)
    gait_list = [WaveGait(phase_lag=lag) for lag in lags]

    def states(results):
        return np.stack([np.concatenate((r.q, r.qd), axis=1) for r in results], axis=1)
    runs = {threads: states(run_offline(params, gait_list, 20.0, method=method,
                                        output_interval=0.1, perturbation=1e-3,
                                        seed=range(7), workers=threads))
            for threads in (1, 2)}
    alone = states([run_offline(params, g, 20.0, method=method, output_interval=0.1,
                                perturbation=1e-3, seed=s) for s, g in enumerate(gait_list)])
    assert np.max(np.abs(runs[1][-1, :, 2:10])) > 1e-3
    np.testing.assert_array_equal(runs[1], runs[2])
    np.testing.assert_array_equal(runs[1], alone)


def test_rk4_batch_is_a_plain_rk4_of_the_reference_dynamics():
    """Fixed-step RK4 written out in numpy on the reference dynamics, for three bodies."""
    params = ChainParameters(n_links=5)
    gait_list = [make_gait('direct'), make_gait('constant'), make_gait('retrograde')]
    step, n_steps = 0.01, 300
    result = run_offline(params, gait_list, n_steps * step, method='rk4', step=step,
                         output_interval=1.0, perturbation=1e-2, seed=range(3))

    def derivative(t, y, gait):
        return np.concatenate((y[7:], model.accelerations(y[:7], y[7:],
                                                          gait.forces(t, 5), params)))
    for body, gait in enumerate(gait_list):
        y = initial_state(params, perturbation=1e-2, seed=body)
        for k in range(n_steps):
            t = k * step
            k1 = derivative(t, y, gait)
            k2 = derivative(t + step / 2, y + step / 2 * k1, gait)
            k3 = derivative(t + step / 2, y + step / 2 * k2, gait)
            k4 = derivative(t + step, y + step * k3, gait)
            y = y + step / 6 * (k1 + 2 * (k2 + k3) + k4)
        np.testing.assert_allclose(result[body].final_state, y, rtol=0, atol=1e-12)


@pytest.mark.parametrize('method', ['rk4', 'RK45'])
def test_a_run_that_fails_keeps_its_samples_and_raises_only_when_asked(method):
    params = ChainParameters(n_links=4)
    gait_list = [make_gait('constant'), make_gait('constant', offset=1e308)]
    finished, failed = run_offline(params, gait_list, 5.0, method=method)
    assert finished.raise_for_failure() is finished and finished.time[-1] == 5.0
    assert failed.outcome.status == 'the state became non-finite'
    assert 0 < len(failed.time) < len(finished.time)
    assert failed.time[-1] <= failed.outcome.failed_time and np.isfinite(failed.q).all()
    with pytest.raises(RunFailed, match='the state became non-finite at t = '):
        failed.raise_for_failure()


@pytest.mark.parametrize('method', ['rk4', 'RK45'])
def test_a_body_that_turns_non_finite_is_named_with_its_time_and_first_bad_coordinate(method):
    params = ChainParameters(n_links=5)
    runaway = make_gait('constant', offset=1e306)
    direct, failed = run_offline(params, [make_gait('direct'), runaway], 5.0, method=method,
                                 step=0.01, output_interval=0.1, perturbation=1e-3)
    message = failed.outcome.error
    assert message.startswith('the state became non-finite at t =')
    assert failed.outcome.bad_coordinate in message
    # The same run stepped one RK4 step at a time by the simulator, a separate code path.
    stepper = ChainSimulator(params, 0.01, perturbation=1e-3)
    stepper.hold_forces(validate_forces(runaway.forces(0.0, 5), 5))
    while stepper.advance(1):
        pass
    if method == 'rk4':
        assert message.endswith(f'at t = {stepper.time:.6g} (first '
                                f'{stepper.failed_coordinate()})')
        assert failed.outcome.failed_time == pytest.approx(stepper.time, abs=1e-12)
    else:
        assert '(first ' in message
    # RK4: four evaluations per step; Dormand-Prince's count is held to solve_ivp's above.
    assert direct.outcome.evaluations == 4 * 500 or method == 'RK45'
    assert direct.outcome.evaluations > 0 and direct.outcome.status == 'finished'
    assert np.isnan(direct.outcome.failed_time) and direct.outcome.bad_coordinate is None


def test_a_simulator_has_its_kernel_when_made_and_every_command_reuses_it():
    """Made, a simulator has loaded (on a first start: compiled) its compiled stepping and
    readout functions, so that no compilation stalls a node's first steps; commands of any
    origin (a list, a message's array.array, a read-only buffer) and readouts into a
    message's bytes reuse those specializations."""
    script = '\n'.join((
        'import array, numpy as np',
        'from multileg_ros.core import integrators, kernel',
        'from multileg_ros.core.model import ChainParameters',
        'from multileg_ros.core.stepped_body import ChainSimulator, validate_forces',
        'compiled = (integrators.rk4_advance, kernel.joint_readout_into,',
        '            kernel.state_readout_into)',
        'def count(): return [len(function.signatures) for function in compiled]',
        'before = count()',
        'sim = ChainSimulator(ChainParameters(n_links=6), 0.01)',
        'made = count()',
        'for command in ([0.5] * 6, array.array("d", [1.0] * 6),',
        '                np.frombuffer(np.full(6, 1.5).tobytes())):',
        '    sim.hold_forces(validate_forces(command, 6))',
        '    assert sim.advance(3)',
        'message = bytearray(4 + 3 * 8 * 5)  # doubles 4 bytes off, as in a CDR message',
        'sim.joint_readout(out=[np.frombuffer(message, np.float64, 5, 4 + 40 * k)',
        '                       for k in range(3)])',
        'assert any(message) and sim.joint_readout()[0].size == 5',
        'head = bytearray(4 + 8 * 13)  # the doubles of a pose and a twist, 4 bytes off',
        'views = [np.frombuffer(head, np.float64, size, 4 + 8 * start)',
        '         for size, start in ((3, 0), (4, 3), (3, 7), (3, 10))]',
        'sim.state_readout(sim.joint_readout(), views[:2], views[2:])',
        'assert any(head)',
        'print(*before, *made, *count())'))
    run = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ['0', '0', '0', '1', '1', '1', '1', '1', '1']


def test_the_compiled_joint_readout_is_the_models_numpy_readout():
    """What sim_node publishes of the joints is the model's vectorised readout, bit for bit,
    whether it returns new arrays or writes into the caller's."""
    params = ChainParameters(n_links=23, **UNUSUAL_BODY)
    sim = ChainSimulator(params, 0.01, 0.4, 0.3, 5)
    sim.hold_forces(validate_forces(np.linspace(-2.0, 3.0, 23), 23))
    assert sim.advance(250)
    q, qd = sim.q, sim.qd
    expected = (model.joint_angles(q), model.joint_velocities(qd),
                model.joint_torques(q, qd, params))
    out = tuple(np.full(22, np.nan) for _ in range(3))
    assert sim.joint_readout(out=out) is out
    for returned, written, reference in zip(sim.joint_readout(), out, expected):
        np.testing.assert_array_equal(returned, reference)
        np.testing.assert_array_equal(written, reference)
    assert np.abs(expected[0]).max() > 0.01 and np.abs(expected[2]).max() > 0.01


def test_the_compiled_state_readout_is_the_joint_readout_and_the_heads_pose_and_twist():
    """What sim_node writes into joint_states, head_pose and head_twist in one compiled call
    is, bit for bit, the joint readout and the head's pose (its yaw as the planar
    quaternion of the model) and velocity read one by one; it leaves the other entries."""
    params = ChainParameters(n_links=17, **UNUSUAL_BODY)
    sim = ChainSimulator(params, 0.01, 0.4, 0.3, 9)
    sim.hold_forces(validate_forces(np.linspace(3.0, -2.0, 17), 17))
    assert sim.advance(321)
    joints = tuple(np.full(16, np.nan) for _ in range(3))
    pose = (np.full(3, -7.0), np.full(4, -7.0))
    twist = (np.full(3, -7.0), np.full(3, -7.0))
    sim.state_readout(joints, pose, twist)
    for written, reference in zip(joints, sim.joint_readout()):
        np.testing.assert_array_equal(written, reference)
    x, y, yaw = sim.head_pose()
    vx, vy, yaw_rate = sim.head_velocity()
    assert abs(yaw) > 0.01 and abs(yaw_rate) > 1e-4 and abs(vx) + abs(vy) > 1e-4
    np.testing.assert_array_equal(pose[0], [x, y, -7.0])
    np.testing.assert_array_equal(pose[1], [-7.0, -7.0, *model.planar_quaternion(yaw)])
    np.testing.assert_array_equal(twist[0], [vx, vy, -7.0])
    np.testing.assert_array_equal(twist[1], [-7.0, -7.0, yaw_rate])
