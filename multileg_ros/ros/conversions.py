"""Message <-> array conversion for the nodes, in one place.

Times are integer nanoseconds throughout; the frames follow REP-105 (``odom`` world frame).
"""

import math

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from multileg_ros.core.simulator import validate_forces

WORLD_FRAME = 'odom'
NANOSECONDS = 1_000_000_000


def time_msg(time_ns):
    """``builtin_interfaces/Time`` from integer nanoseconds."""
    seconds, nanoseconds = divmod(int(time_ns), NANOSECONDS)
    return Time(sec=seconds, nanosec=nanoseconds)


def time_ns_of(stamp):
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def clock_msg(time_ns):
    return Clock(clock=time_msg(time_ns))


def joint_state_msg(time_ns, names, positions, velocities, efforts):
    """``sensor_msgs/JointState`` with parallel name/position/velocity/effort arrays."""
    msg = JointState()
    msg.header.stamp = time_msg(time_ns)
    msg.name = list(names)
    msg.position = np.asarray(positions, dtype=float).tolist()
    msg.velocity = np.asarray(velocities, dtype=float).tolist()
    msg.effort = np.asarray(efforts, dtype=float).tolist()
    return msg


def head_pose_msg(time_ns, x, y, yaw, frame_id=WORLD_FRAME):
    msg = PoseStamped()
    msg.header.stamp = time_msg(time_ns)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    msg.pose.orientation.z = math.sin(0.5 * yaw)
    msg.pose.orientation.w = math.cos(0.5 * yaw)
    return msg


def yaw_of(orientation):
    """Yaw [rad] of a planar quaternion."""
    return 2.0 * math.atan2(orientation.z, orientation.w)


def head_twist_msg(time_ns, vx, vy, yaw_rate, frame_id=WORLD_FRAME):
    msg = TwistStamped()
    msg.header.stamp = time_msg(time_ns)
    msg.header.frame_id = frame_id
    msg.twist.linear.x = float(vx)
    msg.twist.linear.y = float(vy)
    msg.twist.angular.z = float(yaw_rate)
    return msg


def forces_msg(forces):
    """``std_msgs/Float64MultiArray`` of one force per link, head first."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='links', size=len(forces), stride=len(forces))]
    msg.data = np.asarray(forces, dtype=float).tolist()
    return msg


def forces_from_msg(msg, n_links):
    """Forces of a ``link_forces`` command; raises ``ValueError`` naming what is wrong."""
    return validate_forces(msg.data, n_links)


def body_markers_msg(time_ns, endpoints, frame_id=WORLD_FRAME, width=0.1):
    """``visualization_msgs/MarkerArray``: the body as a line strip and the joints as spheres."""
    points = [Point(x=float(x), y=float(y)) for x, y in endpoints]
    stamp = time_msg(time_ns)
    body = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns='body', id=0, points=points)
    body.scale.x = width
    body.color = ColorRGBA(r=0.8, g=0.4, b=0.1, a=1.0)
    joints = Marker(type=Marker.SPHERE_LIST, action=Marker.ADD, ns='joints', id=1,
                    points=points)
    joints.scale.x = joints.scale.y = joints.scale.z = 2.0 * width
    joints.color = ColorRGBA(r=0.2, g=0.2, b=0.2, a=1.0)
    for marker in (body, joints):
        marker.header.stamp = stamp
        marker.header.frame_id = frame_id
        marker.pose.orientation.w = 1.0
    return MarkerArray(markers=[body, joints])
