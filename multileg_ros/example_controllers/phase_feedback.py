"""A phase-feedback gait: each link's force follows its own oscillator, whose phase the bend of
the body around that link advances or holds back (decentralised control in the manner of
Kano, Ishiguro, Aoi and co-workers)."""

import math

import numba
import numpy as np

from multileg_ros.core.controllers import Controller


@numba.njit(cache=True, nogil=True)
def local_bend_into(q, out):
    """Each link's local joint angle: the mean of the joint angles at its two ends (the one
    joint at the head and at the tail link)."""
    n_links = out.shape[0]
    for i in range(n_links):
        total, count = 0.0, 0
        if i > 0:
            total += q[2 + i - 1] - q[2 + i]
            count += 1
        if i < n_links - 1:
            total += q[2 + i] - q[2 + i + 1]
            count += 1
        out[i] = total / count


@numba.njit(cache=True, nogil=True)
def phase_feedback(time, q, qd, parameters, internal, forces):
    """The compiled form of :class:`PhaseFeedbackGait` (``internal``: the phase shifts, N)."""
    sigma, amplitude, offset, period, lag, command_period = (
        parameters[0], parameters[1], parameters[2], parameters[3], parameters[4],
        parameters[5])
    n_links = forces.shape[0]
    bend = np.empty(n_links)
    local_bend_into(q, bend)
    phase = 2.0 * math.pi * time / period
    for i in range(n_links):
        theta = phase + (i + 1) * lag + internal[i]
        forces[i] = amplitude * math.sin(theta) + offset
        internal[i] += command_period * (-sigma * bend[i] * math.cos(theta))
    return 0


class PhaseFeedbackGait(Controller):
    """``f_i = a sin(theta_i) + b`` with the oscillator phase
    ``theta_i = 2 pi t / T + i lag + psi_i`` and ``d psi_i / dt = -sigma phi_i cos(theta_i)``,
    ``phi_i`` the local joint angle (the mean of the joint angles at link i's ends), advanced
    once per command.  At ``sigma = 0`` it is the open-loop travelling wave of
    :mod:`multileg_ros.core.gaits`, bit for bit (``phase_lag`` > 0: direct, < 0:
    retrograde)."""

    command_period = 0.05
    parameters = {'sigma': 0.0, 'amplitude': 1.1, 'offset': 1.1, 'period': 6.0,
                  'phase_lag': 2 * math.pi / 10}
    compiled_command = phase_feedback

    def reset(self):
        self.phase_shifts = np.zeros(self.n_links)

    def command(self, t, state):
        bend = np.empty(self.n_links)
        local_bend_into(state.q, bend)
        phase = 2.0 * math.pi * t / self.period
        forces = np.empty(self.n_links)
        for i in range(self.n_links):
            theta = phase + (i + 1) * self.phase_lag + self.phase_shifts[i]
            forces[i] = self.amplitude * math.sin(theta) + self.offset
            self.phase_shifts[i] += self.command_period * (
                -self.sigma * bend[i] * math.cos(theta))
        return forces

    def parameter_array(self):
        return np.append(super().parameter_array(), self.command_period)

    def initial_internal(self):
        return np.zeros(self.n_links)
