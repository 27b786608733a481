"""Moved: the schedule of a run is :mod:`multileg_ros.core.run_schedule`. This path works until the
0.2.0 release, with a warning."""

import warnings

from multileg_ros.core.run_schedule import (Due, Event, LOCK_STEP_RETRY_WALL, rate_problem,
                                            RunSchedule, steps_per)

__all__ = ['Due', 'Event', 'LOCK_STEP_RETRY_WALL', 'rate_problem', 'RunSchedule',
           'steps_per']

warnings.warn('multileg_ros.core.stepping has moved to '
              'multileg_ros.core.run_schedule',
              DeprecationWarning, stacklevel=2)
