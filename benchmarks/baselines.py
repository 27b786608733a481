"""The plain implementation a competent user writes in an afternoon: the yardstick of every ratio.

Equation (1) in matrix form, written with care: vectorised numpy, the matrix A applied by
matrix products, no diagonal matrices (columns scaled instead), the matrices that do not
depend on the state built once per body, and one ``numpy.linalg.solve`` per evaluation.
It needs numpy and scipy only, nothing of the project, so that the whole-process baseline
(``plain_reproduction.py``) is a script a user could have written.
"""

import numpy as np


class DenseChain:
    """The right-hand side of equation (1) for one body (Table 1 defaults).

    Parameters are the paper's: N links, mass m, yaw inertia I, length l, spring k,
    damper d, drag c_x along and c_y across each link.
    """

    def __init__(self, n_links=10, mass=1.0, yaw_inertia=0.15, link_length=1.0,
                 spring_stiffness=1.0, damper_coefficient=0.5, drag_along=0.5,
                 drag_across=10.0):
        self.n = n_links
        self.m, self.inertia, self.l = mass, yaw_inertia, link_length
        self.k, self.d = spring_stiffness, damper_coefficient
        self.c_x, self.c_y = drag_along, drag_across
        self.a_matrix = np.tril(np.ones((n_links, n_links)), -1) + 0.5 * np.eye(n_links)
        self.j_qx = np.zeros((n_links, n_links + 2))
        self.j_qx[:, 0] = 1.0
        self.j_qy = np.zeros((n_links, n_links + 2))
        self.j_qy[:, 1] = 1.0

    def accelerations(self, q, qd, forces):
        """``q_ddot`` of equation (1): build H and the right-hand side, one solve."""
        n, m, length = self.n, self.m, self.l
        theta, omega = q[2:], qd[2:]
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        a_cos = self.a_matrix * cos_t  # A C_theta: columns scaled
        a_sin = self.a_matrix * sin_t
        j_qx, j_qy = self.j_qx, self.j_qy
        j_qx[:, 2:] = length * a_sin
        j_qy[:, 2:] = -length * a_cos
        h_matrix = m * (j_qx.T @ j_qx + j_qy.T @ j_qy)
        h_matrix[2:, 2:] += self.inertia * np.eye(n)
        omega_sq = omega * omega
        velocity_product = m * length * (j_qx.T @ (a_cos @ omega_sq)
                                         + j_qy.T @ (a_sin @ omega_sq))
        # COM velocities; drag and leg force in the world frame, mapped by J^T.
        v_x, v_y = j_qx @ qd, j_qy @ qd
        along = cos_t * v_x + sin_t * v_y
        across = cos_t * v_y - sin_t * v_x
        push = forces - self.c_x * along
        lateral = -self.c_y * across
        generalised = j_qx.T @ (push * cos_t - lateral * sin_t) + j_qy.T @ (push * sin_t
                                                                             + lateral * cos_t)
        # Springs and dampers: R^T (k phi + d phi_dot) on the link angles, R the differences.
        joint = self.k * (theta[:-1] - theta[1:]) + self.d * (omega[:-1] - omega[1:])
        generalised[2:-1] -= joint
        generalised[3:] += joint
        return np.linalg.solve(h_matrix, generalised - velocity_product)

    def derivative(self, state, forces):
        """``d/dt [q, qd]``."""
        n = self.n + 2
        return np.concatenate((state[n:], self.accelerations(state[:n], state[n:], forces)))


def wave_forces(t, n_links, amplitude, offset, period, phase_lag):
    """``a sin(2 pi t / T + i lag) + b`` for links i = 1 ... N."""
    return amplitude * np.sin(2.0 * np.pi * t / period
                              + np.arange(1, n_links + 1) * phase_lag) + offset


def rk4_run(chain, state, wave, step, n_steps):
    """A plain Python RK4 loop, forces at the stage times; returns the final state."""
    n = chain.n
    for k in range(n_steps):
        t = k * step
        k1 = chain.derivative(state, wave_forces(t, n, *wave))
        k2 = chain.derivative(state + 0.5 * step * k1, wave_forces(t + 0.5 * step, n, *wave))
        k3 = chain.derivative(state + 0.5 * step * k2, wave_forces(t + 0.5 * step, n, *wave))
        k4 = chain.derivative(state + step * k3, wave_forces(t + step, n, *wave))
        state = state + (step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return state


def closed_loop_rk4_run(chain, state, command, command_period, step, t_end):
    """A plain closed loop: every ``command_period`` ask ``command(t, q, qd)`` for the forces,
    hold them over plain RK4 steps; returns the states at the command instants."""
    n = chain.n + 2
    per_command = int(round(command_period / step))
    states = [state]
    for k in range(int(round(t_end / command_period))):
        forces = np.asarray(command(k * command_period, state[:n], state[n:]))
        for _ in range(per_command):
            k1 = chain.derivative(state, forces)
            k2 = chain.derivative(state + 0.5 * step * k1, forces)
            k3 = chain.derivative(state + 0.5 * step * k2, forces)
            k4 = chain.derivative(state + step * k3, forces)
            state = state + (step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        states.append(state)
    return np.array(states)
