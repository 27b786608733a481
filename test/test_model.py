"""The equation of motion against an independent formulation, energy and symmetry facts."""

import numpy as np
import pytest
from scipy.integrate import trapezoid

import lagrangian_reference
from multileg_ros.core import model
from multileg_ros.core.dense import accelerations_dense
from multileg_ros.core.gaits import WaveGait, make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.core.states import initial_state, split_state

pytestmark = pytest.mark.quick


def random_state(rng, params, angle_scale=1.0):
    n = params.n_coordinates
    q = rng.normal(size=n)
    q[2:] = angle_scale * rng.normal(size=n - 2)
    return q, rng.normal(size=n), rng.normal(size=params.n_links)


@pytest.mark.parametrize('n_links', [2, 3, 10])
def test_accelerations_match_lagrangian_reference(n_links):
    rng = np.random.default_rng(n_links)
    params = ChainParameters(n_links=n_links, mass=1.3, yaw_inertia=0.2, link_length=0.8,
                             spring_stiffness=1.7, damper_coefficient=0.4, drag_along=0.6,
                             drag_across=7.0)
    for _ in range(5):
        q, qd, forces = random_state(rng, params)
        expected = lagrangian_reference.accelerations(q, qd, forces, params)
        np.testing.assert_allclose(model.accelerations(q, qd, forces, params), expected,
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize('n_links', [2, 3, 10, 57, 200])
def test_fast_accelerations_match_dense_equation_1(n_links):
    rng = np.random.default_rng(100 + n_links)
    params = ChainParameters(n_links=n_links)
    for _ in range(3):
        # Bodies as they walk: bends of a few tenths of a radian per joint.
        q, qd, forces = random_state(rng, params, angle_scale=0.3)
        q[2:] = np.cumsum(q[2:]) / np.sqrt(n_links)
        dense = accelerations_dense(q, qd, forces, params)
        scale = max(1.0, np.max(np.abs(dense)))
        np.testing.assert_allclose(model.accelerations(q, qd, forces, params), dense,
                                   rtol=0, atol=1e-10 * scale)


def test_batched_accelerations_equal_one_by_one():
    rng = np.random.default_rng(7)
    params = ChainParameters(n_links=6)
    q = rng.normal(size=(4, 3, 8))
    qd = rng.normal(size=(4, 3, 8))
    forces = rng.normal(size=(4, 3, 6))
    batched = model.accelerations(q, qd, forces, params)
    assert batched.shape == (4, 3, 8)
    for index in np.ndindex(4, 3):
        np.testing.assert_allclose(batched[index],
                                   model.accelerations(q[index], qd[index], forces[index],
                                                       params), rtol=0, atol=1e-12)


def bent_state(params, rng):
    state = initial_state(params, perturbation=0.3, seed=int(rng.integers(1000)))
    state[params.n_coordinates:] = 0.2 * rng.normal(size=params.n_coordinates)
    return state


def mechanical_energy(result):
    return (model.kinetic_energy(result.q, result.qd, result.params)
            + model.spring_energy(result.q, result.params))


def test_link_endpoints_walk_the_links_from_the_head():
    """Each end is the one before it less ``link_length`` along its link's axis, the head
    point first; one body or a batch of them."""
    params = ChainParameters(n_links=7, link_length=0.6)
    rng = np.random.default_rng(11)
    bodies = rng.normal(size=(3, 4, params.n_coordinates)) * 2.0
    ends = model.link_endpoints(bodies, params)
    assert ends.shape == (3, 4, 8, 2)
    for q, body_ends in zip(bodies.reshape(-1, params.n_coordinates), ends.reshape(-1, 8, 2)):
        expected = [q[:2]]
        for theta in q[2:]:
            expected.append(expected[-1] - 0.6 * np.array([np.cos(theta), np.sin(theta)]))
        np.testing.assert_allclose(body_ends, expected, rtol=0, atol=1e-13)
        np.testing.assert_array_equal(model.link_endpoints(q, params), body_ends)


def test_unforced_energy_never_increases():
    params = ChainParameters()
    state0 = bent_state(params, np.random.default_rng(3))
    result = run_offline(params, WaveGait(0.0, 0.0), 30.0, rtol=1e-10, atol=1e-12,
                         output_interval=0.01, state0=state0)
    energy = mechanical_energy(result)
    assert energy[-1] < 0.01 * energy[0]
    assert np.max(np.diff(energy)) <= 1e-9 * energy[0]


@pytest.mark.parametrize('stiffness', [0.0, 1.0])
def test_energy_conserved_without_dissipation(stiffness):
    params = ChainParameters(spring_stiffness=stiffness, damper_coefficient=0.0,
                             drag_along=0.0, drag_across=0.0)
    state0 = bent_state(params, np.random.default_rng(4))
    rtol = 1e-9
    result = run_offline(params, WaveGait(0.0, 0.0), 20.0, rtol=rtol, atol=1e-12,
                         state0=state0)
    energy = mechanical_energy(result)
    assert energy[0] > 0.1
    assert np.max(np.abs(energy - energy[0])) < 1e3 * rtol * energy[0]


def test_energy_balance_of_forced_run():
    """Work of the forces minus dissipation equals the change of kinetic + spring energy."""
    params = ChainParameters()
    result = run_offline(params, make_gait('direct'), 40.0, rtol=1e-10, atol=1e-12,
                         output_interval=0.002, perturbation=0.05, seed=2)
    powers = model.power_balance(result.q, result.qd, result.forces, params)
    net_power = powers['forcing'] - powers['drag'] - powers['damper']
    work = trapezoid(net_power, result.time)
    energy = mechanical_energy(result)
    assert powers['forcing'].mean() > 1.0
    assert abs((energy[-1] - energy[0]) - work) < 1e-4 * trapezoid(powers['forcing'],
                                                                        result.time)


def test_straight_body_walks_straight_at_f_over_cx():
    params = ChainParameters()
    result = run_offline(params, make_gait('constant'), 60.0, rtol=1e-10, atol=1e-12,
                         perturbation=0.0)
    assert np.max(np.abs(result.joint_angles)) <= 1e-12
    np.testing.assert_allclose(result.q[:, 2:], 0.01, rtol=0, atol=1e-12)
    expected_speed = 1.1 / params.drag_along
    np.testing.assert_allclose(result.head_speed[-1], expected_speed, rtol=1e-4)
    heading = np.arctan2(result.qd[-1, 1], result.qd[-1, 0])
    np.testing.assert_allclose(heading, 0.01, atol=1e-9)


@pytest.mark.parametrize('shift, rotation', [((5.0, -3.0), 0.0), ((0.0, 0.0), 1.2),
                                             ((-2.0, 7.5), -2.5)])
def test_joint_history_invariant_under_planar_motion(shift, rotation):
    params = ChainParameters()
    state0 = initial_state(params, perturbation=1e-3, seed=5)
    q0, qd0 = split_state(state0.copy(), params)
    moved = state0.copy()
    q_moved, _ = split_state(moved, params)
    c, s = np.cos(rotation), np.sin(rotation)
    q_moved[:2] = np.array([[c, -s], [s, c]]) @ q0[:2] + np.array(shift)
    q_moved[2:] += rotation
    assert np.all(qd0 == 0.0)
    gait = make_gait('direct')
    reference = run_offline(params, gait, 30.0, method='rk4', state0=state0)
    transformed = run_offline(params, gait, 30.0, method='rk4', state0=moved)
    np.testing.assert_allclose(transformed.joint_angles, reference.joint_angles, rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose(transformed.head_speed, reference.head_speed, rtol=0,
                               atol=1e-9)


def test_rk4_agrees_with_adaptive_at_t50():
    params = ChainParameters()
    gait = make_gait('direct')
    fixed = run_offline(params, gait, 50.0, method='rk4', step=0.01, perturbation=1e-3, seed=1)
    adaptive = run_offline(params, gait, 50.0, rtol=1e-11, atol=1e-13, perturbation=1e-3, seed=1)
    assert np.max(np.abs(fixed.joint_angles[-1])) > 1e-4
    np.testing.assert_allclose(fixed.joint_angles[-1], adaptive.joint_angles[-1], rtol=0,
                               atol=1e-6)


def test_rk4_hold_matches_continuous_when_forces_are_constant():
    params = ChainParameters(n_links=4)
    gait = make_gait('constant')
    held = run_offline(params, gait, 5.0, method='rk4', perturbation=1e-2, hold_interval=0.01)
    continuous = run_offline(params, gait, 5.0, method='rk4', perturbation=1e-2)
    np.testing.assert_array_equal(held.q, continuous.q)
