"""Moved: the body a node steps is :mod:`multileg_ros.core.stepped_body`. This path works until the
0.2.0 release, with a warning."""

import warnings

from multileg_ros.core.stepped_body import ChainSimulator, coordinate_name, validate_forces

__all__ = ['ChainSimulator', 'coordinate_name', 'validate_forces']

warnings.warn('multileg_ros.core.simulator has moved to '
              'multileg_ros.core.stepped_body',
              DeprecationWarning, stacklevel=2)
