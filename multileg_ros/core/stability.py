"""Moved: critical values, modes and the neutral curve are in :mod:`multileg_ros.core.critical`,
the continuation in :mod:`multileg_ros.core.continuation`, the batched leading exponent in
:mod:`multileg_ros.core.floquet`.  This path works for one more release, with a warning."""

import warnings

from multileg_ros.core.continuation import Branch, continuation
from multileg_ros.core.critical import (critical_root, critical_value, critical_values,
                                        CriticalMode, CriticalResult, default_scan,
                                        joint_mode, nearest_to_paper,
                                        observed_mode, require_continuous, Scan, sign_changes,
                                        trace_boundary)
from multileg_ros.core.floquet import leading_floquet

__all__ = ['CriticalMode', 'CriticalResult', 'leading_floquet', 'require_continuous',
           'critical_value', 'critical_values', 'critical_root', 'default_scan', 'Scan',
           'sign_changes', 'trace_boundary', 'continuation', 'Branch', 'joint_mode',
           'nearest_to_paper', 'observed_mode']

warnings.warn('multileg_ros.core.stability has moved to multileg_ros.core.critical and '
              'multileg_ros.core.continuation', DeprecationWarning, stacklevel=2)
