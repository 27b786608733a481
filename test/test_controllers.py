"""Closed-loop controllers: the two examples' claims, the compiled form against the Python
form, refusals, and a lock-step ROS run against the offline run."""

from pathlib import Path

import numpy as np
import pytest

from multileg_ros.controller_loader import load_controller
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.ros.bags import read_run
from helpers import (fresh_domain_id, lock_step_recording, multileg, Output,
                     start_console_script, stop)

HEAD_SPEED = 'multileg_ros.example_controllers.head_speed:HeadSpeedPI'
# A lock-step run of 2 s, a command every 5 steps of 0.01 s, and what sim_node's closing line
# says of its commands: one per 0.05 s, the final time's among them.
SHORT_LOCK_STEP_RUN = {'lock_step': True, 'steps_per_command': 5, 'publish_rate': 20.0,
                       'duration': 2.0}
SHORT_RUN_COMMANDS = 'link_forces taken 41, rejected 0'
PHASE_FEEDBACK = 'multileg_ros.example_controllers.phase_feedback:PhaseFeedbackGait'
FAILING = f'{Path(__file__).parent / "controller_examples.py"}:Failing'
PARAMS = ChainParameters()


@pytest.mark.quick
@pytest.mark.parametrize('gait', ['direct', 'retrograde'])
@pytest.mark.parametrize('compiled', [False, True], ids=['python', 'compiled'])
def test_phase_feedback_without_feedback_is_the_held_open_loop_wave_bit_for_bit(
        gait, compiled):
    open_loop = run_offline(PARAMS, make_gait(gait), 60.0, method='rk4', step=0.01,
                            hold_interval=0.05, output_interval=0.05, perturbation=1e-3)
    lag = make_gait(gait).phase_lag
    controller = load_controller(PHASE_FEEDBACK, 10, {'sigma': 0.0, 'phase_lag': lag})
    closed = run_offline(PARAMS, controller, 60.0, perturbation=1e-3, compiled=compiled)
    assert closed.outcome.finished
    assert np.array_equal(closed.time, open_loop.time)
    assert np.array_equal(closed.q, open_loop.q)
    assert np.array_equal(closed.qd, open_loop.qd)
    assert np.abs(open_loop.joint_angles).max() > 1e-3  # a body that bends, not a line


@pytest.mark.quick
def test_the_feedback_changes_the_run():
    """σ reaches the body: a nonzero gain gives another run (the test above is not empty)."""
    runs = [run_offline(PARAMS, load_controller(PHASE_FEEDBACK, 10, {'sigma': sigma}), 60.0,
                        perturbation=1e-2) for sigma in (0.0, 2.0)]
    assert np.abs(runs[0].q - runs[1].q).max() > 1e-6


@pytest.mark.quick
def test_the_head_speed_controller_holds_its_target_within_one_percent():
    target = 1.8
    run = run_offline(PARAMS, load_controller(HEAD_SPEED, 10, {'target_speed': target}),
                      600.0, perturbation=1e-9)
    per_period = int(round(6.0 / 0.05))
    speed = run.head_speed
    averages = {int(round(run.time[k])): speed[k:k + per_period].mean()
                for k in range(0, len(speed) - per_period + 1, per_period)}
    held = {start: average for start, average in averages.items() if start >= 200}
    assert len(held) == 66  # every period from t = 200 to 600
    assert max(abs(average / target - 1.0) for average in held.values()) < 0.01
    # Without the controller the direct wave walks at about 2: the offset really moved.
    assert abs(averages[0] / target - 1.0) > 0.05
    assert run.forces[-1].mean() < 1.1 - 0.05


@pytest.mark.quick
@pytest.mark.parametrize('spec, values', [(HEAD_SPEED, {'target_speed': 2.0}),
                                          (PHASE_FEEDBACK, {'sigma': 1.5})],
                         ids=['head_speed', 'phase_feedback'])
def test_the_compiled_form_is_the_python_method(spec, values):
    runs = [run_offline(PARAMS, load_controller(spec, 10, values), 120.0, perturbation=1e-2,
                        compiled=compiled) for compiled in (False, True)]
    assert runs[1].settings['form'] == 'compiled'
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].forces, runs[1].forces)


@pytest.mark.quick
@pytest.mark.parametrize('mode, what', [
    (0, 'raised at t = 1: RuntimeError: sensor lost'),
    (1, 'at t = 1 returned a bad command: expected 10 forces, got 9'),
    (2, 'at t = 1 returned a bad command: force 1 of 10 is nan'),
    (3, 'at t = 1 returned a bad command: force on link 1 is 1e+06, beyond max_force 2000'),
], ids=['raises', 'short', 'nan', 'beyond'])
def test_a_bad_command_ends_the_offline_run_in_one_line_keeping_the_samples(
        tmp_path, mode, what):
    result = multileg('simulate', '--controller', FAILING, '--set', f'mode={mode}',
                      '--t-end', '5', '--out', tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        f'multileg: error: controller Failing {what}')
    written = np.load(tmp_path / 'trajectory.npz')
    assert written['time'][-1] == pytest.approx(1.0)
    assert np.all(np.isfinite(written['q'])) and len(written['time']) == 21


@pytest.mark.quick
@pytest.mark.parametrize('arguments, message', [
    (['--controller', 'no_such_module:X'], "cannot import no_such_module"),
    (['--controller', FAILING.replace(':Failing', ':Nothing')], 'has no Controller subclass'),
    (['--controller', FAILING, '--set', 'gain=1'], "unknown parameter 'gain'"),
    (['--controller', FAILING, '--set', 'period=3'], 'period is a gait parameter'),
    (['--controller', PHASE_FEEDBACK, '--step', '0.03'], 'not a whole number of integration'),
    (['--controller', PHASE_FEEDBACK, '--gait', 'direct'], 'not both'),
], ids=['module', 'class', 'parameter', 'gait-parameter', 'period', 'both'])
def test_a_bad_controller_is_refused_in_one_line(tmp_path, arguments, message):
    result = multileg('simulate', *arguments, '--t-end', '1', '--out', tmp_path / 'out')
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('multileg: error: ') and message in lines[0]
    assert not (tmp_path / 'out').exists()  # refused before anything was written


def lock_step_controller_run(tmp_path, spec, values, duration, perturbation):
    """A lock-step bag of sim_node driven by controller_node; ``(bag, controller log)``."""
    bag = tmp_path / 'bag'
    _, log = lock_step_recording(bag, fresh_domain_id(), 'closed loop', duration, perturbation,
                                 'controller_node', {'controller': spec, 'use_sim_time': True,
                                                     **values})
    return bag, log


@pytest.mark.nodes
@pytest.mark.parametrize('spec, values', [(HEAD_SPEED, {'target_speed': 1.9}),
                                          (PHASE_FEEDBACK, {'sigma': 2.0})],
                         ids=['head_speed', 'phase_feedback'])
def test_a_lock_step_ros_run_is_the_offline_run(tmp_path, spec, values):
    bag, _ = lock_step_controller_run(tmp_path, spec, values, 30.0, 1e-2)
    recorded = read_run(bag)
    offline = run_offline(PARAMS, load_controller(spec, 10, values), 30.0, perturbation=1e-2)
    assert np.array_equal(recorded.time.round(9), offline.time.round(9))
    np.testing.assert_allclose(recorded.q, offline.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(recorded.qd, offline.qd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(recorded.forces, offline.forces, rtol=0, atol=1e-9)


@pytest.mark.nodes
def test_a_bad_return_keeps_the_last_good_command_and_the_run_goes_on(tmp_path):
    bag, log = lock_step_controller_run(tmp_path, FAILING, {'mode': 2.0}, 3.0, 0.0)
    recorded = read_run(bag)
    assert recorded.time[-1] == pytest.approx(3.0)
    np.testing.assert_array_equal(recorded.forces, np.full_like(recorded.forces, 1.1))
    assert 'returned a bad command: force 1 of 10 is nan; keeping the last good command' in log


@pytest.mark.quick
def test_the_closed_loops_floquet_exponent_is_the_growth_of_its_runs():
    """Checked against two things outside the monodromy: the growth a run shows, and the
    open loop's exponent (continuous forcing, core.floquet)."""
    from multileg_ros.core.floquet import closed_loop_floquet, floquet_analysis
    exponents = {}
    for sigma in (0.0, 2.0):
        controller = load_controller(PHASE_FEEDBACK, 10, {'sigma': sigma})
        analysis = closed_loop_floquet(PARAMS, controller, 6.0)
        assert analysis.periodicity_error < 1e-9
        # The plane's symmetries.
        np.testing.assert_allclose(analysis.neutral_multipliers, 1.0, atol=1e-6)
        # The oscillator phases: a shifted phase is not pulled back.
        assert np.sum(np.abs(np.abs(analysis.multipliers) - 1.0) < 1e-6) >= 10
        run = run_offline(PARAMS, controller, 300.0, perturbation=1e-9)
        assert analysis.leading_exponent == pytest.approx(run.metrics()['growth_rate'],
                                                          rel=0.01)
        exponents[sigma] = analysis.leading_exponent
    # The feedback acts through axial forces, which the bend of a straight body does not feel
    # at first order: the exponent does not depend on sigma.
    assert exponents[2.0] == pytest.approx(exponents[0.0], abs=1e-9)
    continuous = floquet_analysis(PARAMS, make_gait('direct'), check_convergence=False)
    assert exponents[0.0] == pytest.approx(continuous.leading_exponent, rel=1e-3)


@pytest.mark.slow
def test_a_sweep_over_a_controller_parameter_resumes(tmp_path):
    arguments = ['sweep', '--controller', PHASE_FEEDBACK, '--axis', 'sigma=0,2', '--set',
                 'k=1.1', '--t-end', '60', '--out', tmp_path]
    first = multileg(*arguments)
    assert first.returncode == 0, first.stderr
    rows = (tmp_path / 'sweep.csv').read_text().splitlines()
    assert rows[0].startswith('index,sigma,leading_exponent,late_amplitude')
    assert len(rows) == 3
    exponents = [float(row.split(',')[2]) for row in rows[1:]]
    assert exponents[0] == pytest.approx(exponents[1], abs=1e-9)
    again = multileg(*arguments)
    assert again.returncode == 0 and 'sweep: 2 / 2 points' in again.stderr.splitlines()[0]
    assert (tmp_path / 'sweep.csv').read_text().splitlines() == rows


@pytest.mark.nodes
def test_a_controller_whose_readers_match_after_the_first_state_still_answers(participant,
                                                                                domain_id):
    """Discovery brings a node's writers and readers apart: a lock-step sim_node may see a
    driver's link_forces writer, find no reader of its states yet and publish its first
    state.  Here the test's own link_forces writer, which never writes, is that driver; the
    controller started after that first state still gets it (its lock-step readers are
    transient-local) and answers every tick to the run's end."""
    from std_msgs.msg import Float64MultiArray
    from multileg_ros.ros.gait_node import COMMAND_QOS
    sim = start_console_script('sim_node', SHORT_LOCK_STEP_RUN, domain_id)
    sim_output = Output(sim)
    participant.node.create_publisher(Float64MultiArray, 'link_forces', COMMAND_QOS)
    driver = None
    try:
        participant.spin_until(lambda: 'lock-step: 5 step(s)' in sim_output.text(), 60.0,
                               'sim_node to start on the silent driver')
        driver = start_console_script('controller_node', {'lock_step': True,
                                                          'controller': HEAD_SPEED},
                                      domain_id)
        participant.spin_until(lambda: sim.poll() is not None, 60.0, 'the end of the run')
    finally:
        driver_log = stop(driver)[1] if driver is not None else ''
        status, log = stop(sim, output=sim_output)
    assert status == 0, log + driver_log
    assert SHORT_RUN_COMMANDS in log, log + driver_log


@pytest.mark.nodes
def test_a_lock_step_sim_node_started_first_waits_for_its_controller(domain_id):
    """sim_node publishes its first state once a driver is there and hears it: a controller
    commands from that state, which is not published again when its tick is asked again."""
    sim = start_console_script('sim_node', SHORT_LOCK_STEP_RUN, domain_id)
    sim_output = Output(sim)
    driver = None
    try:
        sim_output.wait_for('lock-step: waiting for a driver')
        driver = start_console_script('controller_node', {'lock_step': True,
                                                          'controller': HEAD_SPEED},
                                      domain_id)
        sim.wait(60.0)  # the run's end ends sim_node
    finally:
        if driver is not None:
            stop(driver)
        status, log = stop(sim, output=sim_output)
    assert status == 0, log
    assert SHORT_RUN_COMMANDS in log, log
