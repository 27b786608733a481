"""The springy multi-link body: parameters, kinematics, O(N) dynamics and energy.

Coordinates follow the paper: ``q = [x_h, y_h, theta_1 ... theta_N]`` with the head point
(front end of link 1) and the absolute yaw of each link; the links trail behind the head.
All quantities are dimensionless (mass ``m``, length ``l`` and time ``sqrt(l/g)`` as the
characteristic scales), so the paper's Table 1 is the default.

The accelerations are computed by a Newton-Euler pass in which the joint constraint forces
solve a symmetric positive-definite block-tridiagonal system, O(N) per body.  Leading array
dimensions are batch dimensions: many bodies with the same parameters are evaluated in one
call.  :mod:`multileg_ros.core.dense` keeps the paper's matrix form of equation (1) for reference.
"""

from dataclasses import dataclass, fields
import functools
from functools import cached_property
import math

import numpy as np

__all__ = [
    'GROUND_MODELS', 'ChainParameters', 'joint_angles', 'joint_velocities', 'com_positions',
    'com_velocities',
    'head_speed', 'accelerations', 'state_derivative', 'joint_torques', 'kinetic_energy',
    'spring_energy', 'power_balance', 'link_endpoints', 'link_yaws', 'coordinate_name',
    'planar_quaternion', 'yaw_of_quaternion', 'validate_forces', 'leg_forces',
]

#: The models of the ground: ``viscous`` (the paper's: anisotropic viscous drag alone) and
#: ``stance_legs`` (the drag, and one leg per link that grips the ground through its stance).
GROUND_MODELS = ('viscous', 'stance_legs')


def finite_float(name, value):
    """``value`` as a finite float; ``ValueError`` naming ``name`` otherwise."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value}')
    return value


@dataclass(frozen=True)
class ChainParameters:
    """Physical parameters of the chain (dimensionless; defaults are the paper's Table 1).

    Parameters
    ----------
    n_links : int
        Number of rigid links N (at least 2).  Link 1 is the head.
    mass : float
        Mass of every link, m* (> 0).
    yaw_inertia : float
        Moment of inertia of every link about its COM, I* (> 0).
    link_length : float
        Length of every link, l* (> 0).
    spring_stiffness : float
        Rotary spring constant of every joint, k* (>= 0).
    damper_coefficient : float
        Rotary damper constant of every joint, d* (>= 0).
    drag_along : float
        Viscous drag coefficient along the link axis, c_x* (>= 0).
    drag_across : float
        Viscous drag coefficient across the link axis, c_y* (>= 0).
    ground_model : {'viscous', 'stance_legs'}
        The ground (:data:`GROUND_MODELS`).  ``stance_legs``: link i's leg stands while its
        force wave is above its mean, ``sin(2 pi t / T + i lag) > 0``; its foot is put down at
        the link's centre of mass when its stance begins, and while it stands it pulls the
        centre of mass toward the foot across the link's axis (the leg force along the axis
        and the viscous drag stay as they are).  Stance and touchdown are decided at the
        start of each RK4 step and held through it.
    leg_stiffness : float
        Lateral stiffness of a standing leg, k_leg* (>= 0; force per length, ``m g / l``).
        Not 0 only on the ``stance_legs`` ground.
    leg_damping : float
        Lateral damping of a standing leg, d_leg* (>= 0; force per speed, ``m sqrt(g / l)``),
        on the lateral velocity of the link's centre of mass.  Not 0 only on the
        ``stance_legs`` ground.

    Raises
    ------
    ValueError
        When a value is out of range or not finite; the message names the parameter.
    """

    n_links: int = 10
    mass: float = 1.0
    yaw_inertia: float = 0.15
    link_length: float = 1.0
    spring_stiffness: float = 1.0
    damper_coefficient: float = 0.5
    drag_along: float = 0.5
    drag_across: float = 10.0
    ground_model: str = 'viscous'
    leg_stiffness: float = 0.0
    leg_damping: float = 0.0

    _POSITIVE = ('mass', 'yaw_inertia', 'link_length')
    _NON_NEGATIVE = ('spring_stiffness', 'damper_coefficient', 'drag_along', 'drag_across',
                     'leg_stiffness', 'leg_damping')

    def __post_init__(self):
        n_links = self.n_links
        if isinstance(n_links, float) and n_links.is_integer():
            n_links = int(n_links)
        if isinstance(n_links, bool) or not isinstance(n_links, (int, np.integer)):
            raise ValueError(f'n_links must be an integer, got {self.n_links!r}')
        if n_links < 2:
            raise ValueError(f'n_links must be at least 2, got {n_links}')
        object.__setattr__(self, 'n_links', int(n_links))
        for name in self._POSITIVE + self._NON_NEGATIVE:
            value = finite_float(name, getattr(self, name))
            if name in self._POSITIVE and value <= 0.0:
                raise ValueError(f'{name} must be positive, got {value}')
            if name in self._NON_NEGATIVE and value < 0.0:
                raise ValueError(f'{name} must not be negative, got {value}')
            object.__setattr__(self, name, value)
        if self.ground_model not in GROUND_MODELS:
            raise ValueError(f'ground_model must be one of {", ".join(GROUND_MODELS)}, got '
                             f'{self.ground_model!r}')
        if not self.has_legs:
            for name in ('leg_stiffness', 'leg_damping'):
                if getattr(self, name) != 0.0:
                    raise ValueError(f'{name} {getattr(self, name):g} needs ground_model '
                                     'stance_legs (the viscous ground has no legs)')

    @property
    def has_legs(self):
        """Whether the body stands on legs (``ground_model`` ``stance_legs``)."""
        return self.ground_model == 'stance_legs'

    @classmethod
    def names(cls):
        """Names of the parameters, in declaration order."""
        return [f.name for f in fields(cls)]

    def as_dict(self):
        """The parameters as a plain ``dict``."""
        return {name: getattr(self, name) for name in self.names()}

    @property
    def n_coordinates(self):
        """Length of ``q``: N + 2."""
        return self.n_links + 2

    @property
    def total_mass(self):
        """Mass of the whole body."""
        return self.n_links * self.mass

    @cached_property
    def physical(self):
        """The parameter array of the compiled kernel, read-only
        (:func:`multileg_ros.core.kernel.physical_array`)."""
        from multileg_ros.core.kernel import physical_array
        return physical_array(self)


def coordinate_name(index, n_links):
    """The name of entry ``index`` of a state ``[q, q_dot]``, ``q = [x_h, y_h, theta_1 ...]``."""
    n_coordinates = n_links + 2
    names = ['x_h', 'y_h'] + [f'theta_{i}' for i in range(1, n_links + 1)]
    name = names[index % n_coordinates]
    return name if index < n_coordinates else f'd{name}/dt'


def planar_quaternion(yaw):
    """``(z, w)`` of the quaternion of a rotation by ``yaw`` [rad] about z (as head_pose
    carries the head link's yaw)."""
    return math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def yaw_of_quaternion(z, w):
    """Yaw [rad] of the planar quaternion ``(z, w)``: the inverse of
    :func:`planar_quaternion`."""
    return 2.0 * math.atan2(z, w)


def joint_angles(q):
    """Joint angles ``phi_i = theta_i - theta_{i+1}`` [rad], shape ``(..., N-1)``."""
    theta = np.asarray(q)[..., 2:]
    return theta[..., :-1] - theta[..., 1:]


def link_yaws(head_yaw, joint_angles):
    """The yaws ``theta_1 ... theta_N`` [rad] from the head link's yaw and the joint angles:
    the inverse of :func:`joint_angles`, shape ``(..., N)``.  Applied to the head yaw rate
    and the joint velocities, it gives the yaw rates."""
    head_yaw = np.asarray(head_yaw, dtype=float)[..., None]
    joint_angles = np.asarray(joint_angles, dtype=float)
    return np.concatenate((head_yaw, head_yaw - np.cumsum(joint_angles, axis=-1)), axis=-1)


def joint_velocities(qd):
    """Joint angular velocities ``dphi_i/dt`` [rad/time], shape ``(..., N-1)``."""
    return joint_angles(qd)


def _cumulative_a(values):
    """``A @ values`` along axis -2 for the paper's matrix A (1/2 on, 1 below the diagonal)."""
    return np.cumsum(values, axis=-2) - 0.5 * values


def _unit_vectors(theta):
    """Link axis ``t_i`` and lateral axis ``n_i`` (world frame), each ``(..., N, 2)``."""
    cos_theta = np.cos(theta)
    sin_theta = np.sin(theta)
    axis = np.stack((cos_theta, sin_theta), axis=-1)
    lateral = np.stack((-sin_theta, cos_theta), axis=-1)
    return axis, lateral


def com_positions(q, params):
    """World positions of the link centres of mass, shape ``(..., N, 2)``."""
    q = np.asarray(q, dtype=float)
    axis, _ = _unit_vectors(q[..., 2:])
    return q[..., None, :2] - params.link_length * _cumulative_a(axis)


def link_endpoints(q, params):
    """Front ends of links 1..N followed by the tail end, shape ``(..., N+1, 2)``."""
    q = np.asarray(q, dtype=float)
    theta = q[..., 2:]
    ends = np.empty(q.shape[:-1] + (theta.shape[-1] + 1, 2))
    ends[..., 0, :] = q[..., :2]
    steps = ends[..., 1:, :]  # filled in place: sim_node draws the body at its marker rate
    np.cumsum(np.cos(theta), axis=-1, out=steps[..., 0])
    np.cumsum(np.sin(theta), axis=-1, out=steps[..., 1])
    np.multiply(params.link_length, steps, out=steps)
    np.subtract(q[..., None, :2], steps, out=steps)
    return ends


def com_velocities(q, qd, params):
    """World velocities of the link centres of mass, shape ``(..., N, 2)``."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    _, lateral = _unit_vectors(q[..., 2:])
    swing = qd[..., 2:, None] * lateral
    return qd[..., None, :2] - params.link_length * _cumulative_a(swing)


def head_speed(qd):
    """Speed of the head point ``sqrt(xh_dot^2 + yh_dot^2)``, shape ``(...)``."""
    qd = np.asarray(qd)
    return np.hypot(qd[..., 0], qd[..., 1])


def joint_torques(q, qd, params):
    """Torque of spring and damper acting on each joint angle, ``-(k phi + d phi_dot)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., N-1)``; positive when it drives ``phi_i`` up.
    """
    return -(params.spring_stiffness * joint_angles(q)
             + params.damper_coefficient * joint_velocities(qd))


def accelerations(q, qd, forces, params, out=None, feet=None, stance=None):
    """Generalised accelerations ``q_ddot`` of equation (1), by an O(N) Newton-Euler pass.

    Parameters
    ----------
    q, qd : array_like, shape (..., N+2)
        Generalised coordinates and velocities.
    forces : array_like, shape (..., N) or broadcastable
        Force on each link's COM along its axis, pointing forward.
    params : ChainParameters
    out : ndarray, shape (..., N+2), optional
        Where to write the result.
    feet, stance : array_like, shapes (..., N, 2) and (..., N), optional
        A ``stance_legs`` body's feet and which legs stand on them (:func:`leg_forces`).

    Returns
    -------
    numpy.ndarray, shape (..., N+2)
        ``[xh_ddot, yh_ddot, theta_ddot_1 ... theta_ddot_N]``.

    Notes
    -----
    Each link obeys ``m p_ddot_i = F_i + lambda_i - lambda_{i-1}`` and
    ``I theta_ddot_i = tau_i - (l/2) n_i . (lambda_i + lambda_{i-1})``, where ``lambda_i`` is
    the force link i+1 exerts on link i at joint i, ``F_i`` the drag and leg force and
    ``tau_i`` the spring and damper torque.  The joint constraints, differentiated twice,
    give ``G W G^T lambda = b``: symmetric positive definite and block tridiagonal with 2x2
    blocks, solved as one banded Cholesky system for the whole batch.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    n_links = params.n_links
    if q.shape[-1] != n_links + 2 or qd.shape[-1] != n_links + 2:
        raise ValueError(f'q and qd must have {n_links + 2} entries, got '
                         f'{q.shape[-1]} and {qd.shape[-1]}')
    if q.shape[:-1] != qd.shape[:-1]:
        q, qd = np.broadcast_arrays(q, qd)
    if qd.strides[-1] != qd.itemsize:
        qd = np.ascontiguousarray(qd)
    batch_shape = q.shape[:-1]
    length = params.link_length
    half = 0.5 * length
    inv_mass = 1.0 / params.mass
    inv_inertia = 1.0 / params.yaw_inertia

    # Plane vectors are complex numbers: link axis t = exp(i theta), lateral axis n = i t.
    theta = q[..., 2:]
    omega = qd[..., 2:]
    axis = np.exp(1j * theta)
    swing = 1j * omega * axis
    head_velocity = qd[..., 0:2].view(np.complex128)
    com_velocity = head_velocity - length * (np.cumsum(swing, axis=-1) - 0.5 * swing)
    body_velocity = axis.conj() * com_velocity
    external = (forces - params.drag_along * body_velocity.real
                - 1j * params.drag_across * body_velocity.imag) * axis
    if stance is not None:
        external = external + (leg_forces(q, qd, feet, stance, params)
                               @ np.array([1.0, 1j]))

    joint_torque = np.zeros(batch_shape + (n_links + 1,))
    joint_torque[..., 1:-1] = (params.spring_stiffness * (theta[..., 1:] - theta[..., :-1])
                               + params.damper_coefficient * (omega[..., 1:] - omega[..., :-1]))
    link_torque = joint_torque[..., 1:] - joint_torque[..., :-1]

    # Joint rows: rhs_j = g_j + g_{j+1} + (F_{j+1} - F_j) / m, g = (l/2) t (i tau / I - omega^2).
    omega_sq = omega * omega
    swing_term = half * axis * (1j * inv_inertia * link_torque - omega_sq)
    rhs = (swing_term[..., :-1] + swing_term[..., 1:]
           + inv_mass * (external[..., 1:] - external[..., :-1]))

    cos_t = axis.real
    sin_t = axis.imag
    weight = half * half * inv_inertia
    outer_xx = weight * sin_t * sin_t
    outer_yy = weight * cos_t * cos_t
    outer_xy = -weight * sin_t * cos_t
    # Upper banded storage of the interleaved (x, y) unknowns, bandwidth 3:
    # band[3 - k, j] holds a[j - k, j].
    n_joints = n_links - 1
    band = np.zeros(batch_shape + (4, 2 * n_joints))
    band[..., 3, 0::2] = 2.0 * inv_mass + outer_xx[..., :-1] + outer_xx[..., 1:]
    band[..., 3, 1::2] = 2.0 * inv_mass + outer_yy[..., :-1] + outer_yy[..., 1:]
    band[..., 2, 1::2] = outer_xy[..., :-1] + outer_xy[..., 1:]
    band[..., 2, 2::2] = outer_xy[..., 1:-1]
    band[..., 1, 2::2] = outer_xx[..., 1:-1] - inv_mass
    band[..., 1, 3::2] = outer_yy[..., 1:-1] - inv_mass
    band[..., 0, 3::2] = outer_xy[..., 1:-1]

    # lambda_{i-1} acts at each link's front, lambda_i at its rear (zero beyond the ends).
    padded = np.zeros(batch_shape + (n_links + 1,), dtype=complex)
    padded[..., 1:-1] = _solve_stacked_bands(band, rhs)
    total = padded[..., 1:] + padded[..., :-1]
    result = np.empty(batch_shape + (n_links + 2,)) if out is None else out
    angular = result[..., 2:]
    np.multiply(inv_inertia, link_torque - half * (axis.conj() * total).imag, out=angular)
    head = (inv_mass * (external[..., 0] + padded[..., 1])
            + half * axis[..., 0] * (1j * angular[..., 0] - omega_sq[..., 0]))
    result[..., 0] = head.real
    result[..., 1] = head.imag
    return result


@functools.cache
def _banded_cholesky():
    """LAPACK's ``dpbsv`` (scipy.linalg is imported on first use: the reference path only)."""
    from scipy.linalg import get_lapack_funcs
    return get_lapack_funcs('pbsv', dtype=np.float64)


def _solve_stacked_bands(band, rhs):
    """Solve every body's SPD banded joint system in one LAPACK call.

    Parameters
    ----------
    band : ndarray, shape (..., 4, 2 J)
        Upper banded storage of each body's matrix, unknowns ordered x1, y1, x2, y2 ...
    rhs : complex ndarray, shape (..., J)
        Right-hand sides ``b_x + i b_y``.

    Returns
    -------
    complex ndarray, shape (..., J)

    Notes
    -----
    Bodies of a batch are independent; laid end to end the matrix stays banded, because each
    body's first columns carry zero super-diagonal entries.
    """
    if rhs.ndim > 1:
        band = np.moveaxis(band.reshape((-1,) + band.shape[-2:]), 0, 1).reshape(4, -1)
    interleaved = np.ascontiguousarray(rhs).view(np.float64).reshape(-1)
    _, solution, info = _banded_cholesky()(band, interleaved, lower=0, overwrite_ab=1,
                                         overwrite_b=1)
    if info != 0:
        raise np.linalg.LinAlgError(
            f'joint constraint system not positive definite (LAPACK pbsv info={info}); '
            'is the state finite?')
    return solution.view(complex).reshape(rhs.shape)


def state_derivative(state, forces, params, out=None):
    """Time derivative of ``state = [q, qd]`` (shape ``(..., 2(N+2))``), into ``out`` if given."""
    state = np.asarray(state, dtype=float)
    n_coordinates = params.n_links + 2
    q = state[..., :n_coordinates]
    qd = state[..., n_coordinates:]
    if out is None:
        return np.concatenate((qd, accelerations(q, qd, forces, params)), axis=-1)
    out[..., :n_coordinates] = qd
    accelerations(q, qd, forces, params, out=out[..., n_coordinates:])
    return out


def leg_forces(q, qd, feet, stance, params):
    """World force of each standing leg on its link's centre of mass, shape ``(..., N, 2)``.

    ``F_i = -(k_leg (r_i - p_i) . n_i + d_leg v_i . n_i) n_i`` while leg i stands on its foot
    ``p_i`` (``r_i``, ``v_i``: the COM's position and velocity, ``n_i`` the link's lateral unit
    vector); zero while it swings.

    Parameters
    ----------
    q, qd : array_like, shape (..., N+2)
    feet : array_like, shape (..., N, 2)
        Foot positions (world frame).
    stance : array_like of bool, shape (..., N)
    params : ChainParameters
    """
    q = np.asarray(q, dtype=float)
    _, lateral = _unit_vectors(q[..., 2:])
    offset = np.sum((com_positions(q, params) - np.asarray(feet, dtype=float)) * lateral,
                    axis=-1)
    across = np.sum(com_velocities(q, qd, params) * lateral, axis=-1)
    pull = -(params.leg_stiffness * offset + params.leg_damping * across)
    return np.where(np.asarray(stance, dtype=bool), pull, 0.0)[..., None] * lateral


def kinetic_energy(q, qd, params):
    """Kinetic energy of translation and yaw of all links, shape ``(...)``."""
    velocity = com_velocities(q, qd, params)
    omega = np.asarray(qd, dtype=float)[..., 2:]
    return 0.5 * (params.mass * np.sum(velocity ** 2, axis=(-2, -1))
                  + params.yaw_inertia * np.sum(omega ** 2, axis=-1))


def spring_energy(q, params):
    """Elastic energy of the joint springs ``k/2 sum phi_i^2``, shape ``(...)``."""
    return 0.5 * params.spring_stiffness * np.sum(joint_angles(q) ** 2, axis=-1)


def power_balance(q, qd, forces, params, feet=None, stance=None):
    """Instantaneous powers of the body, each shape ``(...)``.

    Parameters
    ----------
    q, qd, forces, params
        As for :func:`accelerations`.
    feet, stance : array_like, optional
        A ``stance_legs`` body's feet and stance (:func:`leg_forces`).

    Returns
    -------
    dict
        ``forcing``: power delivered by the leg forces; ``drag``: power dissipated by the
        ground drag (>= 0); ``damper``: power dissipated by the joint dampers (>= 0);
        ``legs``: power of the standing legs' lateral pull on the body (either sign: the
        pull is no potential force, since it acts across a link that turns; 0 without
        ``stance``).  Their balance is ``d/dt (kinetic + spring) = forcing - drag - damper
        + legs``.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    axis, lateral = _unit_vectors(q[..., 2:])
    velocity = com_velocities(q, qd, params)
    along = np.sum(axis * velocity, axis=-1)
    across = np.sum(lateral * velocity, axis=-1)
    forcing = np.sum(np.asarray(forces, dtype=float) * along, axis=-1)
    drag = np.sum(params.drag_along * along ** 2 + params.drag_across * across ** 2, axis=-1)
    damper = params.damper_coefficient * np.sum(joint_velocities(qd) ** 2, axis=-1)
    legs = np.zeros_like(drag)
    if stance is not None:
        legs = np.sum(leg_forces(q, qd, feet, stance, params) * velocity, axis=(-2, -1))
    return {'forcing': forcing, 'drag': drag, 'damper': damper, 'legs': legs}


def validate_forces(values, n_links, max_force=math.inf):
    """A force command as a float array of length ``n_links``.

    Parameters
    ----------
    values : array_like
        Force along each link, head first.
    n_links : int
    max_force : float
        The largest ``|force|`` accepted on any link.

    Raises
    ------
    ValueError
        Naming the problem: wrong length, which entry is not finite, or which link's force
        is beyond ``max_force``.
    """
    forces = np.array(values, dtype=float).reshape(-1)  # a copy: the caller keeps its array
    if forces.size != n_links:
        raise ValueError(f'expected {n_links} forces, got {forces.size}')
    largest = np.abs(forces).max() if n_links else 0.0
    if math.isfinite(largest) and largest <= max_force:
        return forces
    bad = np.flatnonzero(~np.isfinite(forces))
    if bad.size:
        raise ValueError(f'force {bad[0] + 1} of {n_links} is {forces[bad[0]]}')
    beyond = np.flatnonzero(np.abs(forces) > max_force)
    if beyond.size:
        raise ValueError(f'force on link {beyond[0] + 1} is {forces[beyond[0]]:g}, beyond '
                         f'max_force {max_force:g}')
    return forces
