"""A stepping simulator of one body, as a node drives it: hold a command, advance, read out.

Pure core (the steps run in the compiled kernel); the node converts messages and calls this.
Time is kept as an integer step count so that stamps are exact multiples of the step.

A body on the ``stance_legs`` ground steps its legs by a stance schedule, the wave whose phase
decides the stance (the gait that sends the commands): at the start of each step, whatever
command is held, as an offline run of that gait with its forces held over each step.
"""


import numpy as np

from multileg_ros.core import integrators, model
from multileg_ros.core.model import coordinate_name, validate_forces
from multileg_ros.core.kernel import (first_non_finite, joint_readout_into, new_legs,
                                      new_workspace, state_readout_into, touchdown_into)
from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.gaits import wave_array
from multileg_ros.core.states import initial_state, require_positive, split_state

__all__ = ['ChainSimulator', 'coordinate_name', 'validate_forces']


class ChainSimulator:
    """One body integrated with fixed RK4 steps under a held force command.

    Parameters
    ----------
    params : multileg_ros.core.model.ChainParameters
    step : float
        Integration step; it must be a whole number of nanoseconds.
    initial_angle, perturbation, seed
        Initial state, as in :func:`multileg_ros.core.states.initial_state`.
    schedule : multileg_ros.core.gaits.WaveGait, optional
        A ``stance_legs`` body's stance schedule (required there, refused elsewhere): leg i
        stands while ``sin(2 pi t / T + i lag) > 0`` with this wave's period ``T`` and signed
        lag (:func:`multileg_ros.core.kernel.in_stance`).

    Raises
    ------
    ValueError
        For a step that is not positive or no whole number of nanoseconds, or a schedule
        missing or given where it does not belong.
    """

    def __init__(self, params, step, initial_angle=DEFAULTS.initial_angle,
                 perturbation=DEFAULTS.perturbation, seed=0, schedule=None):
        require_positive(step=step)
        if params.has_legs and schedule is None:
            raise ValueError('ground_model stance_legs needs a stance schedule: give the gait '
                             'whose wave phase decides the stance (schedule=)')
        if schedule is not None and not params.has_legs:
            raise ValueError('a stance schedule is for ground_model stance_legs; the viscous '
                             'ground has no legs')
        self.params = params
        self._schedule = None if schedule is None else wave_array([schedule])[0]
        self.step_size = float(step)
        self._work = new_workspace(params.n_links)
        self._stages = np.empty((integrators.RK4_STAGES, 2 * params.n_coordinates))
        self.step_ns = int(round(step * 1e9))
        if self.step_ns <= 0 or abs(self.step_ns - step * 1e9) > 1e-3:
            raise ValueError(f'step must be a whole number of nanoseconds, got {step}')
        self.forces = np.zeros(params.n_links)
        self.reset(initial_angle, perturbation, seed)
        # Zero steps and a readout: numba loads the kernel now (compiles it, on a first
        # start), not in the middle of the first steps a node times or publishes.
        self.advance(0)
        self.state_readout(self.joint_readout(), (np.zeros(3), np.zeros(4)),
                           (np.zeros(3), np.zeros(3)))

    def reset(self, initial_angle=None, perturbation=None, seed=None, time=True, state=True):
        """Back to the initial state at time 0 (arguments left ``None`` keep their values);
        ``time``/``state`` ``False``: keep the time, or the state."""
        if initial_angle is not None:
            self.initial_angle = initial_angle
        if perturbation is not None:
            self.perturbation = perturbation
        if seed is not None:
            self.seed = seed
        if state:
            self.state = initial_state(self.params, self.initial_angle, self.perturbation,
                                       self.seed)
            self.failed = False
        if time:
            self.step_index = 0
        self._put_legs_down()

    def place_head(self, x, y, yaw, vx, vy, yaw_rate):
        """Move the body as a whole: the head point to ``(x, y)`` with velocity ``(vx, vy)``,
        the head link's yaw to ``yaw`` [rad] turning at ``yaw_rate`` [rad/s]; every joint
        angle and joint rate kept (the other links turn with the head link); a ``stance_legs``
        body's standing legs put down again where their links now are."""
        values = np.array([x, y, yaw, vx, vy, yaw_rate], dtype=float)
        if not np.all(np.isfinite(values)):
            raise ValueError('the head pose and twist must be finite')
        q, qd = self.q, self.qd
        q[2:] += yaw - q[2]
        qd[2:] += yaw_rate - qd[2]
        q[:2] = x, y
        qd[:2] = vx, vy
        self.failed = False
        self._put_legs_down()

    def _put_legs_down(self):
        """A ``stance_legs`` body's legs afresh: each that stands now puts its foot at its
        link's centre of mass."""
        self.legs = None
        if self.params.has_legs:
            self.legs = new_legs(self.params.n_links)
            touchdown_into(self.state, self.params.physical, self._schedule, self.time,
                           self.legs)

    @property
    def time(self):
        """Simulated time [s]."""
        return self.step_index * self.step_size

    @property
    def time_ns(self):
        """Simulated time as integer nanoseconds."""
        return self.step_index * self.step_ns

    def hold_forces(self, forces):
        """Hold ``forces``, a command that :func:`validate_forces` has passed."""
        self.forces = forces

    def zero_forces(self):
        self.forces = np.zeros(self.params.n_links)

    def advance(self, n_steps=1):
        """Advance ``n_steps`` RK4 steps; ``False`` (and ``failed`` set) on a non-finite state.

        The last finite state is kept when the integration fails.
        """
        if self.failed:
            return False
        forces = self.forces
        if self.legs is None:
            done = integrators.rk4_advance(self.state, forces, forces, forces, self.step_size,
                                           n_steps, self.params.physical, self._work,
                                           self._stages)
        else:
            done = integrators.rk4_advance(self.state, forces, forces, forces, self.step_size,
                                           n_steps, self.params.physical, self._work,
                                           self._stages, self.legs, self._schedule,
                                           self.step_index)
        self.step_index += done
        self.failed = done < n_steps
        return not self.failed

    def failed_coordinate(self):
        """Name of the first coordinate that the failed step made non-finite, or ``None``."""
        if not self.failed:
            return None
        index = first_non_finite(self._stages[-1])
        return coordinate_name(index, self.params.n_links) if index >= 0 else None

    @property
    def q(self):
        return split_state(self.state, self.params)[0]

    @property
    def qd(self):
        return split_state(self.state, self.params)[1]

    def joint_readout(self, out=None):
        """Joint angles [rad], rates [rad/s] and spring + damper torques, each ``(N-1,)``.

        ``out``: three float arrays to write them to (a message's buffer, say), returned.
        """
        if out is None:
            out = tuple(np.empty(self.params.n_links - 1) for _ in range(3))
        joint_readout_into(self.state, self.params.physical, *out)
        return out

    def state_readout(self, joints, head_pose, head_twist):
        """:meth:`joint_readout` into ``joints`` (three arrays), and the head's pose and
        velocity into the arrays of a pose and a twist message, in one compiled call.

        ``head_pose``: ``(position (3,), orientation (4,))``, given the head point ``x, y``
        [m] and the planar quaternion ``z, w`` of the head link's yaw; ``head_twist``:
        ``(linear (3,), angular (3,))``, given the head point's velocity [m/s] and the yaw
        rate [rad/s] about z.  The other entries stay as they are.
        """
        state_readout_into(self.state, self.params.physical, *joints, *head_pose, *head_twist)

    def head_pose(self):
        """Head point and head-link yaw: ``(x, y, yaw)``."""
        q = self.q
        return float(q[0]), float(q[1]), float(q[2])

    def head_velocity(self):
        """Head point velocity and head-link yaw rate: ``(vx, vy, yaw_rate)``."""
        qd = self.qd
        return float(qd[0]), float(qd[1]), float(qd[2])

    def link_endpoints(self):
        """Ends of the links from head to tail, ``(N+1, 2)``."""
        return model.link_endpoints(self.q, self.params)

    def feet(self):
        """A ``stance_legs`` body's feet, ``(N, 2)`` (world frame; a swinging leg's is its
        last), and which legs stand, ``(N,)`` bool, as they stand from now on; ``None`` on
        the viscous ground."""
        if self.legs is None:
            return None
        return self.legs[:, :2].copy(), self.legs[:, 2] > 0.0
