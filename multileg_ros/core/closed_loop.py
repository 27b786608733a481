"""Moved: a closed loop's Floquet analysis is in :mod:`multileg_ros.core.floquet`. This path works
until the 0.2.0 release, with a warning."""

import warnings

from multileg_ros.core.floquet import closed_loop_floquet, FloquetResult

__all__ = ['closed_loop_floquet', 'FloquetResult']

warnings.warn('multileg_ros.core.closed_loop has moved to '
              'multileg_ros.core.floquet',
              DeprecationWarning, stacklevel=2)
