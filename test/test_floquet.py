"""Floquet exponents of the straight walk against independent facts."""

import numpy as np
import pytest

from multileg_ros.core import floquet, model
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline

pytestmark = pytest.mark.quick


def test_constant_gait_reduces_to_linearised_eigenvalues():
    params = ChainParameters()
    result = floquet.floquet_analysis(params, make_gait('constant'), check_convergence=False)
    jacobian, state = floquet.steady_walk_jacobian(params, 1.1)
    neutral, eigenvalues = floquet.split_symmetries(jacobian, state, params)
    np.testing.assert_allclose(neutral, 0.0, atol=1e-9)
    expected = np.sort(eigenvalues.real)[::-1]
    np.testing.assert_allclose(np.sort(result.exponents)[::-1][:6], expected[:6], atol=1e-6)
    assert result.leading_exponent > 0.05


@pytest.mark.parametrize('gait_name', ['direct', 'retrograde'])
def test_leading_exponent_is_the_growth_rate_of_a_perturbed_run(gait_name):
    params = ChainParameters()
    gait = make_gait(gait_name)
    result = floquet.floquet_analysis(params, gait)
    assert result.convergence < 1e-4
    np.testing.assert_allclose(np.abs(result.neutral_multipliers), 1.0, atol=1e-6)
    state0 = result.periodic_state.copy()
    rng = np.random.default_rng(3)
    size = 1e-12 if gait_name == 'direct' else 1e-9
    state0[3:params.n_links + 2] += size * np.cumsum(rng.standard_normal(params.n_links - 1))
    run = run_offline(params, gait, 240.0 if gait_name == 'direct' else 600.0, rtol=1e-10,
                      atol=1e-14, output_interval=0.1, state0=state0)
    envelope = np.max(np.abs(model.joint_angles(run.q)), axis=1)
    window = (run.time > 40.0) & (envelope < 1e-3)
    assert window.sum() > 500
    fitted = np.polyfit(run.time[window], np.log(envelope[window]), 1)[0]
    assert fitted == pytest.approx(result.leading_exponent, rel=0.03)


def test_order_of_the_gaits():
    params = ChainParameters()
    exponents = {name: floquet.floquet_analysis(params, make_gait(name),
                                                check_convergence=False).leading_exponent
                 for name in ('constant', 'direct', 'retrograde')}
    assert exponents['direct'] > exponents['constant'] > exponents['retrograde'] > 0.0


def test_periodic_walk_is_periodic_for_uneven_forcing():
    """A lag that does not cancel over the body gives a speed that oscillates."""
    params = ChainParameters(n_links=7)
    gait = make_gait('direct', phase_lag=0.3)
    state = floquet.periodic_straight_walk(params, gait)
    run = run_offline(params, gait, gait.period, rtol=1e-11, atol=1e-13, state0=state,
                      output_interval=gait.period / 50)
    speed = run.qd[:, 0]
    assert np.ptp(speed) > 1e-3
    np.testing.assert_allclose(run.qd[-1], state[9:], atol=1e-8)
