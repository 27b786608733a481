"""Moved: the example controllers are :mod:`multileg_ros.example_controllers`.  This path, and
``multileg_ros.controllers.head_speed:HeadSpeedPI`` style names, work until the 0.2.0 release,
with a warning."""

import warnings

warnings.warn('multileg_ros.controllers has moved to multileg_ros.example_controllers',
              DeprecationWarning, stacklevel=2)
