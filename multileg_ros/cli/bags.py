"""Moved: :mod:`multileg_ros.cli.analyze`.  This path works until the 0.2.0 release, with a
warning."""

import warnings

from multileg_ros.cli.analyze import *  # noqa: F401,F403

warnings.warn('multileg_ros.cli.bags has moved to multileg_ros.cli.analyze', DeprecationWarning,
              stacklevel=2)
