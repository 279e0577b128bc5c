# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The fields metrics and figures use, read straight from a message's CDR bytes.

``mcap_ros2``'s generic decoder builds every field of every message in Python (about 0.2 ms
per message); these readers take only what ``experiment.bagdata`` uses, with ``struct`` at
known offsets. Each type has two readers giving the same tuple: ``fast`` from the serialized
bytes (little-endian CDR, the encoding rclpy writes) and ``generic`` from a decoded message.
``fields`` uses the fast one and falls back to the generic decoder for anything it does not
read (big-endian CDR, a torn or odd message), so the result never depends on which one ran.

Tuples: ``PointStamped`` (stamp_ns, x, y, z); ``PoseStamped`` (stamp_ns, px, py, pz, qx, qy,
qz, qw); ``JointState`` (stamp_ns, names, positions); ``Float64MultiArray`` (data,);
``Odometry`` (:class:`OdometryFields`: stamp_ns, the pose's 7, the twist's 6, frame_id,
child_frame_id); ``Image`` (:class:`ImageFields`, the pixels a view of the bytes);
``CameraInfo`` (width, height, k, d, distortion_model, binning x, y, roi width, height). The
nodes read their high-rate inputs the same way (``nodes.messages.
subscribe_fields``): a raw take and these reads cost a fraction of rclpy's conversion of
every field into Python objects.
"""
from __future__ import annotations

import struct
from typing import Any, Callable, NamedTuple

_CDR_LE = (b"\x00\x01", b"\x00\x03")  # CDR / PL_CDR little-endian encapsulation ids
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iII")  # sec, nanosec, frame_id length
_XYZ = struct.Struct("<3d")
_POSE = struct.Struct("<7d")
_TWIST = struct.Struct("<6d")
_COVARIANCE = 36 * 8
_U8 = struct.Struct("<B")
_K = struct.Struct("<9d")
_ROI = struct.Struct("<4I")  # x_offset, y_offset, height, width


class NotReadable(ValueError):
    """The fast reader does not read these bytes (the generic decoder will)."""


def _align(pos: int, size: int) -> int:
    """Return ``pos`` (offset after the 4-byte encapsulation header) aligned to ``size``."""
    return pos + (-pos % size)


def _header(data: Any) -> tuple[int, int]:
    """Return (stamp_ns, offset after std_msgs/Header) of a CDR message starting with one."""
    if bytes(data[:2]) not in _CDR_LE:
        raise NotReadable("not little-endian CDR")
    sec, nanosec, frame_len = _unpack(_STAMP, data, 0)
    return sec * 1_000_000_000 + nanosec, 12 + frame_len


def _unpack(layout: struct.Struct, data: Any, pos: int) -> tuple:
    """Unpack ``layout`` at body offset ``pos`` (after the 4-byte encapsulation header)."""
    try:
        return layout.unpack_from(data, 4 + pos)
    except struct.error as exc:
        raise NotReadable(str(exc)) from None


def _u32(data: Any, pos: int) -> tuple[int, int]:
    pos = _align(pos, 4)
    return _unpack(_U32, data, pos)[0], pos + 4


def _float64s(data: Any, pos: int) -> tuple[tuple[float, ...], int]:
    count, pos = _u32(data, pos)
    pos = _align(pos, 8) if count else pos
    return _unpack(struct.Struct(f"<{count}d"), data, pos), pos + 8 * count


def _strings(data: Any, pos: int) -> tuple[tuple[str, ...], int]:
    count, pos = _u32(data, pos)
    out = []
    for _ in range(count):
        size, pos = _u32(data, pos)
        raw = bytes(data[4 + pos:4 + pos + size])
        if len(raw) != size or not raw.endswith(b"\x00"):
            raise NotReadable("torn string")
        out.append(raw[:-1].decode("utf-8"))
        pos += size
    return tuple(out), pos


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def point_stamped(data: Any) -> tuple:
    """Read (stamp_ns, x, y, z) of a geometry_msgs/PointStamped."""
    stamp, pos = _header(data)
    return (stamp, *_unpack(_XYZ, data, _align(pos, 8)))


def point_stamped_generic(msg: Any) -> tuple:
    """Read (stamp_ns, x, y, z) of a decoded geometry_msgs/PointStamped."""
    p = msg.point
    return (_stamp_ns(msg.header), float(p.x), float(p.y), float(p.z))


def pose_stamped(data: Any) -> tuple:
    """Read (stamp_ns, px, py, pz, qx, qy, qz, qw) of a geometry_msgs/PoseStamped."""
    stamp, pos = _header(data)
    return (stamp, *_unpack(_POSE, data, _align(pos, 8)))


def pose_stamped_generic(msg: Any) -> tuple:
    """Read (stamp_ns, px, py, pz, qx, qy, qz, qw) of a decoded geometry_msgs/PoseStamped."""
    p, q = msg.pose.position, msg.pose.orientation
    return (_stamp_ns(msg.header), *(float(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)))


def _string(data: Any, pos: int) -> tuple[str, int]:
    size, pos = _u32(data, pos)
    if size == 0 or len(data) < 4 + pos + size:
        raise NotReadable("torn string")
    return bytes(data[4 + pos:4 + pos + size - 1]).decode(), pos + size


class OdometryFields(NamedTuple):
    """What :func:`odometry` reads; a tuple whose [1:8] are PoseStamped's (x..qw)."""

    stamp_ns: int
    x: float
    y: float
    z: float
    qx: float
    qy: float
    qz: float
    qw: float
    vx: float
    vy: float
    vz: float
    wx: float
    wy: float
    wz: float
    frame_id: str
    child_frame_id: str


def odometry(data: Any) -> OdometryFields:
    """Read :class:`OdometryFields` of a nav_msgs/Odometry."""
    if bytes(data[:2]) not in _CDR_LE:
        raise NotReadable("not little-endian CDR")
    sec, nanosec = _unpack(_STAMP, data, 0)[:2]
    frame_id, pos = _string(data, 8)
    child_frame_id, pos = _string(data, pos)
    pos = _align(pos, 8)
    pose = _unpack(_POSE, data, pos)
    twist = _unpack(_TWIST, data, pos + 7 * 8 + _COVARIANCE)
    return OdometryFields(sec * 1_000_000_000 + nanosec, *pose, *twist, frame_id,
                          child_frame_id)


def odometry_generic(msg: Any) -> OdometryFields:
    """Read :class:`OdometryFields` from a decoded nav_msgs/Odometry."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return OdometryFields(_stamp_ns(msg.header), *(float(x) for x in (
        p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z)),
        str(msg.header.frame_id), str(msg.child_frame_id))


# the last name list read, by alignment: (its CDR bytes, the names); the controller sends
# the same labels every tick, and equal bytes at the same alignment read as the same names
_last_names: dict[int, tuple[bytes, tuple[str, ...]]] = {}


def _names(data: Any, pos: int) -> tuple[tuple[str, ...], int]:
    last = _last_names.get(pos % 8)
    if last is not None and data[4 + pos:4 + pos + len(last[0])] == last[0]:
        return last[1], pos + len(last[0])
    names, end = _strings(data, pos)
    _last_names[pos % 8] = (bytes(data[4 + pos:4 + end]), names)
    return names, end


def joint_state(data: Any) -> tuple:
    """Read (stamp_ns, names, positions) of a sensor_msgs/JointState."""
    stamp, pos = _header(data)
    names, pos = _names(data, pos)
    positions, _ = _float64s(data, pos)
    return (stamp, names, positions)


def joint_state_generic(msg: Any) -> tuple:
    """Read (stamp_ns, names, positions) of a decoded sensor_msgs/JointState."""
    return (_stamp_ns(msg.header), tuple(str(n) for n in msg.name),
            tuple(float(v) for v in msg.position))


def float64_multi_array(data: Any) -> tuple:
    """Read (data,) of a std_msgs/Float64MultiArray."""
    if bytes(data[:2]) not in _CDR_LE:
        raise NotReadable("not little-endian CDR")
    dims, pos = _u32(data, 0)
    for _ in range(dims):  # MultiArrayDimension: label, size, stride
        size, pos = _u32(data, pos)
        pos = _align(pos + size, 4) + 8
    _, pos = _u32(data, pos)  # data_offset
    values, _ = _float64s(data, pos)
    return (values,)


def float64_multi_array_generic(msg: Any) -> tuple:
    """Read (data,) of a decoded std_msgs/Float64MultiArray."""
    return (tuple(float(v) for v in msg.data),)


class ImageFields(NamedTuple):
    """What :func:`image` reads of a sensor_msgs/Image; ``data`` a view of the message's bytes."""

    sec: int
    nanosec: int
    frame_id: str
    height: int
    width: int
    encoding: str
    is_bigendian: bool
    step: int
    data: Any


def image(data: Any) -> ImageFields:
    """Read :class:`ImageFields` of a sensor_msgs/Image (the pixels not copied)."""
    if bytes(data[:2]) not in _CDR_LE:
        raise NotReadable("not little-endian CDR")
    sec, nanosec = _unpack(_STAMP, data, 0)[:2]
    frame_id, pos = _string(data, 8)
    height, pos = _u32(data, pos)
    width, pos = _u32(data, pos)
    encoding, pos = _string(data, pos)
    is_bigendian = _unpack(_U8, data, pos)[0]
    step, pos = _u32(data, pos + 1)
    size, pos = _u32(data, pos)
    if len(data) < 4 + pos + size:
        raise NotReadable("torn data")
    return ImageFields(sec, nanosec, frame_id, height, width, encoding, bool(is_bigendian), step,
                       memoryview(data)[4 + pos:4 + pos + size])


def image_generic(msg: Any) -> ImageFields:
    """Read :class:`ImageFields` of a decoded sensor_msgs/Image."""
    h = msg.header
    return ImageFields(h.stamp.sec, h.stamp.nanosec, h.frame_id, msg.height, msg.width,
                       msg.encoding, bool(msg.is_bigendian), msg.step, msg.data)


def camera_info(data: Any) -> tuple:
    """Read (width, height, k, d, distortion_model, binning x, y, roi width, height)."""
    if bytes(data[:2]) not in _CDR_LE:
        raise NotReadable("not little-endian CDR")
    _, pos = _string(data, 8)  # frame_id
    height, pos = _u32(data, pos)
    width, pos = _u32(data, pos)
    model, pos = _string(data, pos)
    d, pos = _float64s(data, pos)
    pos = _align(pos, 8)
    k = _unpack(_K, data, pos)
    binning_x, pos = _u32(data, pos + (9 + 9 + 12) * 8)  # after k, r and p
    binning_y, pos = _u32(data, pos)
    _x, _y, roi_height, roi_width = _unpack(_ROI, data, pos)
    return (width, height, k, d, model, binning_x, binning_y, roi_width, roi_height)


def camera_info_generic(msg: Any) -> tuple:
    """Read :func:`camera_info`'s tuple of a decoded sensor_msgs/CameraInfo."""
    return (msg.width, msg.height, tuple(msg.k), tuple(msg.d), msg.distortion_model,
            msg.binning_x, msg.binning_y, msg.roi.width, msg.roi.height)


class FieldReader(NamedTuple):
    """The two ways to the same fields of one message type."""

    fast: Callable[[Any], tuple]      # from the CDR bytes; raises NotReadable
    generic: Callable[[Any], tuple]   # from the generic decoder's message


READERS: dict[str, FieldReader] = {
    "geometry_msgs/msg/PointStamped": FieldReader(point_stamped, point_stamped_generic),
    "geometry_msgs/msg/PoseStamped": FieldReader(pose_stamped, pose_stamped_generic),
    "sensor_msgs/msg/JointState": FieldReader(joint_state, joint_state_generic),
    "std_msgs/msg/Float64MultiArray": FieldReader(float64_multi_array,
                                                  float64_multi_array_generic),
    "nav_msgs/msg/Odometry": FieldReader(odometry, odometry_generic),
    "sensor_msgs/msg/Image": FieldReader(image, image_generic),
    "sensor_msgs/msg/CameraInfo": FieldReader(camera_info, camera_info_generic),
}


def fields(type_name: str, data: Any, decode: Callable[[Any], Any]) -> tuple:
    """Return the fields of one message: fast when it can, else ``READERS``' generic reader."""
    reader = READERS[type_name]
    try:
        return reader.fast(data)
    except (NotReadable, UnicodeDecodeError):
        return reader.generic(decode(data))
