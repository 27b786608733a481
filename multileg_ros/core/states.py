"""States of the body: the paper's initial state, a seeded perturbation of it, and the split of a
state into coordinates and velocities; the sample times of a run."""

import math

import numpy as np

from multileg_ros.core.defaults import DEFAULTS

__all__ = ['initial_state', 'perturb_joint_angles', 'split_state', 'sample_times',
           'require_positive']


def initial_state(params, initial_angle=DEFAULTS.initial_angle,
                  perturbation=DEFAULTS.perturbation, seed=0):
    """The paper's initial state, optionally with a seeded perturbation of the joint angles.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    initial_angle : float
        Yaw of every link [rad]; the paper uses 0.01.
    perturbation : float
        Standard deviation [rad] of normal noise added to each joint angle (0: none).
    seed : int
        Seed of the noise generator.

    Returns
    -------
    numpy.ndarray, shape (2 (N+2),)
        ``[q, qd]`` with the head at the origin and all velocities zero.
    """
    for name, value in (('initial_angle', initial_angle), ('perturbation', perturbation)):
        if not math.isfinite(float(value)):
            raise ValueError(f'{name} must be finite, got {value}')
    if perturbation < 0.0:
        raise ValueError(f'perturbation must not be negative, got {perturbation}')
    state = np.zeros(2 * params.n_coordinates)
    state[2:params.n_coordinates] = float(initial_angle)
    return perturb_joint_angles(state, params, perturbation, np.random.default_rng(seed))


def perturb_joint_angles(state, params, size, rng):
    """A copy of ``state`` with normal noise of standard deviation ``size`` [rad] added to
    each joint angle (the head link's yaw kept), drawn from ``rng``."""
    perturbed = np.array(state, dtype=float)
    perturbed[3:params.n_coordinates] -= np.cumsum(size * rng.standard_normal(params.n_links - 1))
    return perturbed


def split_state(state, params):
    """``(q, qd)`` views of a state array of shape ``(..., 2 (N+2))``."""
    n_coordinates = params.n_links + 2
    return state[..., :n_coordinates], state[..., n_coordinates:]


def require_positive(**values):
    """Raise ``ValueError`` naming the first value that is not positive and finite."""
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{name} must be positive and finite, got {value}')


def sample_times(t_end, output_interval):
    """``0, dt, 2 dt ...`` up to ``t_end`` (included when it is a multiple of ``dt``)."""
    n_samples = int(math.floor(t_end / output_interval + 1e-9)) + 1
    return np.arange(n_samples) * output_interval
