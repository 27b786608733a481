"""Message <-> array conversion for the nodes, in one place.

Times are integer nanoseconds throughout; the frames follow REP-105 (``odom`` world frame).
Each ``*_msg`` function builds a message, or refills the one given as ``msg``: a publisher
that sends at a high rate keeps one message per topic (``publish`` copies it at once), and
float arrays go in as ``array('d')``, which the message setters take without checking every
element.
"""

from array import array
import math

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from multileg_ros.core.controllers import BodyState
from multileg_ros.core.simulator import validate_forces
from multileg_ros.ros.stamps import planar_quaternion, split_time_ns, time_ns_of, yaw_of

__all__ = ['WORLD_FRAME', 'float_array', 'time_msg', 'time_ns_of', 'clock_msg',
           'joint_state_msg', 'head_pose_msg', 'yaw_of', 'head_twist_msg', 'forces_msg',
           'forces_from_msg', 'answered_time_ns', 'command_from_serialized',
           'body_markers_msg', 'body_state']

WORLD_FRAME = 'odom'
# The label of a link_forces command's one dimension.
LINKS_LABEL = 'links'


def float_array(values):
    """``array('d')`` of ``values``: what a float64 sequence field takes without checks."""
    return array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def time_msg(time_ns, msg=None):
    """``builtin_interfaces/Time`` from integer nanoseconds."""
    seconds, nanoseconds = split_time_ns(time_ns)
    if msg is None:
        return Time(sec=seconds, nanosec=nanoseconds)
    msg.sec = seconds
    msg.nanosec = nanoseconds
    return msg


def clock_msg(time_ns, msg=None):
    msg = Clock() if msg is None else msg
    time_msg(time_ns, msg.clock)
    return msg


def joint_state_msg(time_ns, names, positions, velocities, efforts, msg=None):
    """``sensor_msgs/JointState`` with parallel name/position/velocity/effort arrays.

    With ``msg`` given, its names are kept when they equal ``names`` already.
    """
    if msg is None:
        msg = JointState()
    if len(msg.name) != len(names) or list(msg.name) != list(names):
        msg.name = list(names)
    time_msg(time_ns, msg.header.stamp)
    msg.position = float_array(positions)
    msg.velocity = float_array(velocities)
    msg.effort = float_array(efforts)
    return msg


def body_state(time, joint_msg, pose_msg, twist_msg):
    """The :class:`~multileg_ros.core.controllers.BodyState` at ``time`` [s] of one stamp's
    ``joint_states``, ``head_pose`` and ``head_twist`` (rclpy's or rosbags' messages)."""
    pose, twist = pose_msg.pose, twist_msg.twist
    return BodyState(time, joint_msg.position, joint_msg.velocity, joint_msg.effort,
                     (pose.position.x, pose.position.y), yaw_of(pose.orientation),
                     (twist.linear.x, twist.linear.y), twist.angular.z)


def head_pose_msg(time_ns, x, y, yaw, frame_id=WORLD_FRAME, msg=None):
    msg = PoseStamped() if msg is None else msg
    time_msg(time_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    msg.pose.orientation.z, msg.pose.orientation.w = planar_quaternion(yaw)
    return msg


def head_twist_msg(time_ns, vx, vy, yaw_rate, frame_id=WORLD_FRAME, msg=None):
    msg = TwistStamped() if msg is None else msg
    time_msg(time_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.twist.linear.x = float(vx)
    msg.twist.linear.y = float(vy)
    msg.twist.angular.z = float(yaw_rate)
    return msg


def forces_msg(forces, msg=None, answers_ns=None):
    """``std_msgs/Float64MultiArray`` of one force per link, head first.

    ``answers_ns``: in lock-step, the /clock time [ns] the command answers, written into the
    dimension's label as ``links@<ns>`` (:func:`answered_time_ns`), so that sim_node can tell
    a late second answer to an earlier tick from the answer it waits for.
    """
    msg = Float64MultiArray() if msg is None else msg
    label = LINKS_LABEL if answers_ns is None else f'{LINKS_LABEL}@{answers_ns}'
    if not msg.layout.dim or msg.layout.dim[0].size != len(forces):
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(forces),
                                              stride=len(forces))]
    else:
        msg.layout.dim[0].label = label
    msg.data = float_array(forces)
    return msg


def answered_time_ns(msg):
    """The /clock time [ns] a ``link_forces`` command answers (:func:`forces_msg`), or
    ``None`` for a command that names none."""
    if msg.layout.dim:
        _, at, time_ns = msg.layout.dim[0].label.partition('@')
        if at and time_ns.isdigit():
            return int(time_ns)
    return None


def forces_from_msg(msg, n_links, max_force=math.inf):
    """Forces of a ``link_forces`` command; raises ``ValueError`` naming what is wrong
    (:func:`multileg_ros.core.simulator.validate_forces`)."""
    return validate_forces(msg.data, n_links, max_force)


def command_from_serialized(raw, n_links, max_force=math.inf):
    """The forces of a serialized ``link_forces`` command (a ``raw=True`` subscription's
    bytes) and the /clock time it answers (:func:`answered_time_ns`).

    Raises
    ------
    ValueError
        When the bytes are no Float64MultiArray, or the forces are wrong (see
        :func:`forces_from_msg`).
    """
    from rclpy.serialization import deserialize_message
    try:
        msg = deserialize_message(raw, Float64MultiArray)
    except Exception as error:  # rmw raises its own kinds on malformed CDR
        raise ValueError(f'not a Float64MultiArray ({str(error).split(",")[0]})') from None
    return forces_from_msg(msg, n_links, max_force), answered_time_ns(msg)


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
