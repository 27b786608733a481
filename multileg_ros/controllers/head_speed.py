"""Moved: :mod:`multileg_ros.example_controllers.head_speed`.  This path works until the 0.2.0
release, with a warning."""

from multileg_ros.example_controllers.head_speed import *  # noqa: F401,F403
