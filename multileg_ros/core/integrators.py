"""Compiled integrators: fixed-step RK4 and Dormand-Prince 5(4), for one body or a batch.

Whole time spans run inside compiled code.  A batch integrates its bodies in parallel over
the cores (``prange``); each body runs exactly the code of a single run, so its result does
not depend on the batch or the thread count, bit for bit.

Both batch integrators take the same arguments where they mean the same: the initial states,
each body's wave and physical parameters, the hold, then their own step settings, then the
sampled states and the outcome of each body (:class:`BatchOutcome`: status, right-hand-side
evaluations, and where a state turned non-finite, the time and the first coordinate).
Forcing is a travelling wave per body, ``wave = [a, b, T, lag]`` (see
:func:`multileg_ros.core.kernel.wave_forces_into`), either followed continuously (RK4: at the
stage times) or sampled every ``hold`` time units and held (zero-order hold, as a simulator
fed by messages sees it).

:func:`dopri_batch` is scipy's ``solve_ivp(method='RK45')`` (MATLAB's ode45) per body: the
same Butcher tableau, RMS error norm, step-size control (safety 0.9, factors 0.2 ... 10, no
growth right after a rejection), Hairer's first step, and Shampine's quartic dense output at
the sample times.  The tests hold it to ``solve_ivp`` within 1e-10.
"""

from dataclasses import dataclass
import math

import numba
import numpy as np

from multileg_ros.core.kernel import (first_non_finite, held_time, new_workspace,
                                      state_derivative, wave_forces_into)
from multileg_ros.core.model import coordinate_name

__all__ = ['rk4_step', 'rk4_advance', 'rk4_batch', 'dopri_batch', 'BatchOutcome', 'STATUS',
           'DOPRI_STATUS']

jit = numba.njit(cache=True, nogil=True, error_model='numpy')
parallel_jit = numba.njit(cache=True, nogil=True, parallel=True, error_model='numpy')

#: Exit status of a body of :func:`rk4_batch` or :func:`dopri_batch`.
STATUS = {0: 'finished', 1: 'step size too small', 2: 'the state became non-finite'}
FINISHED, STEP_TOO_SMALL, NON_FINITE = 0, 1, 2
DOPRI_STATUS = STATUS


@dataclass
class BatchOutcome:
    """How each body of a batch integration ended, as the compiled integrators write it.

    Attributes
    ----------
    status : ndarray of int64, shape (B,)
        :data:`STATUS` per body.
    evaluations : ndarray of int64, shape (B,)
        Right-hand-side evaluations per body (``solve_ivp``'s ``nfev``).
    failed_time : ndarray, shape (B,)
        Where a body failed: the time of its first non-finite sample (RK4) or of the step
        that failed (Dormand-Prince); NaN for a body that finished.
    bad_coordinate : ndarray of int64, shape (B,)
        The first non-finite entry of the failed state, or -1.
    """

    status: np.ndarray
    evaluations: np.ndarray
    failed_time: np.ndarray
    bad_coordinate: np.ndarray

    @classmethod
    def empty(cls, n_bodies):
        return cls(np.zeros(n_bodies, dtype=np.int64), np.zeros(n_bodies, dtype=np.int64),
                   np.full(n_bodies, np.nan), np.full(n_bodies, -1, dtype=np.int64))

    def arrays(self):
        """The output arrays, in the order the compiled integrators take them."""
        return self.status, self.evaluations, self.failed_time, self.bad_coordinate

    @property
    def failed(self):
        """The bodies that did not finish."""
        return np.flatnonzero(self.status != FINISHED)

    def describe(self, body, n_links):
        """What happened to ``body``, in words: status, time and the coordinate."""
        text = STATUS[int(self.status[body])]
        if self.status[body] != FINISHED:
            text += f' at t = {self.failed_time[body]:.6g}'
        if self.bad_coordinate[body] >= 0:
            text += f' (first {coordinate_name(int(self.bad_coordinate[body]), n_links)})'
        return text

    def raise_for_failure(self, n_links, what='integration'):
        """``RuntimeError`` naming the first body that did not finish, and what happened."""
        for body in self.failed[:1]:
            raise RuntimeError(f'{what} of body {body} failed: {self.describe(body, n_links)}')


@jit
def rk4_step(state, forces_start, forces_mid, forces_end, step, physical, work, stages,
             out):
    """One classical Runge-Kutta step with the forces at the start, middle and end.

    ``stages`` is scratch of shape ``(5, 2 (N+2))``; ``out`` may not be ``state``.
    """
    k1, k2, k3, k4, trial = stages[0], stages[1], stages[2], stages[3], stages[4]
    size = state.shape[0]
    state_derivative(state, forces_start, physical, work, k1)
    for i in range(size):
        trial[i] = state[i] + 0.5 * step * k1[i]
    state_derivative(trial, forces_mid, physical, work, k2)
    for i in range(size):
        trial[i] = state[i] + 0.5 * step * k2[i]
    state_derivative(trial, forces_mid, physical, work, k3)
    for i in range(size):
        trial[i] = state[i] + step * k3[i]
    state_derivative(trial, forces_end, physical, work, k4)
    for i in range(size):
        out[i] = state[i] + (step / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@jit
def rk4_advance(state, forces, step, n_steps, physical, work, stages, spare):
    """Advance ``state`` in place by up to ``n_steps`` RK4 steps under constant ``forces``.

    Returns
    -------
    int
        Steps done; fewer than ``n_steps`` when the next state would not be finite (the last
        finite state is kept).
    """
    for done in range(n_steps):
        rk4_step(state, forces, forces, forces, step, physical, work, stages, spare)
        if first_non_finite(spare) >= 0:
            return done
        state[:] = spare
    return n_steps


@jit
def _rk4_body(state0, wave, physical, hold, step, steps_per_sample, out):
    """One body of :func:`rk4_batch`; returns ``(status, evaluations, failed time, first
    non-finite coordinate)``."""
    n_links = state0.shape[0] // 2 - 2
    work = new_workspace(n_links)
    stages = np.empty((5, state0.shape[0]))
    forces = np.empty((3, n_links))
    state = state0.copy()
    spare = np.empty_like(state)
    out[0] = state
    step_index = 0
    for sample in range(1, out.shape[0]):
        for _ in range(steps_per_sample):
            t = step_index * step
            if hold > 0.0:
                wave_forces_into(wave, held_time(t, hold), forces[0])
                rk4_step(state, forces[0], forces[0], forces[0], step, physical, work,
                         stages, spare)
            else:
                wave_forces_into(wave, t, forces[0])
                wave_forces_into(wave, t + 0.5 * step, forces[1])
                wave_forces_into(wave, t + step, forces[2])
                rk4_step(state, forces[0], forces[1], forces[2], step, physical, work,
                         stages, spare)
            state, spare = spare, state
            step_index += 1
        coordinate = first_non_finite(state)
        if coordinate >= 0:
            return NON_FINITE, 4 * step_index, step_index * step, coordinate
        out[sample] = state
    return FINISHED, 4 * step_index, np.nan, -1


@parallel_jit
def rk4_batch(states0, waves, physical, hold, steps, steps_per_sample, out, status,
              evaluations, failed_time, bad_coordinate):
    """Integrate B bodies (of the same N) with fixed RK4 steps, in parallel over the cores.

    Parameters
    ----------
    states0 : ndarray, shape (B, 2 (N+2))
    waves : ndarray, shape (B, 4)
        Each body's wave ``[a, b, T, lag]``.
    physical : ndarray, shape (B, 7)
        Each body's physical parameters (:func:`multileg_ros.core.kernel.physical_array`).
    hold : float
        0: forces follow the wave at the stage times; > 0: the wave is sampled every ``hold``
        time units and held (a whole number of each body's steps).
    steps : ndarray, shape (B,)
        Each body's step.
    steps_per_sample : int
        Steps between two stored samples.
    out : ndarray, shape (T, B, 2 (N+2))
        Sample s is the state after ``s * steps_per_sample`` steps.
    status, evaluations, failed_time, bad_coordinate : ndarray, shape (B,)
        :meth:`BatchOutcome.arrays`, written per body.
    """
    for body in numba.prange(states0.shape[0]):
        status[body], evaluations[body], failed_time[body], bad_coordinate[body] = _rk4_body(
            states0[body], waves[body], physical[body], hold, steps[body], steps_per_sample,
            out[:, body])


# Dormand-Prince 5(4): the tableau of scipy.integrate.RK45.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933,
     87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 5.0


@jit
def _forced_derivative(t, y, wave, hold, physical, work, forces, out):
    """``dy/dt`` at time ``t`` under the wave, held over ``hold`` when ``hold > 0``."""
    wave_forces_into(wave, held_time(t, hold), forces)
    state_derivative(y, forces, physical, work, out)


@jit
def _rms(values):
    total = 0.0
    for v in values:
        total += v * v
    return math.sqrt(total / values.shape[0])


@jit
def _initial_step(y0, f0, t_end, rtol, atol, wave, hold, physical, work, forces, scratch):
    """Hairer's starting step, as ``scipy.integrate._ivp.common.select_initial_step``."""
    size = y0.shape[0]
    scaled_y = scratch[0]
    scaled_f = scratch[1]
    for i in range(size):
        scale = atol + abs(y0[i]) * rtol
        scaled_y[i] = y0[i] / scale
        scaled_f[i] = f0[i] / scale
    d0 = _rms(scaled_y)
    d1 = _rms(scaled_f)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    y1 = scratch[2]
    for i in range(size):
        y1[i] = y0[i] + h0 * f0[i]
    f1 = scratch[3]
    _forced_derivative(h0, y1, wave, hold, physical, work, forces, f1)
    for i in range(size):
        scaled_f[i] = (f1[i] - f0[i]) / (atol + abs(y0[i]) * rtol)
    d2 = _rms(scaled_f) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100.0 * h0, h1, t_end)


@jit
def _dopri_body(y0, wave, physical, hold, sample_times, rtol, atol, out):
    """One body of :func:`dopri_batch`; returns ``(status, right-hand-side evaluations,
    failed time, first non-finite coordinate)``."""
    size = y0.shape[0]
    n_links = size // 2 - 2
    work = new_workspace(n_links)
    forces = np.empty(n_links)
    stages = np.empty((7, size))
    scratch = np.empty((4, size))
    y = y0.copy()
    y_new = np.empty(size)
    t_end = sample_times[-1]
    t = 0.0
    _forced_derivative(t, y, wave, hold, physical, work, forces, stages[0])
    f = stages[0].copy()
    h_abs = _initial_step(y, f, t_end, rtol, atol, wave, hold, physical, work, forces, scratch)
    evaluations = 2
    next_sample = 0
    while t < t_end:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return STEP_TOO_SMALL, evaluations, t, -1
            t_new = t + h_abs
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            stages[0] = f
            for s in range(1, 6):
                for i in range(size):
                    increment = 0.0
                    for r in range(s):
                        increment += stages[r, i] * _A[s, r]
                    scratch[0, i] = y[i] + increment * h
                _forced_derivative(t + _C[s] * h, scratch[0], wave, hold, physical, work,
                                   forces, stages[s])
            for i in range(size):
                increment = 0.0
                for r in range(6):
                    increment += stages[r, i] * _B[r]
                y_new[i] = y[i] + h * increment
            _forced_derivative(t + h, y_new, wave, hold, physical, work, forces, stages[6])
            evaluations += 6
            for i in range(size):
                error = 0.0
                for r in range(7):
                    error += stages[r, i] * _E[r]
                scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                scratch[1, i] = error * h / scale
            error_norm = _rms(scratch[1])
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            if not math.isfinite(error_norm):
                return NON_FINITE, evaluations, t, first_non_finite(scratch[1])
            h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)
            rejected = True
        coordinate = first_non_finite(y_new)
        if coordinate >= 0:
            return NON_FINITE, evaluations, t_new, coordinate
        # Dense output on (t, t_new]: y(t + x h) = y + h sum_j Q_j x^(j+1), Q = K^T P.
        while next_sample < sample_times.shape[0] and sample_times[next_sample] <= t_new:
            x = (sample_times[next_sample] - t) / h
            for i in range(size):
                acc = 0.0
                power = x
                for j in range(4):
                    q = 0.0
                    for r in range(7):
                        q += stages[r, i] * _P[r, j]
                    acc += q * power
                    power *= x
                out[next_sample, i] = y[i] + h * acc
            next_sample += 1
        t = t_new
        y[:] = y_new
        f[:] = stages[6]
    return FINISHED, evaluations, np.nan, -1


@parallel_jit
def dopri_batch(states0, waves, physical, hold, sample_times, rtol, atol, out, status,
                evaluations, failed_time, bad_coordinate):
    """Integrate B bodies by Dormand-Prince 5(4), each with its own adaptive step.

    Parameters
    ----------
    states0, waves, physical, hold
        As for :func:`rk4_batch` (the hold any time span).
    sample_times : ndarray, shape (T,)
        Increasing times from 0; the last is the end time.
    rtol, atol : float
    out : ndarray, shape (T, B, 2 (N+2))
    status, evaluations, failed_time, bad_coordinate : ndarray, shape (B,)
        :meth:`BatchOutcome.arrays`, written per body.
    """
    for body in numba.prange(states0.shape[0]):
        status[body], evaluations[body], failed_time[body], bad_coordinate[body] = _dopri_body(
            states0[body], waves[body], physical[body], hold, sample_times, rtol, atol,
            out[:, body])
