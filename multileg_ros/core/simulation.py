"""Initial states, integrators and the result of a run.

Two integrators: the adaptive Dormand-Prince 5(4) pair of ``scipy.integrate.solve_ivp``
(``method='RK45'``, the same pair as MATLAB's ode45 the paper used) and a fixed-step
classical Runge-Kutta stepper (:class:`RK4Stepper`) that a node advances one step at a time.
"""

from dataclasses import dataclass, field
import math

import numpy as np
from scipy.integrate import solve_ivp

from multileg_ros.core import model

__all__ = ['initial_state', 'rk4_step', 'RK4Stepper', 'simulate_batch', 'BatchResult',
           'SimulationResult', 'simulate', 'simulate_many', 'split_state',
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
    n_links = params.n_links
    joint_noise = perturbation * np.random.default_rng(seed).standard_normal(n_links - 1)
    theta = np.full(n_links, float(initial_angle))
    theta[1:] -= np.cumsum(joint_noise)
    state = np.zeros(2 * (n_links + 2))
    state[2:n_links + 2] = theta
    return state


def split_state(state, params):
    """``(q, qd)`` views of a state array of shape ``(..., 2 (N+2))``."""
    n_coordinates = params.n_links + 2
    return state[..., :n_coordinates], state[..., n_coordinates:]


def rk4_step(params, state, step, f_start, f_mid, f_end):
    """One classical Runge-Kutta step with the forces at the start, middle and end.

    ``step`` is a float, or an array ``(B, 1)`` giving each body of a batch its own step.
    """
    k1 = model.state_derivative(state, f_start, params)
    k2 = model.state_derivative(state + 0.5 * step * k1, f_mid, params)
    k3 = model.state_derivative(state + 0.5 * step * k2, f_mid, params)
    k4 = model.state_derivative(state + step * k3, f_end, params)
    return state + (step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


class RK4Stepper:
    """Classical fourth-order Runge-Kutta with the leg forces held over each step.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    step : float
        Time step (> 0).

    Notes
    -----
    Holding the forces over a step is the zero-order hold of a sampled command, which is
    what a simulator driven by messages sees.  Works on batches: ``state`` may be
    ``(..., 2 (N+2))`` with ``forces`` ``(..., N)``.
    """

    def __init__(self, params, step):
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f'step must be positive and finite, got {step}')
        self.params = params
        self.step_size = float(step)
        self._buffers = None

    def step(self, state, forces):
        """Advance ``state`` by one step under constant ``forces``; returns the new state."""
        return rk4_step(self.params, state, self.step_size, forces, forces, forces)

    def step_into(self, state, forces, out):
        """:meth:`step` writing into ``out``, with the stage arrays kept between calls."""
        if self._buffers is None or self._buffers[0].shape != state.shape:
            self._buffers = tuple(np.empty_like(state) for _ in range(5))
        k1, k2, k3, k4, stage = self._buffers
        h = self.step_size
        derivative = model.state_derivative
        derivative(state, forces, self.params, out=k1)
        np.multiply(k1, 0.5 * h, out=stage)
        stage += state
        derivative(stage, forces, self.params, out=k2)
        np.multiply(k2, 0.5 * h, out=stage)
        stage += state
        derivative(stage, forces, self.params, out=k3)
        np.multiply(k3, h, out=stage)
        stage += state
        derivative(stage, forces, self.params, out=k4)
        np.add(k2, k3, out=out)
        out *= 2.0
        out += k1
        out += k4
        out *= h / 6.0
        out += state
        return out


@dataclass
class SimulationResult:
    """The sampled trajectory of one run.

    Attributes
    ----------
    time : ndarray, shape (T,)
    q, qd : ndarray, shape (T, N+2)
    forces : ndarray, shape (T, N)
        Leg forces applied at each sample.
    params : multileg_ros.core.model.ChainParameters
    gait_name : str
    settings : dict
        Integrator and initial-state settings of the run.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    forces: np.ndarray
    params: model.ChainParameters
    gait_name: str = 'custom'
    settings: dict = field(default_factory=dict)

    @property
    def joint_angles(self):
        """Joint angles, shape (T, N-1) [rad]."""
        return model.joint_angles(self.q)

    @property
    def head_position(self):
        """Head point, shape (T, 2)."""
        return self.q[:, :2]

    @property
    def head_speed(self):
        """Head speed, shape (T,)."""
        return model.head_speed(self.qd)

    @property
    def forcing_power(self):
        """Power delivered by the leg forces, shape (T,)."""
        return model.power_balance(self.q, self.qd, self.forces, self.params)['forcing']

    def plot(self, axes=None):
        """Plot the joint angles phi_1, phi_mid, phi_{N-1} (imports matplotlib lazily)."""
        from multileg_ros.core import plotting
        return plotting.plot_joint_angles(self, axes=axes)


def _require_positive(**values):
    """Raise ``ValueError`` naming the first value that is not positive and finite."""
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{name} must be positive and finite, got {value}')


def _sample_times(t_end, output_interval):
    n_samples = int(math.floor(t_end / output_interval + 1e-9)) + 1
    return np.arange(n_samples) * output_interval


def simulate(params, gait, t_end, method='RK45', rtol=1e-3, atol=1e-6, step=0.01,
             output_interval=0.05, initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0,
             seed=0, hold_interval=None, state0=None, progress=None):
    """Integrate one body from its initial state to ``t_end``.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    gait : multileg_ros.core.gaits.WaveGait
        Any object with ``forces(time, n_links)``.
    t_end : float
        End time (> 0).
    method : {'RK45', 'rk4'}
        ``RK45``: adaptive Dormand-Prince (ode45) with ``rtol``/``atol``; ``rk4``: fixed
        ``step``.
    output_interval : float
        Spacing of the returned samples; for ``rk4`` a multiple of ``step``.
    hold_interval : float, optional
        Sample the forces every ``hold_interval`` and hold them (zero-order hold), as a
        simulator fed by messages at that period does.  For ``rk4`` a multiple of ``step``.
        ``None``: the forces follow the gait continuously.
    state0 : array_like, optional
        Start from this state instead of the paper's initial state.
    progress : callable, optional
        Called as ``progress(t)`` now and then while integrating.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For bad settings.
    RuntimeError
        When the integrator fails or the state becomes non-finite.
    """
    _require_positive(t_end=t_end, output_interval=output_interval)
    n_links = params.n_links
    if state0 is None:
        state0 = initial_state(params, initial_angle, perturbation, seed)
    state0 = np.asarray(state0, dtype=float)
    if state0.shape != (2 * (n_links + 2),):
        raise ValueError(f'state0 must have {2 * (n_links + 2)} entries, got {state0.shape}')
    if hold_interval is not None and not (hold_interval > 0.0):
        raise ValueError(f'hold_interval must be positive, got {hold_interval}')
    time = _sample_times(t_end, output_interval)

    def forces_at(t):
        if hold_interval is not None:
            t = np.floor(np.asarray(t) / hold_interval + 1e-9) * hold_interval
        return gait.forces(t, n_links)

    settings = {'method': method, 'initial_angle': initial_angle,
                'perturbation': perturbation, 'seed': seed, 'hold_interval': hold_interval}
    if method == 'RK45':
        _require_positive(rtol=rtol, atol=atol)
        settings.update(rtol=rtol, atol=atol)
        states = _integrate_adaptive(params, forces_at, state0, time, rtol, atol, progress)
    elif method == 'rk4':
        settings.update(step=step)
        states = _integrate_fixed(params, gait, forces_at, state0, time, step, hold_interval,
                                  progress)
    else:
        raise ValueError(f"unknown method {method!r}; choose 'RK45' or 'rk4'")
    q, qd = split_state(states, params)
    return SimulationResult(time, q, qd, forces_at(time), params,
                            getattr(gait, 'name', 'custom'), settings)


def _integrate_adaptive(params, forces_at, state0, time, rtol, atol, progress):
    report = _ProgressReporter(progress, time[-1])

    def rhs(t, state):
        report(t)
        return model.state_derivative(state, forces_at(t), params)

    solution = solve_ivp(rhs, (0.0, time[-1]), state0, method='RK45', t_eval=time,
                         rtol=rtol, atol=atol)
    if not solution.success:
        raise RuntimeError(f'integration failed at t = {solution.t[-1]:.6g}: '
                           f'{solution.message}')
    states = solution.y.T
    if not np.all(np.isfinite(states)):
        raise RuntimeError('the state became non-finite')
    report(time[-1], force=True)
    return states


def _integrate_fixed(params, gait, forces_at, state0, time, step, hold_interval, progress):
    stepper = RK4Stepper(params, step)
    steps_per_sample = (time[1] - time[0]) / step if len(time) > 1 else 1.0
    if abs(steps_per_sample - round(steps_per_sample)) > 1e-9:
        raise ValueError(f'output_interval must be a multiple of step {step}')
    steps_per_sample = int(round(steps_per_sample))
    if hold_interval is not None:
        steps_per_hold = hold_interval / step
        if abs(steps_per_hold - round(steps_per_hold)) > 1e-9 or round(steps_per_hold) < 1:
            raise ValueError(f'for rk4, hold_interval must be a multiple of step {step}')
    report = _ProgressReporter(progress, time[-1])
    n_links = params.n_links
    states = np.empty((len(time), state0.size))
    states[0] = state = state0
    t = 0.0
    step_index = 0
    for sample in range(1, len(time)):
        for _ in range(steps_per_sample):
            t = step_index * step
            if hold_interval is not None:
                state = stepper.step(state, forces_at(t))
            else:
                state = _rk4_continuous(stepper, state, t, gait, n_links)
            step_index += 1
        if not np.all(np.isfinite(state)):
            raise RuntimeError(f'the state became non-finite near t = {t:.6g}')
        states[sample] = state
        report(time[sample])
    return states


def _rk4_continuous(stepper, state, t, gait, n_links):
    """One RK4 step with the forces evaluated at the stage times."""
    h = stepper.step_size
    return rk4_step(stepper.params, state, h,
                    *gait.forces(np.array([t, t + 0.5 * h, t + h]), n_links))


class _ProgressReporter:
    """Calls ``progress(t)`` at most every 1 % of the run."""

    def __init__(self, progress, t_end):
        self.progress = progress
        self.interval = 0.01 * t_end
        self.next_report = 0.0

    def __call__(self, t, force=False):
        if self.progress is not None and (force or t >= self.next_report):
            self.next_report = t + self.interval
            self.progress(t)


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


def simulate_batch(params, gaits, t_end, step=0.01, output_interval=0.05, states0=None,
                   initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0, seeds=None):
    """Integrate B bodies of the same build under B gaits in one vectorised RK4 run.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
        Shared by all bodies.
    gaits : sequence of multileg_ros.core.gaits.WaveGait
        One per body; forces follow each gait continuously (evaluated at the RK4 stages).
    t_end, step, output_interval : float
        As in :func:`simulate` with ``method='rk4'``.
    states0 : array_like, shape (B, 2 (N+2)), optional
        Initial states; default the paper's, perturbed with ``seeds[b]`` (default ``b``).

    Returns
    -------
    BatchResult
    """
    from multileg_ros.core.gaits import wave_fields, wave_forces
    n_bodies = len(gaits)
    n_links = params.n_links
    if states0 is None:
        seeds = range(n_bodies) if seeds is None else seeds
        states0 = np.stack([initial_state(params, initial_angle, perturbation, seed)
                            for seed in seeds])
    states = np.array(states0, dtype=float)
    if states.shape != (n_bodies, 2 * (n_links + 2)):
        raise ValueError(f'states0 must have shape {(n_bodies, 2 * (n_links + 2))}')
    time = _sample_times(t_end, output_interval)
    steps_per_sample = output_interval / step
    if abs(steps_per_sample - round(steps_per_sample)) > 1e-9:
        raise ValueError(f'output_interval must be a multiple of step {step}')
    steps_per_sample = int(round(steps_per_sample))
    stepper = RK4Stepper(params, step)
    fields = wave_fields(gaits)

    def forces_at(t):
        return wave_forces(*fields, t, n_links)

    phi = np.empty((len(time), n_bodies, n_links - 1))
    speed = np.empty((len(time), n_bodies))
    power = np.empty((len(time), n_bodies))

    def record(sample, state, t):
        q, qd = split_state(state, params)
        phi[sample] = model.joint_angles(q)
        speed[sample] = model.head_speed(qd)
        power[sample] = model.power_balance(q, qd, forces_at(t), params)['forcing']

    record(0, states, 0.0)
    h = stepper.step_size
    step_index = 0
    for sample in range(1, len(time)):
        for _ in range(steps_per_sample):
            t = step_index * h
            states = rk4_step(params, states, h, forces_at(t), forces_at(t + 0.5 * h),
                              forces_at(t + h))
            step_index += 1
        if not np.all(np.isfinite(states)):
            raise RuntimeError(f'a state became non-finite near t = {step_index * h:.6g}')
        record(sample, states, time[sample])
    return BatchResult(time, phi, speed, power, states)


def simulate_many(params, gaits, t_end, rtol=1e-3, atol=1e-6, output_interval=0.05,
                  initial_angle=PAPER_INITIAL_ANGLE, perturbation=0.0, seed=0, progress=None):
    """Several gaits on bodies of the same build, integrated together by Dormand-Prince 5(4).

    Every body keeps its own adaptive step, so each run is what :func:`simulate` with
    ``method='RK45'`` computes, up to the integrator's tolerance; one right-hand-side call
    serves all of them.

    Returns
    -------
    list of SimulationResult
        One per gait, in order.
    """
    from multileg_ros.core import dopri
    from multileg_ros.core.gaits import wave_fields, wave_forces
    _require_positive(rtol=rtol, atol=atol, t_end=t_end, output_interval=output_interval)
    n_links = params.n_links
    fields = wave_fields(gaits)
    state0 = initial_state(params, initial_angle, perturbation, seed)
    states0 = np.tile(state0, (len(gaits), 1))
    time = _sample_times(t_end, output_interval)

    def rhs(t, y):
        return model.state_derivative(y, wave_forces(*fields, t, n_links), params)

    report = _ProgressReporter(progress, time[-1])
    states = dopri.integrate(rhs, states0, time, rtol, atol, report)
    report(time[-1], force=True)
    settings = {'method': 'RK45', 'rtol': rtol, 'atol': atol, 'initial_angle': initial_angle,
                'perturbation': perturbation, 'seed': seed, 'hold_interval': None}
    results = []
    for b, gait in enumerate(gaits):
        q, qd = split_state(states[:, b], params)
        results.append(SimulationResult(time, q, qd, gait.forces(time, n_links), params,
                                        getattr(gait, 'name', 'custom'), dict(settings)))
    return results
