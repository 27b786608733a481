"""An independent Lagrangian formulation of the chain, used only by the tests.

Kinematics are written link by link from the geometry; every derivative the Euler-Lagrange
equations need is taken numerically (complex step in q, exact polarisation in q_dot, where
the kinetic energy is quadratic).  Nothing here calls the package's dynamics.
"""

import numpy as np

COMPLEX_STEP = 1e-30


def com_positions(q, p):
    x, y = q[0], q[1]
    positions = []
    for theta in q[2:]:
        positions.append((x - 0.5 * p.link_length * np.cos(theta),
                          y - 0.5 * p.link_length * np.sin(theta)))
        x = x - p.link_length * np.cos(theta)
        y = y - p.link_length * np.sin(theta)
    return positions


def com_velocities(q, qd, p):
    vx, vy = qd[0], qd[1]
    velocities = []
    for theta, omega in zip(q[2:], qd[2:]):
        half = 0.5 * p.link_length * omega
        velocities.append((vx + half * np.sin(theta), vy - half * np.cos(theta)))
        vx = vx + p.link_length * omega * np.sin(theta)
        vy = vy - p.link_length * omega * np.cos(theta)
    return velocities


def kinetic_energy(q, qd, p):
    total = 0.0
    for (vx, vy), omega in zip(com_velocities(q, qd, p), qd[2:]):
        total = total + 0.5 * p.mass * (vx * vx + vy * vy) + 0.5 * p.yaw_inertia * omega ** 2
    return total


def spring_energy(q, p):
    theta = q[2:]
    return 0.5 * p.spring_stiffness * sum((a - b) ** 2 for a, b in zip(theta[:-1], theta[1:]))


def mass_matrix(q, p):
    size = len(q)
    eye = np.eye(size)
    h = np.empty((size, size), dtype=np.result_type(q, float))
    for j in range(size):
        for k in range(size):
            h[j, k] = 0.5 * (kinetic_energy(q, eye[j] + eye[k], p)
                             - kinetic_energy(q, eye[j] - eye[k], p))
    return h


def _complex_gradient(function, x):
    gradient = np.empty(len(x))
    for k in range(len(x)):
        shifted = x.astype(complex)
        shifted[k] += 1j * COMPLEX_STEP
        gradient[k] = np.imag(function(shifted)) / COMPLEX_STEP
    return gradient


def generalised_forces(q, qd, forces, p):
    """Leg forces, drag, spring and damper as generalised forces."""
    size = len(q)
    total = -_complex_gradient(lambda z: spring_energy(z, p), q)
    theta_dot = qd[2:]
    joint_rate = theta_dot[:-1] - theta_dot[1:]
    damper_on_links = np.zeros(len(theta_dot))
    damper_on_links[:-1] -= p.damper_coefficient * joint_rate
    damper_on_links[1:] += p.damper_coefficient * joint_rate
    total[2:] += damper_on_links
    velocities = com_velocities(q, qd, p)
    for i, theta in enumerate(q[2:]):
        jacobian = np.empty((2, size))
        for k in range(size):
            shifted = q.astype(complex)
            shifted[k] += 1j * COMPLEX_STEP
            jacobian[:, k] = np.imag(com_positions(shifted, p)[i]) / COMPLEX_STEP
        axis = np.array([np.cos(theta), np.sin(theta)])
        lateral = np.array([-np.sin(theta), np.cos(theta)])
        v = np.array(velocities[i])
        force = ((forces[i] - p.drag_along * axis @ v) * axis
                 - p.drag_across * (lateral @ v) * lateral)
        total += jacobian.T @ force
    return total


def accelerations(q, qd, forces, p):
    """q_ddot from d/dt dT/dq_dot - dT/dq = Q."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    h = mass_matrix(q, p)
    shifted = q + 1j * COMPLEX_STEP * qd
    h_dot_qd = np.imag(mass_matrix(shifted, p) @ qd) / COMPLEX_STEP
    d_t_d_q = _complex_gradient(lambda z: kinetic_energy(z, qd, p), q)
    rhs = generalised_forces(q, qd, forces, p) + d_t_d_q - h_dot_qd
    return np.linalg.solve(h, rhs)
