"""Stability of a closed loop's straight walk: Floquet multipliers of the held system.

The state of a closed loop at its command instants is the body's state and the controller's
internal state (an oscillator's phases, an integrator ...).  Over one forcing period the
loop maps it to the next period's: the monodromy of the held system is this map's Jacobian,
taken by central differences of the compiled closed loop
(:func:`multileg_ros.core.controllers.run_controller`'s, the forces held over each command
period), every perturbed loop run on its own thread.  The straight walk is found by letting
a straight body walk for a few periods: a straight body stays straight, and its speed and
the controller's state settle onto the periodic walk.  The plane's symmetries (x and y
translation, rotation) are taken out as in :mod:`multileg_ros.core.floquet`.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import math
import os

import numpy as np

from multileg_ros.core import controllers, floquet
from multileg_ros.core.controllers import steps_per_command
from multileg_ros.core.integrators import rk4_advance, RK4_STAGES
from multileg_ros.core.kernel import new_workspace

__all__ = ['ClosedLoopFloquet', 'closed_loop_floquet']


@dataclass
class ClosedLoopFloquet:
    """Floquet analysis of a closed loop's straight walk.

    Attributes
    ----------
    multipliers : ndarray, complex
        Of the shape dynamics and the controller's state (the symmetry directions removed),
        largest first.
    exponents : ndarray
        ``log|mu| / period`` [1/time], same order.
    leading_exponent : float
    neutral : ndarray, complex
        Multipliers on the symmetry subspace (1 for a controller that respects the plane's
        symmetries).
    period : float
    state : ndarray
        The loop's state (body, then controller) on the periodic walk, at a period's start.
    periodicity_error : float
        Largest change over one period of the velocities and the controller's state.
    """

    multipliers: np.ndarray
    exponents: np.ndarray
    leading_exponent: float
    neutral: np.ndarray
    period: float
    state: np.ndarray
    periodicity_error: float


def closed_loop_floquet(params, controller, period, step=0.01, settle_periods=20,
                        epsilon=1e-6, workers=None):
    """Floquet multipliers of the straight walk of ``controller`` driving the body.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    controller : multileg_ros.core.controllers.Controller
        With a compiled form (its internal state is then an array to perturb).
    period : float
        The loop's forcing period [s], a whole number of command periods (the wave's).
    step : float
        RK4 step; it must divide the command period.
    settle_periods : int
        Periods a straight body walks before the map is taken.
    epsilon : float
        Central-difference step.
    workers : int, optional
        Threads (default: the machine's cores).

    Raises
    ------
    ValueError
        Without a compiled form, or when ``period`` is no whole number of command periods.
    """
    if controller.compiled_command is None:
        raise ValueError(f'{controller.name} has no compiled form: its state cannot be '
                         'perturbed')
    per_command = steps_per_command(controller, step)
    commands = period / controller.command_period
    if abs(commands - round(commands)) > 1e-9 * commands:
        raise ValueError(f'period {period:g} is not a whole number of command periods of '
                         f'{controller.command_period:g}')
    commands = int(round(commands))
    straight = np.zeros(2 * params.n_coordinates)
    loop_state = np.concatenate((straight, controller.initial_internal()))
    for periods in range(settle_periods):
        loop_state = _period_map(params, controller, per_command, commands, periods * commands,
                                 loop_state)
    first = settle_periods * commands
    size = loop_state.size
    perturbed = [loop_state] + [loop_state + epsilon * unit for unit in np.eye(size)] + [
        loop_state - epsilon * unit for unit in np.eye(size)]
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        ends = list(pool.map(lambda start: _period_map(params, controller, per_command,
                                                       commands, first, start), perturbed))
    ends = np.array(ends)
    matrix = (ends[1:size + 1] - ends[size + 1:]).T / (2.0 * epsilon)
    n_state = 2 * params.n_coordinates
    generators = np.zeros((size, 3))
    generators[:n_state] = floquet.symmetry_generators(loop_state[:n_state], params)
    basis, _ = np.linalg.qr(np.concatenate((generators, np.eye(size)), axis=1))
    symmetric, complement = basis[:, :3], basis[:, 3:]
    neutral = np.linalg.eigvals(symmetric.T @ matrix @ symmetric)
    multipliers = np.linalg.eigvals(complement.T @ matrix @ complement)
    multipliers = multipliers[np.argsort(-np.abs(multipliers))]
    exponents = np.log(np.abs(multipliers)) / period
    n_coordinates = params.n_coordinates
    change = np.concatenate(((ends[0] - loop_state)[n_coordinates:n_state],
                             (ends[0] - loop_state)[n_state:]))
    return ClosedLoopFloquet(multipliers, exponents, float(exponents[0]), neutral, period,
                             loop_state, float(np.max(np.abs(change))) if change.size else 0.0)


def _period_map(params, controller, per_command, commands, first_command, loop_state):
    """The loop's state (body, controller) one period after ``loop_state``, which holds at
    command instant ``first_command``."""
    size = 2 * params.n_coordinates
    state, internal = loop_state[:size].copy(), loop_state[size:].copy()
    states = np.empty((commands, size))
    forces = np.empty((commands, params.n_links))
    done, stop, _ = controllers._closed_loop(
        state, params.physical, controller.command_period / per_command, per_command,
        commands - 1, controller.command_period, controller.compiled_command,
        controller.parameter_array(), internal, math.inf, states, forces, first_command)
    if stop:
        return np.full(loop_state.shape, np.nan)
    # The loop called the controller at each of the period's instants and held all but the
    # last command: its hold finishes the period.
    held = forces[-1]
    if rk4_advance(state, held, held, held, controller.command_period / per_command,
                   per_command, params.physical, new_workspace(params.n_links),
                   np.empty((RK4_STAGES, size))) < per_command:
        return np.full(loop_state.shape, np.nan)
    return np.concatenate((state, internal))
