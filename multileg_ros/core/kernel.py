"""The compiled physics kernel: the O(N) dynamics of equation (1) and the leg-force wave.

The functions marked ``@jit`` are compiled by numba (``cache=True``: the first process
compiles, later ones load the machine code).  They work on one body and on arrays the caller
owns, and allocate nothing: :func:`new_workspace` makes the scratch array once, and the
integrators of :mod:`multileg_ros.core.integrators` keep one per body for a whole run.

One evaluation, :func:`state_derivative`, is a fixed sequence of stages over the workspace:

1. head to tail: link axes, centre-of-mass velocities, ground drag plus leg force on each
   link, in the world frame;
2. the net joint torque of the springs and dampers on each link;
3. the joint constraint forces from the block-tridiagonal system, by a forward elimination
   sweep and a back substitution sweep;
4. the generalised accelerations from Newton-Euler.

A body on the ``stance_legs`` ground (:data:`multileg_ros.core.model.GROUND_MODELS`) has one
leg per link, whose state the caller owns as a ``legs`` array (:func:`new_legs`: each foot
and whether it stands).  :func:`touchdown_into` decides the stance from the wave's phase at
the start of each step and puts a foot down at its link's centre of mass when its stance
begins; stage 1 adds the standing legs' lateral pull.  Without a ``legs`` array (``None``, the
viscous ground) numba compiles the functions without the legs' code, so the viscous body is
computed exactly as before.

:func:`multileg_ros.core.model.accelerations` is the vectorised numpy form of the same
Newton-Euler balance (complex numbers for plane vectors, one banded LAPACK solve over a whole
batch of states): for analysis over many states at once, not the stepping path.
:mod:`multileg_ros.core.dense` is the paper's matrix form.
"""

import math

import numba
import numpy as np

__all__ = ['PHYSICAL_FIELDS', 'WORK_COLUMNS', 'LEG_COLUMNS', 'STANCE_EDGE', 'physical_array',
           'new_workspace', 'new_legs', 'state_derivative', 'in_stance', 'stance_at',
           'touchdown_into',
           'joint_readout_into', 'state_readout_into', 'wave_forces_into', 'held_time',
           'wave_samples_into',
           'accelerations', 'copy_into', 'first_non_finite']

#: Order of the physical parameters in the array the kernel takes.
PHYSICAL_FIELDS = ('mass', 'yaw_inertia', 'link_length', 'spring_stiffness',
                   'damper_coefficient', 'drag_along', 'drag_across', 'leg_stiffness',
                   'leg_damping')

# Columns of the workspace, one row per link (per joint for the joint columns).
COS, SIN, LOAD_X, LOAD_Y, TORQUE = 0, 1, 2, 3, 4
# Inverse of the eliminated diagonal block (symmetric 2x2), eliminated right-hand side, and
# the joint force, for joint j in row j.
PIVOT_XX, PIVOT_XY, PIVOT_YY, ELIM_X, ELIM_Y, FORCE_X, FORCE_Y = 5, 6, 7, 8, 9, 10, 11
WORK_COLUMNS = 12
# Columns of a body's legs array, one row per link: the foot's world position, and 1.0 while
# the leg stands (0.0 while it swings).
FOOT_X, FOOT_Y, STANCE = 0, 1, 2
LEG_COLUMNS = 3
#: A leg whose wave phase is within this fraction of a cycle of a zero crossing swings: the
#: crossings that a step grid hits exactly (step 0.01, period 6, lag 2 pi / 10) are decided
#: the same way at every crossing, not by the round-off of the phase.
STANCE_EDGE = 1e-9

jit = numba.njit(cache=True, nogil=True, error_model='numpy')


def physical_array(params):
    """The kernel's parameter array of a :class:`~multileg_ros.core.model.ChainParameters`.

    Returns
    -------
    numpy.ndarray, shape (9,)
        In the order of :data:`PHYSICAL_FIELDS`.
    """
    physical = np.array([getattr(params, name) for name in PHYSICAL_FIELDS], dtype=np.float64)
    physical.flags.writeable = False
    return physical


def new_workspace(n_links):
    """Scratch memory for one body's evaluations, shape ``(n_links, WORK_COLUMNS)``."""
    return np.empty((n_links, WORK_COLUMNS))


def new_legs(n_links, feet=None, stance=None):
    """The legs of one body on the ``stance_legs`` ground, shape ``(n_links, LEG_COLUMNS)``.

    Parameters
    ----------
    feet : array_like, shape (n_links, 2), optional
        Foot positions (world frame); default: none placed.
    stance : array_like of bool, shape (n_links,), optional
        Which legs already stand on those feet; default: none (every leg that stands at the
        first step puts its foot down there).
    """
    legs = np.zeros((n_links, LEG_COLUMNS))
    if feet is not None:
        legs[:, FOOT_X:FOOT_Y + 1] = feet
    if stance is not None:
        legs[:, STANCE] = np.asarray(stance, dtype=bool)
    return legs


@jit
def state_derivative(state, forces, physical, work, out, legs):
    """``d/dt [q, qd] = [qd, q_ddot]`` of one body, written to ``out``.

    The four stages run in sequence in this one function: numba compiles one function of
    them in half the time of five that call each other, which a first start pays.

    Parameters
    ----------
    state : ndarray, shape (2 (N+2),)
        ``[q, qd]``: ``q = [x_h, y_h, theta_1 ... theta_N]`` and its rates.
    forces : ndarray, shape (N,)
        Leg force on each link's COM along its axis, pointing forward.
    physical : ndarray, shape (9,)
        :func:`physical_array`.
    work : ndarray, shape (N, WORK_COLUMNS)
        Scratch memory (:func:`new_workspace`).
    out : ndarray, shape (2 (N+2),)
        May not be ``state``.
    legs : ndarray, shape (N, LEG_COLUMNS), or None
        The legs (:func:`new_legs`), held: a standing leg pulls its link's COM ``r_i``
        toward its foot ``p_i`` across the link, ``-(k_leg (r_i - p_i) . n_i + d_leg
        v_i . n_i) n_i`` with ``n_i`` the lateral unit vector.  ``None``: the viscous
        ground alone.
    """
    n_coordinates = state.shape[0] // 2
    n_links = n_coordinates - 2
    q = state[:n_coordinates]
    qd = state[n_coordinates:]
    acceleration = out[n_coordinates:]
    for i in range(n_coordinates):
        out[i] = qd[i]
    inv_mass = 1.0 / physical[0]
    inv_inertia = 1.0 / physical[1]
    length = physical[2]
    half = 0.5 * length
    stiffness = physical[3]
    damping = physical[4]
    drag_along = physical[5]
    drag_across = physical[6]
    if legs is not None:
        leg_stiffness = physical[7]
        leg_damping = physical[8]
        front_x = q[0]  # the front end of link i
        front_y = q[1]

    # Stage 1, head to tail: axes, COM velocities and the external force on each link (world
    # frame).  The load on link i is its leg force f_i along the axis minus the anisotropic
    # drag of its COM velocity: c_x along the axis, c_y across it; a standing leg adds its
    # pull across the axis.
    front_vx = qd[0]  # velocity of the front end of link i, the head point for link 1
    front_vy = qd[1]
    for i in range(n_links):
        cos_t = math.cos(q[2 + i])
        sin_t = math.sin(q[2 + i])
        omega = qd[2 + i]
        # COM = front end - (l/2) t, and dt/dtheta = n = (-sin, cos).
        com_vx = front_vx + half * omega * sin_t
        com_vy = front_vy - half * omega * cos_t
        along = cos_t * com_vx + sin_t * com_vy
        across = cos_t * com_vy - sin_t * com_vx
        force_along = forces[i] - drag_along * along
        force_across = -drag_across * across
        if legs is not None:
            if legs[i, STANCE] != 0.0:
                offset = (cos_t * (front_y - half * sin_t - legs[i, FOOT_Y])
                          - sin_t * (front_x - half * cos_t - legs[i, FOOT_X]))
                force_across -= leg_stiffness * offset + leg_damping * across
            front_x -= length * cos_t
            front_y -= length * sin_t
        work[i, COS] = cos_t
        work[i, SIN] = sin_t
        work[i, LOAD_X] = force_along * cos_t - force_across * sin_t
        work[i, LOAD_Y] = force_along * sin_t + force_across * cos_t
        front_vx += length * omega * sin_t
        front_vy -= length * omega * cos_t

    # Stage 2: net torque of the joint springs and dampers on each link.  Joint j (between
    # links j and j+1) pulls phi_j = theta_j - theta_{j+1} back with k phi_j + d phi_dot_j:
    # on link j it acts as -(k phi_j + d phi_dot_j), on link j+1 as the opposite.
    behind = 0.0  # torque of the joint in front of link i on link i-1
    for i in range(n_links):
        if i < n_links - 1:
            ahead = (stiffness * (q[3 + i] - q[2 + i]) + damping * (qd[3 + i] - qd[2 + i]))
        else:
            ahead = 0.0
        work[i, TORQUE] = ahead - behind
        behind = ahead

    # Stage 3: the joint forces lambda_j (link j+1 on link j at joint j).  Differentiating
    # the joint constraints twice and eliminating the link accelerations gives
    # sum_k A_jk lambda_k = b_j with 2x2 blocks, symmetric positive definite:
    #   A_jj = 2/m + w (P_j + P_{j+1}),  A_j,j+1 = A_j+1,j = U_j = -1/m + w P_{j+1},
    # with w = (l/2)^2 / I and P_i = n_i n_i^T the projector on link i's lateral axis;
    #   b_j = g_j + g_{j+1} + (F_{j+1} - F_j) / m,  g_i = (l/2) (tau_i / I n_i - omega_i^2 t_i)
    # and F_i the load of stage 1.  Forward sweep (joint 1 to N-1):
    # S_j = A_jj - U_{j-1} S_{j-1}^{-1} U_{j-1} and y_j = b_j - U_{j-1} S_{j-1}^{-1} y_{j-1},
    # storing S_j^{-1} and y_j; back sweep (N-1 to 1): lambda_j = S_j^{-1} (y_j - U_j
    # lambda_{j+1}).
    n_joints = n_links - 1
    weight = half * half * inv_inertia
    z_x = 0.0  # S_{j-1}^{-1} y_{j-1}
    z_y = 0.0
    # S_{j-1}^{-1}, symmetric
    inv_xx = 0.0
    inv_xy = 0.0
    inv_yy = 0.0
    for j in range(n_joints):
        cos_a, sin_a = work[j, COS], work[j, SIN]
        cos_b, sin_b = work[j + 1, COS], work[j + 1, SIN]
        omega_a, omega_b = qd[2 + j], qd[3 + j]
        alpha_a = work[j, TORQUE] * inv_inertia
        alpha_b = work[j + 1, TORQUE] * inv_inertia
        rhs_x = (half * (-alpha_a * sin_a - omega_a * omega_a * cos_a
                         - alpha_b * sin_b - omega_b * omega_b * cos_b)
                 + inv_mass * (work[j + 1, LOAD_X] - work[j, LOAD_X]))
        rhs_y = (half * (alpha_a * cos_a - omega_a * omega_a * sin_a
                         + alpha_b * cos_b - omega_b * omega_b * sin_b)
                 + inv_mass * (work[j + 1, LOAD_Y] - work[j, LOAD_Y]))
        diag_xx = 2.0 * inv_mass + weight * (sin_a * sin_a + sin_b * sin_b)
        diag_yy = 2.0 * inv_mass + weight * (cos_a * cos_a + cos_b * cos_b)
        diag_xy = -weight * (sin_a * cos_a + sin_b * cos_b)
        if j > 0:
            # U_{j-1} couples joints j-1 and j through link j (row j of the workspace).
            u_xx = weight * sin_a * sin_a - inv_mass
            u_yy = weight * cos_a * cos_a - inv_mass
            u_xy = -weight * sin_a * cos_a
            # M = S^{-1} U, then S_j = A_jj - U M and y_j = b_j - U z.
            m_xx = inv_xx * u_xx + inv_xy * u_xy
            m_xy = inv_xx * u_xy + inv_xy * u_yy
            m_yx = inv_xy * u_xx + inv_yy * u_xy
            m_yy = inv_xy * u_xy + inv_yy * u_yy
            diag_xx -= u_xx * m_xx + u_xy * m_yx
            diag_xy -= u_xx * m_xy + u_xy * m_yy
            diag_yy -= u_xy * m_xy + u_yy * m_yy
            rhs_x -= u_xx * z_x + u_xy * z_y
            rhs_y -= u_xy * z_x + u_yy * z_y
        inv_det = 1.0 / (diag_xx * diag_yy - diag_xy * diag_xy)
        inv_xx = diag_yy * inv_det
        inv_xy = -diag_xy * inv_det
        inv_yy = diag_xx * inv_det
        work[j, PIVOT_XX] = inv_xx
        work[j, PIVOT_XY] = inv_xy
        work[j, PIVOT_YY] = inv_yy
        work[j, ELIM_X] = rhs_x
        work[j, ELIM_Y] = rhs_y
        z_x = inv_xx * rhs_x + inv_xy * rhs_y
        z_y = inv_xy * rhs_x + inv_yy * rhs_y
    force_x = 0.0  # lambda_{j+1}
    force_y = 0.0
    for j in range(n_joints - 1, -1, -1):
        rest_x = work[j, ELIM_X]
        rest_y = work[j, ELIM_Y]
        if j < n_joints - 1:
            cos_b, sin_b = work[j + 1, COS], work[j + 1, SIN]
            u_xx = weight * sin_b * sin_b - inv_mass
            u_yy = weight * cos_b * cos_b - inv_mass
            u_xy = -weight * sin_b * cos_b
            rest_x -= u_xx * force_x + u_xy * force_y
            rest_y -= u_xy * force_x + u_yy * force_y
        force_x = work[j, PIVOT_XX] * rest_x + work[j, PIVOT_XY] * rest_y
        force_y = work[j, PIVOT_XY] * rest_x + work[j, PIVOT_YY] * rest_y
        work[j, FORCE_X] = force_x
        work[j, FORCE_Y] = force_y

    # Stage 4: q_ddot from each link's Newton-Euler equations and the joint forces:
    # I theta_ddot_i = tau_i - (l/2) n_i . (lambda_i + lambda_{i-1}); the head point
    # accelerates as link 1's COM plus (l/2) (theta_ddot_1 n_1 - omega_1^2 t_1).
    front_x = 0.0  # lambda_{i-1}: zero at the head
    front_y = 0.0
    for i in range(n_links):
        if i < n_links - 1:
            rear_x = work[i, FORCE_X]
            rear_y = work[i, FORCE_Y]
        else:
            rear_x = 0.0
            rear_y = 0.0
        cos_t = work[i, COS]
        sin_t = work[i, SIN]
        lateral = cos_t * (rear_y + front_y) - sin_t * (rear_x + front_x)
        acceleration[2 + i] = inv_inertia * (work[i, TORQUE] - half * lateral)
        front_x = rear_x
        front_y = rear_y
    cos_t = work[0, COS]
    sin_t = work[0, SIN]
    omega_sq = qd[2] * qd[2]
    alpha = acceleration[2]
    acceleration[0] = (inv_mass * (work[0, LOAD_X] + work[0, FORCE_X])
                       - half * (alpha * sin_t + omega_sq * cos_t))
    acceleration[1] = (inv_mass * (work[0, LOAD_Y] + work[0, FORCE_Y])
                       + half * (alpha * cos_t - omega_sq * sin_t))


@jit
def in_stance(wave, time, link):
    """Whether the leg of link ``link`` (1 = head) stands at ``time``: while its force wave
    is above its mean, ``sin(2 pi t / T + link lag) > 0`` (``wave`` as for
    :func:`wave_forces_into`; its period and lag alone count), a crossing itself (within
    :data:`STANCE_EDGE` of a cycle) a swing."""
    cycles = time / wave[2] + link * wave[3] / (2.0 * math.pi)
    cycles -= math.floor(cycles)
    return STANCE_EDGE < cycles < 0.5 - STANCE_EDGE


def stance_at(wave, time, n_links):
    """Which of the ``n_links`` legs stand at ``time`` under ``wave`` (:func:`in_stance`),
    a bool array."""
    wave = np.asarray(wave, dtype=np.float64)
    return np.array([in_stance(wave, float(time), link) for link in range(1, n_links + 1)])


@jit
def touchdown_into(state, physical, wave, time, legs):
    """The stance of every leg at ``time``, written to ``legs``; a leg whose stance begins
    puts its foot at its link's centre of mass in ``state``.

    Called at the start of each step, whose evaluations then hold ``legs``; calling it again
    at the same time and state changes nothing.

    Parameters
    ----------
    state : ndarray, shape (2 (N+2),)
    physical : ndarray, shape (9,)
    wave : ndarray, shape (4,)
        The wave whose phase decides the stance (:func:`in_stance`).
    time : float
    legs : ndarray, shape (N, LEG_COLUMNS)
    """
    half = 0.5 * physical[2]
    length = physical[2]
    front_x = state[0]
    front_y = state[1]
    for i in range(legs.shape[0]):
        cos_t = math.cos(state[2 + i])
        sin_t = math.sin(state[2 + i])
        standing = in_stance(wave, time, i + 1)
        if standing and legs[i, STANCE] == 0.0:
            legs[i, FOOT_X] = front_x - half * cos_t
            legs[i, FOOT_Y] = front_y - half * sin_t
        legs[i, STANCE] = 1.0 if standing else 0.0
        front_x -= length * cos_t
        front_y -= length * sin_t


@jit
def joint_readout_into(state, physical, angles, rates, torques):
    """What a joint sensor reads, written to ``angles``, ``rates`` and ``torques``.

    The arithmetic of :func:`multileg_ros.core.model.joint_angles`,
    :func:`~multileg_ros.core.model.joint_velocities` and
    :func:`~multileg_ros.core.model.joint_torques`, without their temporaries.

    Parameters
    ----------
    state : ndarray, shape (2 (N+2),)
        ``[q, qd]``.
    physical : ndarray, shape (9,)
        :func:`physical_array`.
    angles, rates, torques : ndarray, shape (N-1,)
        Joint angles ``phi_j = theta_j - theta_{j+1}`` [rad], their rates [rad/s] and the
        spring and damper torque ``-(k phi_j + d phi_dot_j)`` [N m].
    """
    n_coordinates = state.shape[0] // 2
    stiffness = physical[3]
    damping = physical[4]
    for j in range(n_coordinates - 3):
        angle = state[2 + j] - state[3 + j]
        rate = state[n_coordinates + 2 + j] - state[n_coordinates + 3 + j]
        angles[j] = angle
        rates[j] = rate
        torques[j] = -(stiffness * angle + damping * rate)


@jit
def state_readout_into(state, physical, angles, rates, torques, position, orientation, linear,
                       angular):
    """What sim_node publishes of a state, written in place: the joints as
    :func:`joint_readout_into` writes them, and the head as head_pose and head_twist carry it.

    Parameters
    ----------
    state, physical, angles, rates, torques
        As :func:`joint_readout_into` takes them.
    position : ndarray, shape (3,)
        ``[:2]``: the head point ``(x, y)`` [m].
    orientation : ndarray, shape (4,)
        ``[2:]``: the planar quaternion ``(z, w)`` of the head link's yaw
        (:func:`multileg_ros.core.model.planar_quaternion`).
    linear, angular : ndarray, shape (3,)
        ``linear[:2]``: the head point's velocity [m/s]; ``angular[2]``: the head link's yaw
        rate [rad/s].

    The other entries are left as they are.
    """
    joint_readout_into(state, physical, angles, rates, torques)
    n_coordinates = state.shape[0] // 2
    position[0] = state[0]
    position[1] = state[1]
    orientation[2] = math.sin(0.5 * state[2])
    orientation[3] = math.cos(0.5 * state[2])
    linear[0] = state[n_coordinates]
    linear[1] = state[n_coordinates + 1]
    angular[2] = state[n_coordinates + 2]


@jit
def wave_forces_into(wave, time, out):
    """``f_i = a sin(2 pi t / T + i lag) + b`` for links i = 1 ... N, written to ``out``.

    ``wave`` is ``[a, b, T, lag]`` (amplitude, offset, period, phase lag per link).
    """
    amplitude, offset, period, lag = wave[0], wave[1], wave[2], wave[3]
    phase = 2.0 * math.pi * time / period
    for i in range(out.shape[0]):
        out[i] = amplitude * math.sin(phase + (i + 1) * lag) + offset


@jit
def held_time(time, hold):
    """The zero-order hold: the last sampling instant ``k * hold`` at or before ``time``
    (``hold`` 0: ``time`` itself, the wave followed continuously)."""
    if hold > 0.0:
        return math.floor(time / hold + 1e-9) * hold
    return time


@jit
def wave_samples_into(waves, times, hold, out):
    """The forces of each wave at each of ``times``, held over ``hold`` as the integrators
    hold them: ``out[s, b]`` is wave ``b`` at ``times[s]``.

    Parameters
    ----------
    waves : ndarray, shape (B, 4)
        ``[a, b, T, lag]`` per wave (:func:`wave_forces_into`).
    times : ndarray, shape (S,)
    hold : float
        As for :func:`held_time`.
    out : ndarray, shape (S, B, N)
    """
    for body in range(waves.shape[0]):
        for sample in range(times.shape[0]):
            wave_forces_into(waves[body], held_time(times[sample], hold), out[sample, body])


@jit
def copy_into(source, out):
    """``out[:] = source`` for 1-D arrays of one length, as a loop.

    An array assignment costs numba about a second to compile (broadcasting, overlap checks);
    this loop a tenth of that.
    """
    for i in range(source.shape[0]):
        out[i] = source[i]


@jit
def first_non_finite(values):
    """Index of the first entry that is NaN or infinite, or -1."""
    for i in range(values.shape[0]):
        if not math.isfinite(values[i]):
            return i
    return -1


def accelerations(q, qd, forces, params, out=None, work=None, legs=None):
    """``q_ddot`` of one body from Python: :func:`state_derivative` with its arrays made.

    Parameters
    ----------
    q, qd : array_like, shape (N+2,)
    forces : array_like, shape (N,) or scalar
    params : multileg_ros.core.model.ChainParameters
    out : ndarray, shape (N+2,), optional
    work : ndarray, optional
        A workspace to reuse between calls (:func:`new_workspace`).
    legs : ndarray, shape (N, LEG_COLUMNS), optional
        The legs of a ``stance_legs`` body (:func:`new_legs`); ``None``: the viscous ground.

    Returns
    -------
    numpy.ndarray, shape (N+2,)
    """
    n_links = params.n_links
    forces = np.asarray(forces, dtype=np.float64)
    if forces.ndim == 0:
        forces = np.full(n_links, float(forces))
    state = np.concatenate((np.asarray(q, dtype=np.float64), np.asarray(qd, dtype=np.float64)))
    derivative = np.empty_like(state)
    work = new_workspace(n_links) if work is None else work
    state_derivative(state, forces, params.physical, work, derivative,
                     None if legs is None else np.ascontiguousarray(legs, dtype=np.float64))
    if out is None:
        return derivative[n_links + 2:]
    out[:] = derivative[n_links + 2:]
    return out
