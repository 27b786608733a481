"""Stamps and planar orientations as the messages carry them, as numbers.

Duck-typed on the fields (``sec`` and ``nanosec`` of a time, ``z`` and ``w`` of a planar
quaternion), so that the nodes (rclpy's messages) and bag reading (rosbags' messages, no ROS
needed) share one arithmetic.  Times are integer nanoseconds.
"""

from multileg_ros.core.model import planar_quaternion, yaw_of_quaternion

__all__ = ['NANOSECONDS', 'time_ns_of', 'split_time_ns', 'yaw_of', 'planar_quaternion']

NANOSECONDS = 1_000_000_000


def time_ns_of(stamp):
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def split_time_ns(time_ns):
    """``(sec, nanosec)`` of integer nanoseconds, as a ``builtin_interfaces/Time`` holds them."""
    return divmod(int(time_ns), NANOSECONDS)


def yaw_of(orientation):
    """Yaw [rad] of a planar quaternion (a rotation about z)."""
    return yaw_of_quaternion(orientation.z, orientation.w)
