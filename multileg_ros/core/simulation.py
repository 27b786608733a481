"""Moved: the initial states are in :mod:`multileg_ros.core.states`, and every offline run goes
through :func:`multileg_ros.core.offline.run`. This path works until the 0.2.0 release, with a
warning."""

import warnings

from multileg_ros.core.defaults import DEFAULTS
from multileg_ros.core.offline import run
from multileg_ros.core.results import SimulationResult
from multileg_ros.core.states import initial_state, perturb_joint_angles, sample_times, split_state

PAPER_INITIAL_ANGLE = DEFAULTS.initial_angle

__all__ = ['initial_state', 'perturb_joint_angles', 'sample_times', 'split_state', 'run',
           'SimulationResult', 'PAPER_INITIAL_ANGLE']

warnings.warn('multileg_ros.core.simulation has moved to '
              'multileg_ros.core.states and multileg_ros.core.offline',
              DeprecationWarning, stacklevel=2)
