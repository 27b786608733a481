"""Where the straight walk breaks and what kind of instability it is.

- :func:`critical_value`: the value of one parameter where the leading Floquet exponent of
  the straight walk crosses zero (Brent's method on the exponent), the critical multiplier
  and the bifurcation it implies, and the critical mode along the body;
  :func:`critical_values`: every such value a scan finds;
- :func:`trace_boundary`: the neutral curve of a two-parameter map, one root per column and
  sign change, all refined together (batched regula falsi, Illinois variant).

For the constant force the straight walk is an equilibrium of the shape dynamics: its type
and mode come from the eigenvalues of the linearised steady walk (their frequency is the true
one; a multiplier over the gait's nominal period only gives it modulo ``2 pi / T``).  On the
``stance_legs`` ground the legs stand and swing with the wave's period under the constant force
too, and its type comes from the multiplier, as for a wave.
"""

from dataclasses import asdict, dataclass, field
import math

import numpy as np
from scipy.optimize import brentq

from multileg_ros.core import floquet, model, offline
from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.floquet import leading_floquet
from multileg_ros.core.study_parameters import (canonical, default_value, require_continuous,
                                                study_point)

__all__ = ['CriticalMode', 'CriticalResult', 'leading_floquet', 'require_continuous',
           'critical_value', 'critical_values', 'critical_root', 'default_scan', 'Scan',
           'sign_changes', 'trace_boundary', 'check_fixed']

ROOT_RTOL = 1e-9
ANGLE_TOLERANCE = 1e-3
# The scan of critical_values: phase_lag values at most 0.02 rad apart; other parameters
# log-spaced over start / 16 ... start * 16, neighbours at most 2 % apart (the grid's exponents
# at DEFAULTS.scan_steps, the roots refined at DEFAULTS.floquet_steps).
PHASE_LAG_SCAN_STEP = 0.02
SCAN_SPAN = 16.0
SCAN_RATIO = 1.02


@dataclass
class CriticalMode:
    """The critical mode as joint angles along the body.

    Attributes
    ----------
    amplitude : list of float
        ``|phi_j|`` of joints 1 ... N-1, the largest 1.
    phase : list of float
        ``arg phi_j`` [rad] relative to joint 1, unwrapped along the body.
    direction : str
        ``head-to-tail``, ``tail-to-head`` or ``standing``.
    wavelength_links : float or None
        ``2 pi / |mean phase step per joint|`` (None for a standing mode).
    """

    amplitude: list
    phase: list
    direction: str
    wavelength_links: float = None


@dataclass
class CriticalResult:
    """Result of :func:`critical_value`: the root, its multiplier, type and mode, the
    bracket it was refined in, and ``stable_above``, whether the straight walk is stable just
    above the root (one end of a stable window or the other)."""

    gait: str
    parameter: str
    critical_value: float
    type: str
    multiplier_abs: float
    multiplier_angle: float
    mode: CriticalMode
    bracket: tuple
    exponents_at_bracket: tuple
    fixed: dict = field(default_factory=dict)
    frequency: float = None
    stable_above: bool = None

    def as_dict(self):
        return asdict(self)


def observed_mode(body, gait, vector, standing=False, periods=12, samples_per_period=60,
                  size=1e-7):
    """The critical mode as the body performs it, and its frequency [cycles/time].

    A multiplier gives the mode's frequency only modulo the forcing's, so the direction of
    travel is read off the motion: the periodic walk is displaced by ``size`` along the mode,
    run for ``periods`` periods, and each joint's complex amplitude taken at the dominant
    frequency of the joint angles.

    Returns
    -------
    (CriticalMode, float)
    """
    step = gait.period / (10 * samples_per_period)
    state0 = floquet.periodic_map_states(body, [gait], 10 * samples_per_period)[0]
    direction = np.real(vector) if np.linalg.norm(np.real(vector)) > 1e-3 else np.imag(vector)
    start, feet = floquet.split_map_state(state0 + size * direction / np.max(np.abs(direction)),
                                          body)
    result = offline.run(body, gait, periods * gait.period, method='rk4', step=step,
                         output_interval=10 * step, state0=start,
                         feet0=feet).raise_for_failure()
    time = result.time
    phi = model.joint_angles(result.q) / size
    spectrum = np.fft.rfft(phi - phi.mean(axis=0), axis=0)
    peak = 1 + int(np.argmax(np.sum(np.abs(spectrum[1:]) ** 2, axis=1)))
    frequency = peak / (time[-1] + time[1])
    # The positive-frequency bin of A cos(2 pi f t + psi) is proportional to A exp(i psi).
    return joint_mode(spectrum[peak], standing), float(frequency)


def joint_mode(phi, standing):
    """A :class:`CriticalMode` from the complex amplitudes ``phi`` of the joint angles,
    ``phi_j(t) ~ |phi_j| cos(omega t + arg phi_j)`` with ``omega > 0``."""
    phi = np.asarray(phi)
    amplitude = np.abs(phi) / np.max(np.abs(phi))
    reference = phi[0] if abs(phi[0]) > 1e-9 * np.max(np.abs(phi)) else phi[np.argmax(amplitude)]
    phase = np.unwrap(np.angle(phi * np.conj(reference)))
    if standing or len(phi) < 2:
        return CriticalMode(amplitude.tolist(), phase.tolist(), 'standing')
    # A crest runs towards the joints that lag: phase falling along the body, head to tail.
    weights = amplitude[:-1] * amplitude[1:]
    step = float(np.sum(weights * np.diff(phase)) / np.sum(weights))
    if abs(step) < 1e-6:
        return CriticalMode(amplitude.tolist(), phase.tolist(), 'standing')
    direction = 'head-to-tail' if step < 0 else 'tail-to-head'
    return CriticalMode(amplitude.tolist(), phase.tolist(), direction, 2.0 * math.pi / abs(step))


def _floquet_function(gait_name, name, fixed, steps):
    """``floquet(value)``: :func:`leading_floquet` at one value of ``name``, remembered."""
    cache = {}

    def at(value):
        if value not in cache:
            cache[value] = leading_floquet([{**fixed, name: value}], gait_name, steps)[0]
        return cache[value]
    return at


@dataclass(frozen=True)
class Scan:
    """The values at which :func:`critical_values` looks for sign changes of the exponent.

    Attributes
    ----------
    values : numpy.ndarray
        Increasing values of the parameter.
    resolution : str
        What the grid guarantees to find, in words (printed by ``multileg critical``).
    """

    values: np.ndarray
    resolution: str


def default_scan(name, start):
    """The scan of ``name`` when no bracket is given.

    ``phase_lag``: -pi ... pi, neighbours at most ``PHASE_LAG_SCAN_STEP`` rad apart, so
    that every stable or unstable window at least that wide holds a grid value and both of its
    ends are bracketed.  Any other parameter: ``start / SCAN_SPAN ... start * SCAN_SPAN``,
    log-spaced with neighbours at most ``SCAN_RATIO`` apart, so every window wider than
    2 % of its upper end (and so every window wider than 2 % of the range) is found.

    Raises
    ------
    ValueError
        For a parameter whose default is not positive (a log scan needs a positive start).
    """
    if name == 'phase_lag':
        count = math.ceil(2.0 * math.pi / PHASE_LAG_SCAN_STEP) + 1
        return Scan(np.linspace(-math.pi, math.pi, count),
                    f'-pi ... pi in {count} values, {2.0 * math.pi / (count - 1):.4f} rad apart')
    if not start > 0.0:
        raise ValueError(f'give --bracket for {name} (its default {start:g} is not positive)')
    low, high = start / SCAN_SPAN, start * SCAN_SPAN
    count = math.ceil(math.log(high / low) / math.log(SCAN_RATIO)) + 1
    return Scan(np.geomspace(low, high, count),
                f'{low:.4g} ... {high:.4g} in {count} log-spaced values, each at most '
                f'{100.0 * (SCAN_RATIO - 1.0):.0f} % above the one before')


def sign_changes(values, exponents):
    """Brackets ``(low, high)`` of neighbouring values between which the exponent changes
    sign (a zero counts as a change on its side)."""
    signs = np.sign(exponents)
    return [(float(values[i]), float(values[i + 1])) for i in range(len(values) - 1)
            if signs[i] * signs[i + 1] <= 0.0 and signs[i + 1] != 0.0]


def check_fixed(name, fixed):
    fixed = dict(fixed or {})
    if name in fixed:
        raise ValueError(f'{name} is the parameter searched; it cannot be set too')
    return fixed


def critical_values(gait_name, name, fixed=None, steps=DEFAULTS.floquet_steps, scan=None,
                    scan_steps=DEFAULTS.scan_steps):
    """Every value of ``name`` where the leading exponent crosses zero, found by a scan.

    Parameters
    ----------
    gait_name, name, fixed, steps
        As for :func:`critical_value`.
    scan : Scan, optional
        Where to look (default: :func:`default_scan`).
    scan_steps : int
        RK4 steps per forcing period on the scan's grid (it only brackets the roots; each
        root is then refined at ``steps``).

    Returns
    -------
    (list of CriticalResult, Scan)
        The roots in increasing order, each with its own type and mode; a sign change of the
        grid that the exponent at ``steps`` does not confirm is dropped.

    Raises
    ------
    ValueError
        For a bad parameter or value, or when the scan finds no crossing (with the range).
    """
    name = require_continuous(canonical(name))
    fixed = check_fixed(name, fixed)
    study_point(gait_name, fixed)
    if scan is None:
        scan = default_scan(name, default_value(gait_name, name))
    grid = [{**fixed, name: float(value)} for value in scan.values]
    # At the scan's coarser step a stiff end of the range may blow up: NaN, no bracket there.
    floquet_grid = leading_floquet(grid, gait_name, scan_steps, non_finite='nan')
    exponents = [exponent for exponent, _, _ in floquet_grid]
    brackets = sign_changes(scan.values, exponents)
    if not brackets:
        lowest, highest = np.nanmin(exponents), np.nanmax(exponents)
        raise ValueError(f'no crossing of the leading exponent for {name} in the scan of '
                         f'{scan.resolution}: it lies between {lowest:+.4g} and {highest:+.4g}'
                         + (', unstable throughout' if lowest > 0 else
                            ', stable throughout' if highest < 0 else '')
                         + '; give --bracket where you expect one')
    unresolved = int(np.sum(~np.isfinite(exponents)))
    if unresolved:
        scan = Scan(scan.values, f'{scan.resolution} ({unresolved} too stiff for '
                                 f'{scan_steps} steps per period, skipped)')
    floquet_at = _floquet_function(gait_name, name, fixed, steps)
    results = []
    for low, high in brackets:
        confirmed = _confirm_bracket(floquet_at, scan.values, low, high)
        if confirmed is not None:
            results.append(_critical_result(gait_name, name, fixed, floquet_at, *confirmed))
    if not results:
        raise ValueError(f'the scan of {name} over {scan.resolution} saw crossings at '
                         f'{", ".join(f"{low:.4g}" for low, _ in brackets)} that the '
                         f'refinement at {steps} steps per period does not confirm')
    return results, scan


def nearest_to_paper(results):
    """Of the roots of :func:`critical_values`, the one nearest the paper's value."""
    start = default_value(results[0].gait, results[0].parameter)
    return min(results, key=lambda result: abs(result.critical_value - start))


def _confirm_bracket(floquet_at, values, low, high):
    """The scan's bracket, widened by up to three grid steps on each side until the exponent
    at the refinement's resolution changes sign in it too (a root within round-off of a grid
    value may sit on either side of it at the two resolutions), or ``None`` when it does not:
    a crossing that only the coarser grid sees."""
    index = int(np.searchsorted(values, low))
    for widen in range(4):
        a = float(values[max(index - widen, 0)])
        b = float(values[min(index + 1 + widen, len(values) - 1)])
        if floquet_at(a)[0] * floquet_at(b)[0] <= 0.0:
            return a, b
    return None


def critical_value(gait_name, name, bracket=None, fixed=None, steps=DEFAULTS.floquet_steps):
    """The value of ``name`` at which the straight walk under ``gait_name`` turns unstable.

    Parameters
    ----------
    gait_name : {'constant', 'direct', 'retrograde'}
    name : str
        A study parameter other than ``n_links`` (or an alias).
    bracket : (float, float), optional
        Where to look, in either order; the exponent must change sign between its ends.
        Default: the root of :func:`critical_values` nearest the paper's value.
    fixed : dict, optional
        Values of the other parameters (defaults: the paper's).
    steps : int
        RK4 steps per forcing period of the Floquet analysis.

    Returns
    -------
    CriticalResult
        The root to a relative accuracy well below 1e-6.

    Raises
    ------
    ValueError
        For a bad parameter, bracket or value, or no crossing (with the exponents seen).
    """
    if bracket is None:
        return nearest_to_paper(critical_values(gait_name, name, fixed, steps)[0])
    return _critical_result(gait_name, *_checked_bracket(gait_name, name, bracket, fixed, steps))


def critical_root(gait_name, name, bracket, fixed=None, steps=DEFAULTS.floquet_steps):
    """The root alone of :func:`critical_value` with a bracket (no type, no mode)."""
    _, _, floquet_at, low, high = _checked_bracket(gait_name, name, bracket, fixed, steps)
    return float(_refine_root(floquet_at, low, high))


def _checked_bracket(gait_name, name, bracket, fixed, steps):
    """``(name, fixed, floquet_at, low, high)`` of a bracket in which the exponent changes
    sign, or a ValueError that says why not."""
    name = require_continuous(canonical(name))
    fixed = check_fixed(name, fixed)
    study_point(gait_name, fixed)
    floquet_at = _floquet_function(gait_name, name, fixed, steps)
    low, high = sorted(float(v) for v in bracket)
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f'--bracket {low:g},{high:g}: need two different finite values')
    for value in (low, high):
        study_point(gait_name, {**fixed, name: value})
    f_low, f_high = floquet_at(low)[0], floquet_at(high)[0]
    if f_low * f_high > 0.0:
        raise ValueError(f'no crossing of the leading exponent for {name} in [{low:g}, '
                         f'{high:g}]: {f_low:+.4g} at {low:g}, {f_high:+.4g} at {high:g}')
    return name, fixed, floquet_at, low, high


def _refine_root(floquet_at, low, high):
    return brentq(lambda value: floquet_at(value)[0], low, high, xtol=1e-14, rtol=ROOT_RTOL)


def _critical_result(gait_name, name, fixed, floquet_at, low, high):
    """Refine the root of the exponent in ``[low, high]`` and classify it."""
    def exponent(value):
        return floquet_at(value)[0]
    root = _refine_root(floquet_at, low, high)
    body, gait = study_point(gait_name, {**fixed, name: root})
    _, multiplier, vector = floquet_at(root)
    angle = float(abs(np.angle(multiplier)))
    if gait_name == 'constant' and not body.has_legs:
        jacobian, state = floquet.steady_walk_jacobian(body, gait.forces(0.0, body.n_links))
        eigenvalue, _ = floquet.leading_mode(jacobian, state, body, np.real)
        oscillating = abs(eigenvalue.imag) > 1e-6
        kind = ('Hopf bifurcation (flutter: a complex pair of eigenvalues crosses)'
                if oscillating else 'divergence (a real eigenvalue crosses zero)')
    elif angle < ANGLE_TOLERANCE:
        oscillating, kind = False, 'divergence (multiplier +1)'
    elif math.pi - angle < ANGLE_TOLERANCE:
        oscillating, kind = False, 'period doubling (multiplier -1)'
    else:
        oscillating = True
        kind = ('Neimark-Sacker bifurcation (flutter: a complex pair of multipliers crosses '
                'the unit circle)')
    mode, frequency = observed_mode(body, gait, vector, standing=not oscillating)
    return CriticalResult(gait_name, name, float(root), kind, float(abs(multiplier)), angle,
                          mode, (low, high), (exponent(low), exponent(high)), fixed, frequency,
                          stable_above=bool(exponent(high) < 0.0))


@dataclass
class _Bracket:
    """One root of a column of :func:`trace_boundary` while it is refined: the end kept and
    the latest guess, with the exponents there."""

    x: float
    kept: float
    latest: float
    f_kept: float
    f_latest: float


def trace_boundary(gait_name, x_name, y_name, rows, fixed=None, steps=DEFAULTS.floquet_steps,
                   rtol=1e-6, max_iterations=60):
    """The neutral curve of a map: for each x, every y where the exponent changes sign.

    Parameters
    ----------
    rows : list of dict
        Grid points with ``x_name``, ``y_name`` and ``leading_exponent``.

    Returns
    -------
    list of (x, y)
        Sorted by x, then y.
    """
    y_name = require_continuous(canonical(y_name))
    fixed = dict(fixed or {})
    brackets = []
    for x in sorted({row[x_name] for row in rows}):
        column = sorted((row[y_name], row['leading_exponent']) for row in rows
                        if row[x_name] == x)
        for (y_a, f_a), (y_b, f_b) in zip(column[:-1], column[1:]):
            if f_a == 0.0:
                brackets.append(_Bracket(x, y_a, y_a, f_a, f_a))
            elif f_a * f_b < 0.0:
                brackets.append(_Bracket(x, y_a, y_b, f_a, f_b))
    # Illinois: regula falsi that halves the value at the end it keeps.
    pending = [b for b in brackets if b.kept != b.latest]
    for _ in range(max_iterations):
        if not pending:
            break
        guesses = [b.latest - b.f_latest * (b.latest - b.kept) / (b.f_latest - b.f_kept)
                   for b in pending]
        values = leading_floquet([{**fixed, x_name: b.x, y_name: y}
                                  for b, y in zip(pending, guesses)], gait_name, steps)
        for bracket, y, (f_y, _, _) in zip(pending, guesses, values):
            if f_y * bracket.f_latest < 0.0:
                bracket.kept, bracket.f_kept = bracket.latest, bracket.f_latest
            else:
                bracket.f_kept *= 0.5
            bracket.latest, bracket.f_latest = y, f_y
            if f_y == 0.0:
                bracket.kept = bracket.latest = y
        pending = [b for b in pending
                   if abs(b.latest - b.kept) > rtol * max(abs(b.latest), 1e-12)]
    return sorted((b.x, 0.5 * (b.kept + b.latest)) for b in brackets)
