"""Initial states, runs of one body or many, and their results.

Both integrators are compiled (:mod:`multileg_ros.core.integrators`): the adaptive
Dormand-Prince 5(4) pair of ``scipy.integrate.solve_ivp``'s ``RK45`` (MATLAB's ode45, as the
paper used), and fixed-step classical Runge-Kutta.  Forces follow a travelling wave
(:class:`multileg_ros.core.gaits.WaveGait`) continuously, or sampled and held.
"""

from dataclasses import dataclass
import math

import numpy as np

from multileg_ros.core import integrators, model
from multileg_ros.core.gaits import sampled_forces, wave_array
from multileg_ros.core.runs import SimulationResult

__all__ = ['initial_state', 'perturb_joint_angles', 'split_state', 'simulate', 'simulate_many',
           'simulate_batch', 'integrate_waves', 'SimulationResult', 'BatchResult',
           'PAPER_INITIAL_ANGLE']

PAPER_INITIAL_ANGLE = 0.01


def initial_state(params, initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0, seed=0):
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


def _whole_multiple(value, step, name):
    """``value / step`` as an int; ``ValueError`` naming ``name`` when it is not whole."""
    ratio = value / step
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f'{name} {value:g} must be a multiple of step {step:g}')
    return int(round(ratio))


def integrate_waves(params, gait_list, states0, time, method='RK45', rtol=1e-3, atol=1e-6,
                    step=0.01, hold_interval=None, with_outcome=False, workers=None):
    """Integrate B bodies of one build under B gaits, sampled at ``time``.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    gait_list : sequence of multileg_ros.core.gaits.WaveGait
        One per body.
    states0 : array_like, shape (B, 2 (N+2))
    time : ndarray, shape (T,)
        Sample times from 0, evenly spaced for ``rk4`` (a multiple of ``step`` apart).
    method : {'RK45', 'rk4'}
        Adaptive Dormand-Prince with ``rtol``/``atol``, each body with its own step; or
        fixed-step RK4 with ``step``.
    hold_interval : float, optional
        Sample the forces every ``hold_interval`` and hold them (for ``rk4`` a multiple of
        ``step``); ``None``: forces follow the wave continuously.

    with_outcome : bool
        Also return the :class:`~multileg_ros.core.integrators.BatchOutcome` (evaluations).
    workers : int, optional
        Threads over the bodies; default ``NUMBA_NUM_THREADS`` (the cores).

    Returns
    -------
    ndarray, shape (T, B, 2 (N+2))
        With ``with_outcome``, ``(states, outcome)``.

    Raises
    ------
    ValueError
        For bad settings.
    RuntimeError
        When a body's state becomes non-finite or its step size too small; names the body,
        the time and the first non-finite coordinate.
    """
    states0 = np.ascontiguousarray(states0, dtype=float)
    n_bodies = len(gait_list)
    size = 2 * params.n_coordinates
    if states0.shape != (n_bodies, size):
        raise ValueError(f'initial states must have shape {(n_bodies, size)}, '
                         f'got {states0.shape}')
    if hold_interval is not None:
        require_positive(hold_interval=hold_interval)
    hold = hold_interval or 0.0
    waves = wave_array(gait_list)
    physical = np.tile(params.physical, (n_bodies, 1))
    out = np.empty((len(time), n_bodies, size))
    outcome = integrators.BatchOutcome.empty(n_bodies)
    if method == 'RK45':
        require_positive(rtol=rtol, atol=atol)
        integrators.dopri_batch(states0, waves, physical, hold, np.asarray(time, dtype=float),
                                rtol, atol, out, *outcome.arrays(), workers=workers)
    elif method == 'rk4':
        require_positive(step=step)
        interval = time[1] - time[0] if len(time) > 1 else step
        steps_per_sample = _whole_multiple(interval, step, 'output_interval')
        if hold_interval is not None:
            _whole_multiple(hold_interval, step, 'hold_interval')
        integrators.rk4_batch(states0, waves, physical, hold, np.full(n_bodies, float(step)),
                              steps_per_sample, out, *outcome.arrays(), workers=workers)
    else:
        raise ValueError(f"unknown method {method!r}; choose 'RK45' or 'rk4'")
    outcome.raise_for_failure(params.n_links)
    return (out, outcome) if with_outcome else out


def simulate(params, gait, t_end, method='RK45', rtol=1e-3, atol=1e-6, step=0.01,
             output_interval=0.05, initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0,
             seed=0, hold_interval=None, state0=None):
    """Integrate one body from its initial state to ``t_end``.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    gait : multileg_ros.core.gaits.WaveGait
    t_end : float
        End time (> 0).
    method, rtol, atol, step, hold_interval
        As in :func:`integrate_waves`.
    output_interval : float
        Spacing of the returned samples; for ``rk4`` a multiple of ``step``.
    initial_angle, perturbation, seed
        The initial state (:func:`initial_state`), unless ``state0`` is given.
    state0 : array_like, shape (2 (N+2),), optional

    Returns
    -------
    SimulationResult
    """
    require_positive(t_end=t_end, output_interval=output_interval)
    if state0 is None:
        state0 = initial_state(params, initial_angle, perturbation, seed)
    state0 = np.asarray(state0, dtype=float)
    if state0.shape != (2 * params.n_coordinates,):
        raise ValueError(f'state0 must have {2 * params.n_coordinates} entries, '
                         f'got {state0.shape}')
    time = sample_times(t_end, output_interval)
    states, outcome = integrate_waves(params, [gait], state0[None, :], time, method, rtol,
                                      atol, step, hold_interval, with_outcome=True)
    states = states[:, 0]
    settings = {'method': method, 'initial_angle': initial_angle,
                'perturbation': perturbation, 'seed': seed, 'hold_interval': hold_interval,
                'evaluations': int(outcome.evaluations[0])}
    settings.update({'rtol': rtol, 'atol': atol} if method == 'RK45' else {'step': step})
    q, qd = split_state(states, params)
    forces = sampled_forces([gait], time, params.n_links, hold_interval or 0.0)[:, 0]
    return SimulationResult(time, q, qd, forces, params, gait.name, settings)


def simulate_many(params, gait_list, t_end, rtol=1e-3, atol=1e-6, output_interval=0.05,
                  initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0, seed=0):
    """Several gaits on bodies of one build from the same start, by Dormand-Prince 5(4).

    Every body keeps its own adaptive step, so each run is exactly :func:`simulate` with
    ``method='RK45'``; the bodies run in parallel.

    Returns
    -------
    list of SimulationResult
        One per gait, in order.
    """
    require_positive(t_end=t_end, output_interval=output_interval)
    state0 = initial_state(params, initial_angle, perturbation, seed)
    time = sample_times(t_end, output_interval)
    states = integrate_waves(params, gait_list, np.tile(state0, (len(gait_list), 1)), time,
                             'RK45', rtol, atol)
    settings = {'method': 'RK45', 'rtol': rtol, 'atol': atol, 'initial_angle': initial_angle,
                'perturbation': perturbation, 'seed': seed, 'hold_interval': None}
    forces = sampled_forces(gait_list, time, params.n_links)
    results = []
    for body, gait in enumerate(gait_list):
        q, qd = split_state(states[:, body], params)
        results.append(SimulationResult(time, q, qd, forces[:, body], params, gait.name,
                                        dict(settings)))
    return results


@dataclass
class BatchResult:
    """Sampled outputs of a batch of bodies integrated together.

    Attributes
    ----------
    time : ndarray, shape (T,)
    joint_angles : ndarray, shape (T, B, N-1)
    head_speed : ndarray, shape (T, B)
    forcing_power : ndarray, shape (T, B)
    final_state : ndarray, shape (B, 2 (N+2))
    """

    time: np.ndarray
    joint_angles: np.ndarray
    head_speed: np.ndarray
    forcing_power: np.ndarray
    final_state: np.ndarray

    def metrics(self, body, threshold=None):
        """The metrics of body ``body`` (:func:`multileg_ros.core.analysis.run_metrics`)."""
        from multileg_ros.core import analysis
        threshold = analysis.DEFAULT_ONSET_THRESHOLD if threshold is None else threshold
        return analysis.run_metrics(self.time, self.joint_angles[:, body],
                                    self.head_speed[:, body], self.forcing_power[:, body],
                                    threshold)


def simulate_batch(params, gait_list, t_end, step=0.01, output_interval=0.05, states0=None,
                   initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0, seeds=None):
    """Integrate B bodies of one build under B gaits with fixed RK4 steps, in parallel.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
        Shared by all bodies.
    gait_list : sequence of multileg_ros.core.gaits.WaveGait
        One per body; forces follow each gait continuously (evaluated at the RK4 stages).
    t_end, step, output_interval : float
        As in :func:`simulate` with ``method='rk4'``.
    states0 : array_like, shape (B, 2 (N+2)), optional
        Initial states; default the paper's, perturbed with ``seeds[b]`` (default ``b``).

    Returns
    -------
    BatchResult
    """
    require_positive(t_end=t_end, output_interval=output_interval)
    if states0 is None:
        seeds = range(len(gait_list)) if seeds is None else seeds
        states0 = np.stack([initial_state(params, initial_angle, perturbation, seed)
                            for seed in seeds])
    time = sample_times(t_end, output_interval)
    states = integrate_waves(params, gait_list, states0, time, 'rk4', step=step)
    q, qd = split_state(states, params)
    forces = sampled_forces(gait_list, time, params.n_links)
    return BatchResult(time, model.joint_angles(q), model.head_speed(qd),
                       model.power_balance(q, qd, forces, params)['forcing'], states[-1])
