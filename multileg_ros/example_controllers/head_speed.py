"""A head-speed controller: the paper's direct wave, its offset set by a PI law on the head
speed averaged over the last wave period."""

import math

import numba
import numpy as np

from multileg_ros.core.controllers import Controller

# internal = [integral of the error, samples in the window, next slot, window sum, window...]
_INTEGRAL, _COUNT, _SLOT, _SUM, _WINDOW = range(5)


def window_length(period, command_period):
    """Command instants in one wave period: the speeds the average runs over."""
    return max(1, int(round(period / command_period)))


@numba.njit(cache=True, nogil=True)
def head_speed_pi(time, q, qd, parameters, internal, forces):
    """The compiled form of :class:`HeadSpeedPI` (arguments as its Python form's)."""
    (target, proportional, integral_gain, amplitude, period, lag, initial_offset,
     command_period) = parameters[0], parameters[1], parameters[2], parameters[3], \
        parameters[4], parameters[5], parameters[6], parameters[7]
    speed = math.hypot(qd[0], qd[1])
    window = internal[_WINDOW:]
    slot = int(internal[_SLOT])
    if internal[_COUNT] < window.shape[0]:
        internal[_COUNT] += 1.0
    else:
        internal[_SUM] -= window[slot]
    window[slot] = speed
    internal[_SUM] += speed
    internal[_SLOT] = (slot + 1) % window.shape[0]
    error = target - internal[_SUM] / internal[_COUNT]
    internal[_INTEGRAL] += error * command_period
    offset = initial_offset + proportional * error + integral_gain * internal[_INTEGRAL]
    phase = 2.0 * math.pi * time / period
    for i in range(forces.shape[0]):
        forces[i] = amplitude * math.sin(phase + (i + 1) * lag) + offset
    return 0


class HeadSpeedPI(Controller):
    """Holds the head speed at ``target_speed`` with the direct wave of the paper, adjusting
    the wave's offset: ``offset = initial_offset + Kp e + Ki integral(e)``, where ``e`` is the
    target less the head speed averaged over the last wave period (the undulation's own
    ripple averages out)."""

    command_period = 0.05
    parameters = {'target_speed': 1.8, 'proportional_gain': 0.5, 'integral_gain': 0.2,
                  'amplitude': 1.1, 'period': 6.0, 'phase_lag': 2 * math.pi / 10,
                  'initial_offset': 1.1}
    compiled_command = head_speed_pi

    def reset(self):
        self.integral = 0.0
        self.speeds = []          # the last wave period's head speeds
        self.speed_sum = 0.0

    def command(self, t, state):
        if len(self.speeds) == window_length(self.period, self.command_period):
            self.speed_sum -= self.speeds.pop(0)
        self.speeds.append(state.head_speed)
        self.speed_sum += state.head_speed
        error = self.target_speed - self.speed_sum / len(self.speeds)
        self.integral += error * self.command_period
        offset = (self.initial_offset + self.proportional_gain * error
                  + self.integral_gain * self.integral)
        phase = 2.0 * math.pi * t / self.period
        return [self.amplitude * math.sin(phase + (i + 1) * self.phase_lag) + offset
                for i in range(self.n_links)]

    def parameter_array(self):
        return np.append(super().parameter_array(), self.command_period)

    def initial_internal(self):
        return np.zeros(_WINDOW + window_length(self.period, self.command_period))
