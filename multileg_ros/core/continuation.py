"""The saturated undulation across the stability boundary.

:func:`continuation` runs each point from the saturated state of its neighbour, swept up and
then down, and judges the kind of bifurcation (supercritical or subcritical).
"""

from dataclasses import dataclass

import numpy as np

from multileg_ros.core import model, offline
from multileg_ros.core.critical import (check_fixed, critical_root, leading_floquet,
                                        require_continuous)
from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.states import initial_state, perturb_joint_angles
from multileg_ros.core.study_parameters import canonical, study_point

__all__ = ['Branch', 'continuation']

SETTLED_TOLERANCE = 0.02


@dataclass
class Branch:
    """The saturated undulation along one parameter (:func:`continuation`)."""

    parameter: str
    values: list
    amplitude_up: list
    speed_up: list
    amplitude_down: list
    speed_down: list
    exponents: list
    settled_up: list = None
    settled_down: list = None
    critical_value: float = None
    verdict: str = ''
    bifurcation: str = None  # 'supercritical' or 'subcritical', where there is a boundary
    fitted_exponent: float = None
    hysteresis_width: float = None
    onset_from_branch: float = None


def _run_point(gait_name, values, state, feet, t_settle, t_measure, step, output_interval):
    body, gait = study_point(gait_name, values)
    result = offline.run(body, gait, t_settle + t_measure, method='rk4', step=step,
                         output_interval=output_interval, state0=state,
                         feet0=feet).raise_for_failure()
    late = result.time >= t_settle - 1e-9
    q, qd = result.q[late], result.qd[late]
    envelope = np.max(np.abs(model.joint_angles(q)), axis=1)
    speed = model.head_speed(qd)
    end, end_feet = result.final_state, result.final_feet
    # The next point starts at the origin (the walk is translation-invariant), its legs on
    # the feet they stand on.
    if end_feet is not None:
        end_feet -= end[:2]
    end[:2] = 0.0
    # Settled: the same amplitude in both halves of the window (or a straight walk).
    first, second = (float(np.max(half)) for half in np.array_split(envelope, 2))
    settled = abs(second - first) <= SETTLED_TOLERANCE * max(first, second) or second < 1e-6
    return float(np.max(envelope)), float(np.mean(speed)), end, end_feet, settled


def continuation(gait_name, axis, fixed=None, t_settle=DEFAULTS.continuation_settle,
                 t_measure=DEFAULTS.continuation_measure, step=DEFAULTS.step,
                 output_interval=DEFAULTS.study_output_interval,
                 perturbation=DEFAULTS.continuation_perturbation, seed=0,
                 steps=DEFAULTS.floquet_steps, kick=1e-6):
    """The late amplitude and head speed along ``axis``, swept up and then down.

    Parameters
    ----------
    axis : (str, list of float)
        The parameter and its values, in the order of the up pass.
    t_settle, t_measure : float
        Time each point runs before and while it is measured.  Each point starts from the
        final state of the point before it (the first from a perturbed straight walk),
        kicked by seeded noise of ``kick`` [rad] on the joint angles; on the ``stance_legs``
        ground its legs stand on the feet they stood on.

    Returns
    -------
    Branch
        With the boundary (:func:`~multileg_ros.core.critical.critical_root`, when the
        exponent changes sign in the range) and the verdict: ``subcritical`` where the two
        passes differ (hysteresis), else ``supercritical`` with the exponent of amplitude
        against the distance from the boundary (1/2 expected) and the onset extrapolated
        from the branch itself.
    """
    name, values = axis
    name = require_continuous(canonical(name))
    fixed = check_fixed(name, fixed)
    values = [float(v) for v in values]
    points = [{**fixed, name: v} for v in values]
    body, _ = study_point(gait_name, points[0])
    state = initial_state(body, perturbation=perturbation, seed=seed)
    rng = np.random.default_rng(seed)
    feet = None
    passes = {}
    for label, order in (('up', range(len(values))), ('down', reversed(range(len(values))))):
        amplitude, speed, settled = ([None] * len(values) for _ in range(3))
        for i in order:
            # A straight body stays exactly straight: the kick seeds an unstable walk.
            amplitude[i], speed[i], state, feet, settled[i] = _run_point(
                gait_name, points[i], perturb_joint_angles(state, body, kick, rng), feet,
                t_settle, t_measure, step, output_interval)
        passes[label] = (amplitude, speed, settled)
    exponents = [e for e, _, _ in leading_floquet(points, gait_name, steps)]
    branch = Branch(name, values, *passes['up'][:2], *passes['down'][:2], exponents,
                    passes['up'][2], passes['down'][2])
    _judge(branch, gait_name, fixed, steps)
    return branch


def _judge(branch, gait_name, fixed, steps):
    values = np.array(branch.values)
    exponents = np.array(branch.exponents)
    up, down = np.array(branch.amplitude_up), np.array(branch.amplitude_down)
    if np.all(exponents > 0) or np.all(exponents < 0):
        branch.verdict = ('no boundary in the range (the straight walk is '
                          f'{"unstable" if exponents[0] > 0 else "stable"} throughout)')
        return
    branch.critical_value = critical_root(gait_name, branch.parameter,
                                          (values.min(), values.max()), fixed, steps)
    largest = max(up.max(), down.max())
    settled = np.array(branch.settled_up) & np.array(branch.settled_down)
    # Hysteresis: two settled states at one value, not a pass still on its way.
    differ = settled & (np.abs(up - down) > max(0.05 * largest, 1e-3))
    unsettled = f'; not settled at {np.count_nonzero(~settled)} point(s) near the boundary ' \
        '(critical slowing down: give a longer --t-settle)' if not settled.all() else ''
    if differ.any():
        branch.bifurcation = 'subcritical'
        branch.verdict = branch.bifurcation + unsettled
        span = values[differ]
        branch.hysteresis_width = float(span.max() - span.min() + _spacing(values))
        return
    branch.bifurcation = 'supercritical'
    branch.verdict = branch.bifurcation + unsettled
    unstable = exponents > 0
    distance = np.abs(values - branch.critical_value)
    mean = 0.5 * (up + down)
    near = unstable & settled & (mean > 1e-3 * largest)
    order = np.argsort(np.where(near, distance, np.inf))[:min(6, int(near.sum()))]
    if len(order) >= 3:
        branch.fitted_exponent = float(np.polyfit(np.log(distance[order]), np.log(mean[order]),
                                                  1)[0])
        # Amplitude^2 grows linearly from the onset: its zero is where the branch starts.
        slope, intercept = np.polyfit(values[order[:3]], mean[order[:3]] ** 2, 1)
        branch.onset_from_branch = float(-intercept / slope)


def _spacing(values):
    return float(np.min(np.diff(np.sort(values)))) if len(values) > 1 else 0.0
