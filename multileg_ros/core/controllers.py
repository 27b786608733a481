"""Closed-loop control of the body: a controller reads the body's state and commands the leg
forces, which are held until its next command (the zero-order hold of lock-step).

A controller is a small class (:class:`Controller`): a command period, named parameters with
defaults, ``command(t, state) -> forces`` and ``reset()``.  ``state`` is a
:class:`BodyState`, the body as the topics carry it: ``joint_states``, ``head_pose`` and
``head_twist``, in their names and units.  The same controller runs offline
(:func:`run_controller`) and as a ROS node (``controller_node``); offline, it sees exactly the
numbers the node would read from the messages, so both runs are the same run.

A controller may also provide a compiled form, a numba function over arrays that batches use
where it exists (:attr:`Controller.compiled_command`)::

    status = compiled_command(time, q, qd, parameters, internal, forces)

``time`` [s] is the command instant; ``q`` and ``qd`` (length N+2) are the generalised
coordinates and velocities rebuilt from the topics (:attr:`BodyState.q`); ``parameters`` is
the float array of :meth:`Controller.parameter_array`, in the order of
:attr:`Controller.parameters`; ``internal`` is the controller's own float state
(:meth:`Controller.initial_internal`), which the function updates in place; it writes the N
forces to ``forces`` and returns 0, or a nonzero code that stops the run.
"""

from dataclasses import dataclass
import importlib
import importlib.util
import math
from pathlib import Path

import numba
import numpy as np

from multileg_ros.core import model
from multileg_ros.core.integrators import rk4_advance, RK4_STAGES
from multileg_ros.core.kernel import copy_into, WORK_COLUMNS
from multileg_ros.core.simulator import ChainSimulator, validate_forces

__all__ = ['BodyState', 'Controller', 'ControllerError', 'ClosedLoopRun', 'controller_class',
           'load_controller', 'observe', 'observe_into', 'run_controller', 'steps_per_command',
           'checked_command', 'COMPILED_STOPS', 'resolve_parameter']


class ControllerError(Exception):
    """A controller that raised or returned a command that cannot drive the body; the message
    names the controller, the time and what it returned."""


@dataclass(frozen=True)
class BodyState:
    """The body as a controller sees it, in the names and units of the topics (read-only).

    Attributes
    ----------
    time : float
        The command instant [s].
    joint_positions, joint_velocities, joint_efforts : ndarray, shape (N-1,)
        ``joint_states``: joint angles ``phi_i = theta_i - theta_{i+1}`` [rad], their rates
        [rad/s], spring + damper torques.
    head_position : ndarray, shape (2,)
        ``head_pose``: the head point ``(x_h, y_h)``.
    head_yaw : float
        ``head_pose``: the head link's yaw ``theta_1`` [rad], from the pose's quaternion.
    head_velocity : ndarray, shape (2,)
        ``head_twist``: the head point's velocity.
    head_yaw_rate : float
        ``head_twist``: the head link's yaw rate [rad/s].
    """

    time: float
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_efforts: np.ndarray
    head_position: np.ndarray
    head_yaw: float
    head_velocity: np.ndarray
    head_yaw_rate: float

    def __post_init__(self):
        for name in ('joint_positions', 'joint_velocities', 'joint_efforts', 'head_position',
                     'head_velocity'):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def n_links(self):
        return self.joint_positions.shape[0] + 1

    @property
    def head_speed(self):
        """``sqrt(xh_dot^2 + yh_dot^2)``."""
        return math.hypot(self.head_velocity[0], self.head_velocity[1])

    @property
    def q(self):
        """Generalised coordinates ``[x_h, y_h, theta_1 ... theta_N]`` rebuilt from the topics."""
        return np.concatenate((self.head_position,
                               model.link_yaws(self.head_yaw, self.joint_positions)))

    @property
    def qd(self):
        """Generalised velocities rebuilt from the topics."""
        return np.concatenate((self.head_velocity,
                               model.link_yaws(self.head_yaw_rate, self.joint_velocities)))


def observe(time, q, qd, params):
    """The :class:`BodyState` at ``(q, qd)`` as sim_node's messages carry it: the joint
    readout, and the head yaw through the pose's quaternion."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    yaw = model.yaw_of_quaternion(*model.planar_quaternion(float(q[2])))
    return BodyState(float(time), model.joint_angles(q), model.joint_velocities(qd),
                     model.joint_torques(q, qd, params), q[:2], yaw, qd[:2], float(qd[2]))


class Controller:
    """A closed-loop controller: subclass it, set :attr:`parameters` and
    :attr:`command_period`, write :meth:`command`.

    Parameters
    ----------
    n_links : int
        The body's number of links N (the length of each command).
    **values
        Values of :attr:`parameters` other than their defaults (numbers).

    Attributes
    ----------
    command_period : float
        Time between commands [s]; the forces are held in between.  A run's integration
        step must divide it.
    parameters : dict
        Each parameter's name and default, in a fixed order.  Each is an attribute of the
        instance.
    compiled_command : numba function or None
        The compiled form (see the module's documentation), or ``None``.
    """

    command_period = 0.05
    parameters = {}
    compiled_command = None

    def __init__(self, n_links, **values):
        unknown = sorted(set(values) - set(self.parameters))
        if unknown:
            raise ValueError(f'{self.name} has no parameter {unknown[0]!r}; its parameters: '
                             + (', '.join(self.parameters) or 'none'))
        self.n_links = int(n_links)
        for name, default in self.parameters.items():
            value = values.get(name, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value)):
                raise ValueError(f'{self.name}: {name} must be a finite number, got {value!r}')
            setattr(self, name, float(value))
        if not (self.command_period > 0 and math.isfinite(self.command_period)):
            raise ValueError(f'{self.name}: command_period must be positive, got '
                             f'{self.command_period}')
        self.reset()

    @property
    def name(self):
        return type(self).__name__

    def reset(self):
        """Back to the internal state of a fresh start."""

    def command(self, t, state):
        """The N link forces to hold from ``t`` [s] on, given ``state`` (a :class:`BodyState`)."""
        raise NotImplementedError

    def parameter_array(self):
        """The parameters' values as the compiled form takes them."""
        return np.array([getattr(self, name) for name in self.parameters], dtype=float)

    def initial_internal(self):
        """The compiled form's internal state at a fresh start (default: none)."""
        return np.zeros(0)


def controller_class(spec):
    """The :class:`Controller` subclass named by ``spec``: ``package.module:Class`` or
    ``path/to/file.py:Class``.

    Raises
    ------
    ValueError
        Naming what could not be found, in one line.
    """
    module_name, _, class_name = str(spec).rpartition(':')
    if not module_name or not class_name:
        raise ValueError(f'controller {spec!r}: give module:Class or path.py:Class')
    try:
        if module_name.endswith('.py'):
            path = Path(module_name)
            if not path.is_file():
                raise ValueError(f'controller {spec!r}: no file {path}')
            loader_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(loader_spec)
            loader_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except ValueError:
        raise
    except Exception as error:  # a user's module may fail in any way
        raise ValueError(f'controller {spec!r}: cannot import {module_name}: '
                         f'{type(error).__name__}: {error}') from None
    found = getattr(module, class_name, None)
    if not (isinstance(found, type) and issubclass(found, Controller)):
        raise ValueError(f'controller {spec!r}: {module_name} has no Controller subclass '
                         f'{class_name}')
    return found


def resolve_parameter(name, chosen):
    """``(name, True)`` when ``name`` is a parameter of the controller class ``chosen`` (its
    own name, or a study alias of one), ``(canonical name, False)`` for a body parameter in
    the study vocabulary (``k``, ``c_y`` ...).

    Raises
    ------
    ValueError
        For a name of neither, or of a gait parameter the controller does not have.
    """
    from multileg_ros.core.study_parameters import BODY_PARAMETERS, canonical
    name = name.strip()
    if name in chosen.parameters:
        return name, True
    try:
        name = canonical(name)
    except ValueError:
        raise ValueError(f'unknown parameter {name!r}: {chosen.__name__} has '
                         f'{", ".join(chosen.parameters) or "none"}, the body '
                         f'{", ".join(BODY_PARAMETERS)}') from None
    if name in chosen.parameters:
        return name, True
    if name not in BODY_PARAMETERS:
        raise ValueError(f'{name} is a gait parameter; {chosen.__name__} has '
                         + (', '.join(chosen.parameters) or 'none'))
    return name, False


def load_controller(spec, n_links, values=None):
    """An instance of the controller named by ``spec`` (see :func:`controller_class`) for
    ``n_links`` links, its parameters ``values`` (``ValueError`` naming a bad one)."""
    return controller_class(spec)(n_links, **(values or {}))


def checked_command(controller, t, state, max_force):
    """``controller.command(t, state)`` as a float array that can drive the body.

    Raises
    ------
    ControllerError
        Naming the controller, the time and what it raised or returned.
    """
    try:
        forces = controller.command(t, state)
    except Exception as error:
        raise ControllerError(f'controller {controller.name} raised at t = {t:g}: '
                              f'{type(error).__name__}: {error}') from None
    try:
        return validate_forces(forces, controller.n_links, max_force)
    except (TypeError, ValueError) as error:
        raise ControllerError(f'controller {controller.name} at t = {t:g} returned a bad '
                              f'command: {error}') from None


@dataclass
class ClosedLoopRun:
    """A closed-loop run: the result (a :class:`~multileg_ros.core.runs.SimulationResult`,
    sampled at the command instants, ``forces`` the command held from each sample on) and
    the error that ended it early, or ``None``."""

    result: object
    error: ControllerError = None


def steps_per_command(controller, step):
    """The integration steps in one command period, refused unless a whole number."""
    ratio = controller.command_period / step
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ValueError(f'{controller.name}: command_period {controller.command_period:g} s '
                         f'is not a whole number of integration steps of {step:g} s')
    return int(round(ratio))


@numba.njit(cache=True, nogil=True)
def observe_into(state, q, qd):
    """The compiled :func:`observe`: ``q`` and ``qd`` as :attr:`BodyState.q` and
    :attr:`BodyState.qd` rebuild them from the topics (same arithmetic)."""
    n_coordinates = q.shape[0]
    yaw = 2.0 * math.atan2(math.sin(0.5 * state[2]), math.cos(0.5 * state[2]))
    q[0], q[1], q[2] = state[0], state[1], yaw
    qd[0], qd[1], qd[2] = state[n_coordinates], state[n_coordinates + 1], \
        state[n_coordinates + 2]
    angle_sum, rate_sum = 0.0, 0.0
    for i in range(3, n_coordinates):
        angle_sum += state[i - 1] - state[i]
        rate_sum += state[n_coordinates + i - 1] - state[n_coordinates + i]
        q[i] = yaw - angle_sum
        qd[i] = qd[2] - rate_sum


#: Why a compiled closed loop stopped early (beside 0: it ran to the end).
COMPILED_STOPS = {1: 'its compiled form returned a nonzero status',
                  2: 'its compiled form returned a non-finite force',
                  3: 'its compiled form returned a force beyond max_force',
                  4: 'the state became non-finite'}


# Not cached: numba keys a function that takes another compiled function by that function's
# identity, so a cache entry would never be found again.  It compiles once per process.
@numba.njit(nogil=True)
def _closed_loop(state, physical, step, per_command, n_commands, command_period, command,
                 parameters, internal, max_force, states_out, forces_out, first_command=0):
    """The loop of :func:`run_controller` in compiled code; returns ``(commands done, stop
    code of COMPILED_STOPS or 0, the controller's status)``."""
    n_coordinates = state.shape[0] // 2
    n_links = n_coordinates - 2
    work = np.empty((n_links, WORK_COLUMNS))
    stages = np.empty((RK4_STAGES, state.shape[0]))
    q, qd = np.empty(n_coordinates), np.empty(n_coordinates)
    forces = np.zeros(n_links)
    for k in range(n_commands + 1):
        copy_into(state, states_out[k])
        observe_into(state, q, qd)
        status = command((first_command + k) * command_period, q, qd, parameters, internal,
                         forces)
        copy_into(forces, forces_out[k])
        if status != 0:
            return k, 1, status
        for i in range(n_links):
            if not math.isfinite(forces[i]):
                return k, 2, 0
            if abs(forces[i]) > max_force:
                return k, 3, 0
        if k < n_commands and rk4_advance(state, forces, forces, forces, step, per_command,
                                          physical, work, stages) < per_command:
            return k, 4, 0
    return n_commands, 0, 0


def run_controller(params, controller, t_end, step=0.01, perturbation=0.0, seed=0,
                   max_force=math.inf, initial_angle=None, compiled=False):
    """Integrate the body under ``controller`` from the paper's start to ``t_end`` [s].

    At each command instant ``t_k = k * command_period`` the controller sees the state (as
    :func:`observe` gives it) and its forces are held for ``command_period`` (RK4 steps of
    ``step``, as sim_node in lock-step).  The controller is reset first.

    Parameters
    ----------
    compiled : bool
        Run the controller's compiled form (:attr:`Controller.compiled_command`) in a
        compiled loop (it compiles once per process, a few seconds: worth it for many runs,
        as a sweep makes them); default: its Python method.

    Returns
    -------
    ClosedLoopRun
        With ``error`` set when the controller raised or returned a bad command (or the state
        turned non-finite): the samples up to that instant are kept.
    """
    from multileg_ros.core.runs import SimulationResult
    from multileg_ros.core.simulation import PAPER_INITIAL_ANGLE
    per_command = steps_per_command(controller, step)
    n_commands = int(math.floor(t_end / controller.command_period + 1e-9))
    sim = ChainSimulator(params, step, PAPER_INITIAL_ANGLE if initial_angle is None
                         else initial_angle, perturbation, seed)
    controller.reset()
    settings = {'controller': controller.name, 'command_period': controller.command_period,
                'step': step, 'perturbation': perturbation, 'seed': seed}
    if compiled:
        return _run_compiled(params, controller, sim, per_command, n_commands, max_force,
                             settings)
    times, states, forces = [], [], []
    error = None
    for k in range(n_commands + 1):
        t = k * controller.command_period
        q, qd = sim.q.copy(), sim.qd.copy()
        times.append(t)
        states.append(sim.state.copy())
        try:
            command = checked_command(controller, t, observe(t, q, qd, params), max_force)
        except ControllerError as failure:
            error = failure
            forces.append(np.full(params.n_links, np.nan))
            break
        forces.append(command)
        sim.hold_forces(command)
        # The last instant's command is the one a simulator would hold from there on.
        if k < n_commands and not sim.advance(per_command):
            error = ControllerError(f'the state became non-finite after t = {t:g} '
                                    f'(first {sim.failed_coordinate()})')
            break
    states = np.array(states)
    q, qd = states[:, :params.n_coordinates], states[:, params.n_coordinates:]
    result = SimulationResult(np.array(times), q, qd, np.array(forces), params,
                              controller.name, dict(settings, form='python'))
    return ClosedLoopRun(result, error)


def _run_compiled(params, controller, sim, per_command, n_commands, max_force, settings):
    from multileg_ros.core.runs import SimulationResult
    if controller.compiled_command is None:
        raise ValueError(f'controller {controller.name} has no compiled form')
    states = np.empty((n_commands + 1, sim.state.shape[0]))
    forces = np.empty((n_commands + 1, params.n_links))
    state = sim.state.copy()
    done, stop, status = _closed_loop(
        state, params.physical, sim.step_size, per_command, n_commands,
        controller.command_period, controller.compiled_command, controller.parameter_array(),
        controller.initial_internal(), float(max_force), states, forces)
    error = None
    if stop:
        t = done * controller.command_period
        what = COMPILED_STOPS[stop] + (f' {status}' if stop == 1 else '')
        if stop == 4:
            error = ControllerError(f'the state became non-finite after t = {t:g}')
        else:
            error = ControllerError(f'controller {controller.name} at t = {t:g}: {what} '
                                    f'({np.array2string(forces[done], precision=4)})')
            forces[done] = np.nan
    kept = done + 1
    q, qd = states[:kept, :params.n_coordinates], states[:kept, params.n_coordinates:]
    times = np.arange(kept) * controller.command_period
    return ClosedLoopRun(SimulationResult(times, q, qd, forces[:kept], params, controller.name,
                                          dict(settings, form='compiled')), error)
