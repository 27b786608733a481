"""Message <-> array conversion for the nodes, in one place.

Times are integer nanoseconds throughout; the frames follow REP-105 (``odom`` world frame).
Each ``*_msg`` function builds a message, or refills the one given as ``msg``: a publisher
that sends at a high rate keeps one message per topic (``publish`` copies it at once), and
float arrays go in as ``array('d')``, which the message setters take without checking every
element.
"""

from array import array
import functools
import math
import struct

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from multileg_ros.core.controllers import BodyState
from multileg_ros.core.model import validate_forces
from multileg_ros.ros.stamps import planar_quaternion, split_time_ns, time_ns_of, yaw_of

__all__ = ['WORLD_FRAME', 'float_array', 'time_msg', 'time_ns_of', 'clock_msg',
           'joint_state_msg', 'head_pose_msg', 'yaw_of', 'head_twist_msg', 'forces_msg',
           'forces_from_msg', 'answered_time_ns', 'command_from_serialized',
           'body_markers_msg', 'body_state', 'SerializedMessage', 'joint_state_serializer',
           'body_markers_serializer', 'body_markers_bytes', 'head_pose_serializer',
           'head_pose_bytes', 'head_twist_serializer', 'head_twist_bytes', 'clock_serializer',
           'head_transform_serializer', 'head_transform_bytes', 'HeadPathSerializer']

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
    return _answered_time_ns(msg.layout.dim[0].label if msg.layout.dim else None)


def _answered_time_ns(label):
    if label is not None:
        _, at, time_ns = label.partition('@')
        if at and time_ns.isdigit():
            return int(time_ns)
    return None


def forces_from_msg(msg, n_links, max_force=math.inf):
    """Forces of a ``link_forces`` command; raises ``ValueError`` naming what is wrong
    (:func:`multileg_ros.core.model.validate_forces`)."""
    return validate_forces(msg.data, n_links, max_force)


def command_from_serialized(raw, n_links, max_force=math.inf):
    """The forces of a serialized ``link_forces`` command (a ``raw=True`` subscription's
    bytes) and the /clock time it answers (:func:`answered_time_ns`).

    The bytes of a little-endian Float64MultiArray are read where they lie
    (``read_float64_multi_array``); any others go through rclpy's deserializer, which
    names what is wrong with them.

    Raises
    ------
    ValueError
        When the bytes are no Float64MultiArray, or the forces are wrong (see
        :func:`forces_from_msg`).
    """
    read = read_float64_multi_array(raw)
    if read is not None:
        data, label = read
        return validate_forces(data, n_links, max_force), _answered_time_ns(label)
    from rclpy.serialization import deserialize_message
    try:
        msg = deserialize_message(raw, Float64MultiArray)
    except Exception as error:  # rmw raises its own kinds on malformed CDR
        raise ValueError(f'not a Float64MultiArray ({str(error).split(",")[0]})') from None
    return forces_from_msg(msg, n_links, max_force), answered_time_ns(msg)


def clock_time_ns_from_serialized(raw):
    """The time [ns] of a serialized ``rosgraph_msgs/Clock`` (a ``raw=True`` subscription's
    bytes): read where it lies in little-endian CDR (``sec``, ``nanosec`` after the 4-byte
    header), else deserialized."""
    if len(raw) >= 12 and raw[0] == 0 and raw[1] == 1:
        seconds, nanoseconds = _CLOCK.unpack_from(raw, 4)
        return seconds * 1_000_000_000 + nanoseconds
    from rclpy.serialization import deserialize_message
    return time_ns_of(deserialize_message(raw, Clock).clock)


_CLOCK = struct.Struct('<iI')
_UINT32 = struct.Struct('<I')
_MAX_DIMENSIONS = 64


def read_float64_multi_array(raw):
    """``(data, label of the first dimension or None)`` of the CDR bytes of a
    ``std_msgs/Float64MultiArray``, read where they lie (``data`` a view of the bytes), or
    ``None`` where the bytes are not that message in little-endian CDR, which the
    deserializer then decides about.

    The layout, each field aligned to its size from the end of the 4-byte encapsulation
    header: the number of dimensions; per dimension its label (length with the closing NUL,
    the UTF-8 bytes, the NUL), size and stride; ``data_offset``; the number of doubles, then
    the doubles.
    """
    size = len(raw)
    if size < 20 or raw[0] != 0 or raw[1] != 1:
        return None
    n_dims = _UINT32.unpack_from(raw, 4)[0]
    if n_dims > _MAX_DIMENSIONS:
        return None
    position, label = 8, None
    for dimension in range(n_dims):
        if position + 4 > size:
            return None
        length = _UINT32.unpack_from(raw, position)[0]
        position += 4
        end = position + length
        if length == 0 or end > size or raw[end - 1] != 0:
            return None
        if dimension == 0:
            try:
                label = bytes(raw[position:end - 1]).decode('utf-8')
            except UnicodeDecodeError:
                return None
        position = 4 + -(-(end - 4) // 4) * 4 + 8  # aligned, then size and stride
    position += 4  # data_offset
    if position + 4 > size:
        return None
    count = _UINT32.unpack_from(raw, position)[0]
    position += 4
    if count:
        position = 4 + -(-(position - 4) // 8) * 8
    if position + 8 * count > size:
        return None
    return np.frombuffer(raw, '<f8', count, position), label


@functools.lru_cache(maxsize=None)
def _running_typestore():
    """rosbags' type store of the running distribution, built once per process (a node
    serializes several templates at start)."""
    from rosbags.typesys import get_typestore
    from multileg_ros.ros.distributions import bag_format, running_distribution
    return get_typestore(bag_format(running_distribution()).typestore)


def canonical_bytes(data, message_type):
    """The bytes the publish path sends for the message that ``data`` (rclpy's
    ``serialize_message``) holds: serialized again by rosbags, whose bytes are those a bag
    records (``serialize_message`` leaves the padding, and at times a few bytes past the end,
    as it finds the memory).  Checked to hold the same message.

    Raises
    ------
    RuntimeError
        When rosbags' definition of the type is not the running distribution's.
    """
    from rclpy.serialization import deserialize_message
    from multileg_ros.ros.interfaces import type_name
    store = _running_typestore()
    name = type_name(message_type)
    message = None
    for end in range(len(data), max(4, len(data) - 64), -1):
        try:
            message = store.deserialize_cdr(data[:end], name)
            break
        except Exception:  # rosbags' SerdeError (or IndexError) on a length that misfits
            continue
    if message is None:
        raise RuntimeError(f'rosbags cannot read the serialization of {name}')
    canonical = bytes(store.serialize_cdr(message, name))
    if deserialize_message(canonical, message_type) != deserialize_message(data, message_type):
        raise RuntimeError(f'the serialization of {name} by rosbags is not rclpy\'s')
    return canonical


class SerializedMessage:
    """A message serialized once by rclpy, whose stamps and float arrays are rewritten in the
    bytes for each publish: the bytes rclpy would serialize for the same values, without a
    Python object per element (a body of 1000 links has 2997 joint values and 2002 marker
    points per state).

    Parameters
    ----------
    template : message
        With every array at its final length.  Its stamps and arrays are found by filling
        them with marker values and looking for those in the serialized bytes.
    stamps : list of callables
        ``stamp(msg)``: each ``builtin_interfaces/Time`` of the message to rewrite.
    arrays : dict
        ``{name: (set_marker, width)}``: ``set_marker(msg, values)`` writes ``values`` (a
        float array of ``length * width``) into the template where the array ``name`` goes;
        in the bytes the array is then ``length`` rows of ``width`` doubles.
    """

    def __init__(self, template, stamps, arrays):
        from rclpy.serialization import serialize_message
        for index, stamp in enumerate(stamps):
            stamp(template).sec, stamp(template).nanosec = 0x5EC0_0000 + index, 0x0DEC_0000
        markers = {}
        for number, (name, (set_marker, width)) in enumerate(arrays.items()):
            length = set_marker(template, None)
            values = (np.arange(length * width) + 1.0) * (1.0 + 2.0 ** -40) + 1e6 * (number + 1)
            set_marker(template, values)
            markers[name] = (values, width)
        self.template = canonical_bytes(serialize_message(template), type(template))
        order = '<' if self.template[1] == 1 else '>'
        if np.dtype(f'{order}f8') != np.dtype(np.float64):
            raise RuntimeError('the serialized template is not in the byte order of this host')
        self.stamp_offsets = [self._find(np.array([0x5EC0_0000 + index, 0x0DEC_0000],
                                                  dtype=np.uint32), 'a stamp')
                              for index in range(len(stamps))]
        self.array_offsets = {}
        for name, (values, width) in markers.items():
            offset = self._find(values, name) if len(values) else 0
            self.array_offsets[name] = (offset, len(values) // width, width)
        self._buffer = bytearray(self.template)
        self._stamps = [np.frombuffer(self._buffer, np.uint32, 2, offset)
                        for offset in self.stamp_offsets]
        self._arrays = {}
        for name, (offset, length, width) in self.array_offsets.items():
            view = np.frombuffer(self._buffer, np.float64, length * width, offset)
            view[:] = 0.0
            self._arrays[name] = view.reshape(length, width) if width > 1 else view

    def _find(self, values, what):
        offset = self.template.find(values.tobytes())
        if offset < 0 or self.template.find(values.tobytes(), offset + 1) >= 0:
            raise RuntimeError(f'{what} is not once in the serialized template')
        return offset

    def field(self, name):
        """The array ``name`` in the message's bytes, ``(length, width)`` or ``(length,)``
        for width 1, zero until written: what is written to it goes into the next
        :meth:`stamped` bytes."""
        return self._arrays[name]

    def fields(self):
        """Every array, as :meth:`field` gives it, in the order of the ``arrays`` given."""
        return tuple(self._arrays.values())

    def stamped(self, time_ns):
        """The message's bytes with every stamp at ``time_ns`` and its arrays as they are."""
        seconds, nanoseconds = split_time_ns(time_ns)
        for stamp in self._stamps:
            stamp[0], stamp[1] = seconds & 0xFFFFFFFF, nanoseconds
        return bytes(self._buffer)

    def fill(self, time_ns, **arrays):
        """The message's bytes with every stamp at ``time_ns`` and the ``arrays`` (by name,
        each of the field's size) in place; an array not given keeps its last values."""
        for name, values in arrays.items():
            view = self._arrays[name]
            if view.size:
                view.reshape(-1)[:] = np.asarray(values, dtype=float).reshape(-1)
        return self.stamped(time_ns)


def joint_state_serializer(names, fields=('position', 'velocity', 'effort')):
    """A :class:`SerializedMessage` of ``sensor_msgs/JointState`` for ``names``, filled with
    the arrays ``fields`` (each as long as ``names``; the others stay empty): the bytes of
    :func:`joint_state_msg`."""
    count = len(names)
    template = JointState(name=list(names))

    def field(name):
        def set_marker(msg, values):
            if values is not None:
                setattr(msg, name, float_array(values))
            return count
        return set_marker

    return SerializedMessage(template, [lambda msg: msg.header.stamp],
                             {name: (field(name), 1) for name in fields})


def _field_setter(path, count):
    """``set_marker`` of :class:`SerializedMessage` for ``count`` doubles of the fields
    ``path`` (e.g. ``('pose', 'position', ('x', 'y', 'z'))``)."""
    *parents, names = path

    def set_marker(msg, values):
        if values is not None:
            target = msg
            for parent in parents:
                target = getattr(target, parent)
            for name, value in zip(names, values):
                setattr(target, name, float(value))
        return count
    return set_marker


def head_pose_serializer(frame_id=WORLD_FRAME):
    """A :class:`SerializedMessage` of ``head_pose_msg``: fill it with ``pose``, the
    position and orientation ``(x, y, 0, 0, 0, z, w)``."""
    template = PoseStamped()
    template.header.frame_id = frame_id
    return SerializedMessage(template, [lambda msg: msg.header.stamp], {
        'position': (_field_setter(('pose', 'position', ('x', 'y', 'z')), 3), 1),
        'orientation': (_field_setter(('pose', 'orientation', ('x', 'y', 'z', 'w')), 4), 1)})


def head_pose_bytes(serializer, time_ns, x, y, yaw):
    """The bytes of ``head_pose_msg`` from its :func:`head_pose_serializer`."""
    position, orientation = serializer.field('position'), serializer.field('orientation')
    position[0], position[1] = x, y
    orientation[2], orientation[3] = planar_quaternion(yaw)
    return serializer.stamped(time_ns)


def head_twist_serializer(frame_id=WORLD_FRAME):
    """A :class:`SerializedMessage` of ``head_twist_msg``: fill it with ``linear`` and
    ``angular`` (3 each)."""
    template = TwistStamped()
    template.header.frame_id = frame_id
    return SerializedMessage(template, [lambda msg: msg.header.stamp], {
        'linear': (_field_setter(('twist', 'linear', ('x', 'y', 'z')), 3), 1),
        'angular': (_field_setter(('twist', 'angular', ('x', 'y', 'z')), 3), 1)})


def head_twist_bytes(serializer, time_ns, vx, vy, yaw_rate):
    """The bytes of ``head_twist_msg`` from its :func:`head_twist_serializer`."""
    linear = serializer.field('linear')
    linear[0], linear[1] = vx, vy
    serializer.field('angular')[2] = yaw_rate
    return serializer.stamped(time_ns)


def head_transform_serializer(frame_id=WORLD_FRAME, child_frame_id='link1'):
    """A :class:`SerializedMessage` of a ``tf2_msgs/TFMessage`` of one transform,
    ``frame_id`` to ``child_frame_id``: fill it with ``transform``, the translation and
    rotation ``(x, y, z, qx, qy, qz, qw)``."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    transform = TransformStamped(child_frame_id=child_frame_id)
    transform.header.frame_id = frame_id
    template = TFMessage(transforms=[transform])

    def set_marker(msg, values):
        if values is not None:
            moved = msg.transforms[0].transform
            (moved.translation.x, moved.translation.y, moved.translation.z, moved.rotation.x,
             moved.rotation.y, moved.rotation.z, moved.rotation.w) = map(float, values)
        return 7
    return SerializedMessage(template, [lambda msg: msg.transforms[0].header.stamp],
                             {'transform': (set_marker, 1)})


def head_transform_bytes(serializer, time_ns, x, y, yaw):
    """The bytes of the transform to the head link's frame from its
    :func:`head_transform_serializer`: the pose of ``head_pose_msg``."""
    transform = serializer.field('transform')
    transform[0], transform[1] = x, y
    transform[5], transform[6] = planar_quaternion(yaw)
    return serializer.stamped(time_ns)


class HeadPathSerializer:
    """``nav_msgs/Path`` of the head's last ``n_poses`` poses, oldest first, serialized once
    and rewritten in its bytes for each publish (:class:`SerializedMessage`, for poses that
    lie at a fixed stride between their headers).

    Until the run has as many poses, the oldest repeats (the path starts as one point).
    :meth:`add` records a pose in a ring of ``n_poses``; only :meth:`serialized` writes them
    into the bytes (a path that no reader takes costs a pose per marker instant, not a
    message).
    """

    def __init__(self, n_poses, frame_id=WORLD_FRAME):
        from nav_msgs.msg import Path
        from rclpy.serialization import serialize_message
        if n_poses < 2:
            raise ValueError(f'a head path needs at least 2 poses, got {n_poses}')
        template = Path()
        template.header.frame_id = frame_id
        template.header.stamp.sec, template.header.stamp.nanosec = 0x5EC0_0000, 0x0DEC_0000
        for index in range(2):
            pose = PoseStamped()
            pose.header.frame_id = frame_id
            pose.header.stamp.sec, pose.header.stamp.nanosec = 0x5EC1_0000 + index, 0x0DEC_0001
            (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z,
             pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
             pose.pose.orientation.w) = self._marker_pose(index)
            template.poses.append(pose)
        template.poses.extend(PoseStamped(header=template.poses[0].header)
                              for _ in range(n_poses - 2))
        data = canonical_bytes(serialize_message(template), Path)
        stamp, first, second = (
            data.find(np.array(values, dtype=np.uint32).tobytes())
            for values in ([0x5EC0_0000, 0x0DEC_0000], [0x5EC1_0000, 0x0DEC_0001],
                           [0x5EC1_0001, 0x0DEC_0001]))
        pose = data.find(self._marker_pose(0).tobytes())
        stride = second - first
        if min(stamp, first, second, pose) < 0 or stride <= 0:
            raise RuntimeError('the serialized path template has not the expected layout')
        self.n_poses = n_poses
        self._buffer = bytearray(data)
        self._stamp = np.frombuffer(self._buffer, np.uint32, 2, stamp)
        self._stamps = np.ndarray((n_poses, 2), np.uint32, self._buffer, first, (stride, 4))
        self._poses = np.ndarray((n_poses, 7), np.float64, self._buffer, pose, (stride, 8))
        self.stamps_ns = None
        self.poses = np.zeros((n_poses, 7))
        self._newest = 0  # the ring's slot of the newest pose

    @staticmethod
    def _marker_pose(index):
        return (np.arange(7) + 1.0) * (1.0 + 2.0 ** -40) + 1e6 * (index + 1)

    def clear(self):
        """Start the path again (a reset): the next pose is its first."""
        self.stamps_ns = None

    def add(self, time_ns, x, y, yaw):
        """Make the head's pose at ``time_ns`` the path's newest."""
        pose = (x, y, 0.0, 0.0, 0.0, *planar_quaternion(yaw))
        if self.stamps_ns is None:
            self.stamps_ns = np.full(self.n_poses, time_ns, dtype=np.int64)
            self.poses[:] = pose
            self._newest = 0
        else:
            self._newest = (self._newest + 1) % self.n_poses
            self.stamps_ns[self._newest] = time_ns
            self.poses[self._newest] = pose

    def serialized(self):
        """The bytes of the path as :meth:`add` left it, stamped with its newest pose's time
        (``None`` before the first pose)."""
        if self.stamps_ns is None:
            return None
        oldest_first = np.roll(np.arange(self.n_poses), -(self._newest + 1))
        seconds, nanoseconds = np.divmod(self.stamps_ns[oldest_first], 1_000_000_000)
        self._stamps[:, 0] = seconds.astype(np.uint32)
        self._stamps[:, 1] = nanoseconds.astype(np.uint32)
        self._poses[:] = self.poses[oldest_first]
        self._stamp[0], self._stamp[1] = (
            value & 0xFFFFFFFF for value in split_time_ns(self.stamps_ns[self._newest]))
        return bytes(self._buffer)


def clock_serializer():
    """A :class:`SerializedMessage` of ``clock_msg`` (its stamp only)."""
    return SerializedMessage(Clock(), [lambda msg: msg.clock], {})


def body_markers_serializer(n_points, frame_id=WORLD_FRAME, width=0.1):
    """A :class:`SerializedMessage` of :func:`body_markers_msg` for ``n_points`` points: fill
    it with ``points``, ``(n_points, 3)``."""
    template = body_markers_msg(0, np.zeros((n_points, 2)), frame_id, width)
    for marker in template.markers:
        marker.header.stamp = Time()  # one stamp object each, to be told apart

    def points_of(index):
        """The ``set_marker`` of marker ``index``'s points (both markers hold the same)."""
        def set_marker(msg, values):
            if values is not None:
                msg.markers[index].points = [Point(x=x, y=y, z=z)
                                             for x, y, z in np.asarray(values).reshape(-1, 3)]
            return n_points
        return set_marker

    return SerializedMessage(template, [lambda msg: msg.markers[0].header.stamp,
                                        lambda msg: msg.markers[1].header.stamp],
                             {'body': (points_of(0), 3), 'joints': (points_of(1), 3)})


def body_markers_bytes(serializer, time_ns, endpoints):
    """The serialized body markers of ``endpoints`` ``(N+1, 2)`` (z = 0)."""
    body, joints = serializer.field('body'), serializer.field('joints')
    body[:, :2] = endpoints
    joints[:, :2] = endpoints
    return serializer.stamped(time_ns)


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
