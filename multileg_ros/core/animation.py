"""Moved: the moving pictures of a run (Pillow, ffmpeg) are :mod:`multileg_ros.animation`,
outside the core.  This path works until the 0.2.0 release, with a warning."""

import warnings

from multileg_ros.animation import (AnimationError, BodyAnimation, FFMPEG_HINT, find_ffmpeg,
                                    Frame, FORCE_STYLES, View)

__all__ = ['AnimationError', 'BodyAnimation', 'Frame', 'FORCE_STYLES', 'View', 'find_ffmpeg',
           'FFMPEG_HINT']

warnings.warn('multileg_ros.core.animation has moved to multileg_ros.animation',
              DeprecationWarning, stacklevel=2)
