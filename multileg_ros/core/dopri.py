"""Dormand-Prince 5(4) for a batch of independent systems, each with its own step size.

The pair, error norm and step-size control are those of ``scipy.integrate.solve_ivp``'s
``RK45`` (and of MATLAB's ode45): 5th-order solution, 4th-order error estimate, the RMS norm
of ``error / (atol + rtol max(|y|, |y_new|))``, safety factor 0.9, growth between 0.2 and 10,
first step by Hairer's rule, and the quartic dense output of Shampine for the samples.  Each
system of the batch accepts or rejects its own steps; one right-hand-side call evaluates all
of them, which is what makes a batch cheaper than one run after the other.
"""

import numpy as np

__all__ = ['integrate']

_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = [
    np.array([]),
    np.array([1 / 5]),
    np.array([3 / 40, 9 / 40]),
    np.array([44 / 45, -56 / 15, 32 / 9]),
    np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
    np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]),
]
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


def _rms(values):
    return np.sqrt(np.mean(values * values, axis=-1))


def _initial_steps(rhs, y0, f0, t_end, rtol, atol):
    """Hairer's starting step for every system (as ``solve_ivp``)."""
    scale = atol + np.abs(y0) * rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
    h0 = np.minimum(h0, t_end)
    f1 = rhs(h0, y0 + h0[:, None] * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    largest = np.maximum(d1, d2)
    h1 = np.where(largest <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.maximum(largest, 1e-300)) ** (1.0 / 5.0))
    return np.minimum(np.minimum(100.0 * h0, h1), t_end)


def integrate(rhs, y0, sample_times, rtol=1e-3, atol=1e-6, progress=None):
    """Integrate ``dy/dt = rhs(t, y)`` for a batch of systems from t = 0.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y)`` with ``t`` of shape ``(B,)`` (each system's own time) and ``y`` of
        shape ``(B, n)``; returns ``(B, n)``.
    y0 : array_like, shape (B, n)
    sample_times : array_like, shape (T,)
        Increasing times from 0 to the end time, at which the solution is returned.
    rtol, atol : float
    progress : callable, optional
        ``progress(t)`` with the time every system has reached.

    Returns
    -------
    ndarray, shape (T, B, n)

    Raises
    ------
    RuntimeError
        When a step size falls below the resolution of the time axis, or the state becomes
        non-finite.
    """
    y = np.array(y0, dtype=float)
    n_systems = y.shape[0]
    sample_times = np.asarray(sample_times, dtype=float)
    t_end = float(sample_times[-1])
    out = np.empty((len(sample_times), n_systems, y.shape[1]))
    out[0] = y
    next_sample = np.ones(n_systems, dtype=int)
    t = np.zeros(n_systems)
    f = rhs(t, y)
    h = _initial_steps(rhs, y, f, t_end, rtol, atol)
    stages = np.empty((7, n_systems, y.shape[1]))
    flat_stages = stages.reshape(7, -1)
    rejected_before = np.zeros(n_systems, dtype=bool)
    while True:
        running = t < t_end
        if not running.any():
            break
        step = np.where(running, np.minimum(h, t_end - t), 0.0)
        min_step = 10.0 * np.abs(np.nextafter(t, np.inf) - t)
        if np.any(running & (step < min_step)):
            raise RuntimeError(f'step size too small near t = {t[running].min():.6g}')
        stages[0] = f
        column_step = step[:, None]
        for s in range(1, 6):
            increment = (_A[s] @ flat_stages[:s]).reshape(y.shape)
            stages[s] = rhs(t + _C[s] * step, y + column_step * increment)
        y_new = y + column_step * (_B @ flat_stages[:6]).reshape(y.shape)
        t_new = np.where(step == t_end - t, t_end, t + step)
        stages[6] = f_new = rhs(t_new, y_new)
        scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
        error = _rms(column_step * (_E @ flat_stages).reshape(y.shape) / scale)
        accepted = running & (error < 1.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            grow = np.where(error == 0.0, MAX_FACTOR,
                            np.minimum(MAX_FACTOR, SAFETY * error ** ERROR_EXPONENT))
            shrink = np.maximum(MIN_FACTOR, SAFETY * error ** ERROR_EXPONENT)
            grow = np.where(rejected_before, np.minimum(1.0, grow), grow)
            h = np.where(accepted, step * grow, np.where(running, step * shrink, h))
        if accepted.any():
            _write_samples(out, sample_times, next_sample, accepted, t, t_new, step, y, stages)
            if not np.all(np.isfinite(y_new[accepted])):
                raise RuntimeError(f'the state became non-finite near t = '
                                   f'{t_new[accepted].min():.6g}')
        rejected_before = running & ~accepted
        t = np.where(accepted, t_new, t)
        y = np.where(accepted[:, None], y_new, y)
        f = np.where(accepted[:, None], f_new, f)
        if progress is not None:
            progress(float(t.min()))
    return out


def _write_samples(out, sample_times, next_sample, accepted, t, t_new, step, y, stages):
    """Dense output at the sample times inside each accepted step ``(t, t_new]``."""
    bodies = np.flatnonzero(accepted)
    last = np.searchsorted(sample_times, t_new[bodies], side='right')
    counts = last - next_sample[bodies]
    if counts.sum() > 0:
        owner = np.repeat(bodies, counts)
        offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        sample = np.repeat(next_sample[bodies], counts) + offsets
        sigma = (sample_times[sample] - t[owner]) / step[owner]
        powers = sigma[:, None] ** np.arange(1, 5)
        # Q = K^T P for the owners' steps: (pairs, n, 4).
        q = np.einsum('kpn,kj->pnj', stages[:, owner], _P)
        out[sample, owner] = (y[owner] + step[owner, None]
                              * np.einsum('pnj,pj->pn', q, powers))
    next_sample[bodies] = last
