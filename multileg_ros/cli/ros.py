"""Moved: :mod:`multileg_ros.cli.run`.  This path works until the 0.2.0 release, with a
warning."""

import warnings

from multileg_ros.cli.run import *  # noqa: F401,F403

warnings.warn('multileg_ros.cli.ros has moved to multileg_ros.cli.run', DeprecationWarning,
              stacklevel=2)
