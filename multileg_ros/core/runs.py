"""Moved: the result of a run is in :mod:`multileg_ros.core.results`. This path works until the
0.2.0 release, with a warning."""

import warnings

from multileg_ros.core.results import Outcome, RunFailed, SimulationResult

__all__ = ['Outcome', 'RunFailed', 'SimulationResult']

warnings.warn('multileg_ros.core.runs has moved to '
              'multileg_ros.core.results',
              DeprecationWarning, stacklevel=2)
