"""Moved: :mod:`multileg_ros.example_controllers.phase_feedback`.  This path works until the 0.2.0
release, with a warning."""

from multileg_ros.example_controllers.phase_feedback import *  # noqa: F401,F403
