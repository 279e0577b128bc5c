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
The nodes' high-rate outputs as serialized CDR, and ``tape_path`` read from its bytes.

``Publisher.publish`` takes a message's serialized bytes as well as the message: bytes skip
rclpy's Python-to-C conversion and the serializer, and here also building the Python
message (a ``nav_msgs/Path`` is one ``PoseStamped`` with its own ``Header`` per pose:
~0.4 ms for 30 poses, bench/bench_rclpy_costs.py). The bytes are XCDR1 little endian, the
layout rmw writes, with zero padding; a subscriber gets the same message as from the
message built by ``nodes.messages`` (test/test_cdr_messages.py decodes both).
"""
from __future__ import annotations

import math
import struct
from typing import Any, Callable, Optional, Sequence

from nav_msgs.msg import Path
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Range

from visionpf_ros.core.viz.scene import ARROW
from visionpf_ros.nodes import messages

ENCAPSULATION_LE = b"\x00\x01\x00\x00"  # CDR, little endian (the encapsulation header)
_PAD = bytes(8)
_STAMP = struct.Struct("<iI")
_UINT32 = struct.Struct("<I")
_POSE = struct.Struct("<7d")    # geometry_msgs/Pose: position x y z, orientation x y z w
_FROM_POSE = struct.Struct("<3d")  # a pose's position x, y, z (tape_path reads x, y)
_QUATERNION_ZW = struct.Struct("<2d")


def cdr_string(text: str) -> bytes:
    """Return a CDR string: uint32 length with the NUL, the UTF-8 bytes, NUL (unaligned end)."""
    raw = text.encode()
    return _UINT32.pack(len(raw) + 1) + raw + b"\0"


def _padding(offset: int, alignment: int) -> bytes:
    """Return the zeros that align ``offset`` (from after the encapsulation) to ``alignment``."""
    return _PAD[:-offset % alignment]


# ---- tape_path (nav_msgs/Path) --------------------------------------------------------------
def tape_path_cdr(stamp: Any, path_xyyaw: np.ndarray, frame_id: str = "base_link") -> bytes:
    """
    Return ``messages.tape_path_msg``'s message serialized: ``stamp`` (a Time), (N, 3) poses.

    Every pose has the path's header; orientation (0, 0, sin(yaw / 2), cos(yaw / 2)).
    """
    header = _STAMP.pack(stamp.sec, stamp.nanosec) + cdr_string(frame_id)
    n = len(path_xyyaw)
    parts = [ENCAPSULATION_LE, header]
    offset = len(header)
    parts.append(_padding(offset, 4))
    offset += -offset % 4
    parts.append(_UINT32.pack(n))
    offset += 4
    sin, cos = math.sin, math.cos
    for x, y, yaw in path_xyyaw.tolist() if n else ():
        # each pose starts 4-aligned (its header's int32): only the doubles need padding
        pad = -(offset + len(header)) % 8
        parts += (header, _PAD[:pad],
                  _POSE.pack(x, y, 0.0, 0.0, 0.0, sin(0.5 * yaw), cos(0.5 * yaw)))
        offset += len(header) + pad + _POSE.size
    return b"".join(parts)


def tape_path_of_cdr(data: bytes) -> Optional[tuple[int, int, np.ndarray]]:
    """
    Return (sec, nanosec, (N, 3) x, y, yaw) of a serialized ``tape_path``; None: not read here.

    None for what this reader does not read (big-endian CDR, a torn message): the caller
    decodes those with rclpy. yaw = 2 atan2(z, w), as ``messages.tape_path_of``.
    """
    if data[:4] != ENCAPSULATION_LE:
        return None
    try:
        body = memoryview(data)[4:]
        sec, nanosec = _STAMP.unpack_from(body, 0)
        offset = 8
        offset += 4 + _UINT32.unpack_from(body, offset)[0]
        offset += -offset % 4
        n = _UINT32.unpack_from(body, offset)[0]
        offset += 4
        poses = []
        atan2 = math.atan2
        for _ in range(n):
            offset += -offset % 4 + 8  # the pose's stamp
            offset += 4 + _UINT32.unpack_from(body, offset)[0]  # its frame_id
            offset += -offset % 8
            x, y, _z = _FROM_POSE.unpack_from(body, offset)
            z, w = _QUATERNION_ZW.unpack_from(body, offset + 40)
            poses.append((x, y, 2.0 * atan2(z, w)))
            offset += _POSE.size
    except struct.error:
        return None
    return sec, nanosec, np.array(poses, dtype=float).reshape(-1, 3)


def subscribe_tape_path(node: Any, topic: str, callback: Callable[[int, int, np.ndarray], None],
                        qos: Any = 10) -> Any:
    """
    Subscribe ``topic`` (nav_msgs/Path) raw; ``callback(sec, nanosec, poses)`` for each.

    The poses as ``messages.tape_path_of`` reads them, from the bytes; rclpy's decoder for
    what :func:`tape_path_of_cdr` does not read.
    """
    def on_data(data: bytes) -> None:
        read = tape_path_of_cdr(data)
        if read is None:
            msg = deserialize_message(data, Path)
            read = msg.header.stamp.sec, msg.header.stamp.nanosec, messages.tape_path_of(msg)
        callback(*read)

    return node.create_subscription(Path, topic, on_data, qos, raw=True)


# ---- line_features (geometry_msgs/PointStamped) and tape_end (sensor_msgs/Range) -----------
_XYZ = struct.Struct("<3d")
_RANGE = struct.Struct("<5f")  # field_of_view, min_range, max_range, range, variance


def _header_cdr(header: Any) -> bytes:
    """Return std_msgs/Header serialized (after the encapsulation, at offset 0)."""
    return _STAMP.pack(header.stamp.sec, header.stamp.nanosec) + cdr_string(header.frame_id)


def line_features_cdr(header: Any, rho: float, theta: float, confidence: float) -> bytes:
    """Return ``messages.line_features_msg``'s message serialized: point (rho, theta, conf)."""
    head = _header_cdr(header)
    return b"".join((ENCAPSULATION_LE, head, _padding(len(head), 8),
                     _XYZ.pack(rho, theta, confidence)))


def tape_end_cdr(header: Any, distance: float, visible: float) -> bytes:
    """Return ``messages.tape_end_msg``'s message serialized (float32 fields, as rclpy's)."""
    head = _header_cdr(header) + struct.pack("<B", Range.INFRARED)
    return b"".join((ENCAPSULATION_LE, head, _padding(len(head), 4),
                     _RANGE.pack(0.0, 0.0, float(visible), float(distance), 0.0)))


# ---- wheel_torques (std_msgs/Float64MultiArray) and controller/state (JointState) ----------
_TORQUES_PREFIX = ENCAPSULATION_LE + bytes(8) + _UINT32.pack(2) + bytes(4)  # no dims, offset 0
_TWO_DOUBLES = struct.Struct("<2d")


def torques_cdr(tau_left: float, tau_right: float) -> bytes:
    """Return ``messages.torques_msg``'s message serialized: data [tau_left, tau_right]."""
    return _TORQUES_PREFIX + _TWO_DOUBLES.pack(tau_left, tau_right)


class StateCdr:
    """``messages.state_msg``'s message serialized, its names and empty frame_id built once."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        middle = bytearray(cdr_string(""))  # frame_id, after the 8-byte stamp
        offset = 8 + len(middle)
        middle += _padding(offset, 4) + _UINT32.pack(len(self.names))
        for name in self.names:
            middle += _padding(8 + len(middle), 4) + cdr_string(name)
        middle += _padding(8 + len(middle), 4) + _UINT32.pack(len(self.names))
        middle += _padding(8 + len(middle), 8)
        self._middle = bytes(middle)
        self._positions = struct.Struct(f"<{len(self.names)}d")
        self._tail = bytes(8)  # velocity and effort: empty (8-aligned after the doubles)

    def serialize(self, sec: int, nanosec: int, values: dict[str, float]) -> bytes:
        """Return the state at ``sec``, ``nanosec``: position[i] = values[names[i]] or NaN."""
        get, nan = values.get, math.nan
        positions = self._positions.pack(*[float(get(k, nan)) for k in self.names])
        return b"".join((ENCAPSULATION_LE, _STAMP.pack(sec, nanosec), self._middle, positions,
                         self._tail))


# ---- the debug image (sensor_msgs/Image) ----------------------------------------------------
def image_cdr(header: Any, image: np.ndarray, encoding: str) -> bytes:
    """Return a sensor_msgs/Image of ``image`` (H x W [x C] uint8) with ``header``, serialized."""
    image = np.ascontiguousarray(image)
    height, width = image.shape[:2]
    step = image.strides[0]
    head = bytearray(_STAMP.pack(header.stamp.sec, header.stamp.nanosec)
                     + cdr_string(header.frame_id))
    head += _padding(len(head), 4) + struct.pack("<II", height, width)
    head += cdr_string(encoding)
    head += b"\0" + _padding(len(head) + 1, 4) + struct.pack("<II", step, image.nbytes)
    return b"".join((ENCAPSULATION_LE, head, image.data))


# ---- the visualizer's markers (visualization_msgs/MarkerArray) ------------------------------
_POINT = struct.Struct("<3d")
_ARROW, _LINE_STRIP, _ADD, _DELETE = 0, 4, 0, 2  # visualization_msgs/Marker constants


def point_cdr(p: Sequence[float]) -> bytes:
    """Return a geometry_msgs/Point (x, y, z) serialized (8-aligned, no padding inside)."""
    return _POINT.pack(p[0], p[1], p[2])


class _Writer:
    """XCDR1 little-endian writer; alignment counted from after the encapsulation."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def pack(self, alignment: int, fmt: str, *values: Any) -> None:
        self.buf += _PAD[:-len(self.buf) % alignment]
        self.buf += struct.pack(fmt, *values)

    def string(self, text: str) -> None:
        self.buf += _PAD[:-len(self.buf) % 4]
        self.buf += cdr_string(text)


def marker_array_cdr(shapes: Sequence[tuple[Any, Optional[list[bytes]]]], frame_id: str,
                     stamp: Any) -> bytes:
    """
    Return the MarkerArray of ``messages.marker_msg(shape, frame_id, stamp)`` per shape.

    ``shapes``: (``core.viz.scene.Shape``, its points as :func:`point_cdr` bytes or None to
    convert them here).
    """
    w = _Writer()
    w.pack(4, "<I", len(shapes))
    for shape, points in shapes:
        w.pack(4, "<iI", stamp.sec, stamp.nanosec)
        w.string(frame_id)
        w.string(shape.ns)
        if not shape.points:  # a DELETE: type, scale and colour zero
            w.pack(4, "<3i", 0, _ARROW, _DELETE)
            w.pack(8, "<10d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
            w.pack(4, "<4f", 0.0, 0.0, 0.0, 0.0)
            points = []
        else:
            arrow = shape.kind == ARROW
            wd = shape.width
            w.pack(4, "<3i", 0, _ARROW if arrow else _LINE_STRIP, _ADD)
            w.pack(8, "<10d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, wd,
                   2.5 * wd if arrow else 0.0, 3.0 * wd if arrow else 0.0)
            w.pack(4, "<4f", *shape.color)
            if points is None:
                points = [_POINT.pack(float(x), float(y), float(z)) for x, y, z in shape.points]
        w.pack(4, "<iI?", 0, 0, False)  # lifetime 0, frame_locked false
        w.pack(4, "<I", len(points))
        if points:
            w.buf += _PAD[:-len(w.buf) % 8]
            w.buf += b"".join(points)
        w.pack(4, "<I", 0)  # colors
        w.string("")        # texture_resource
        w.pack(4, "<iI", 0, 0)  # texture: sensor_msgs/CompressedImage, empty
        w.string("")
        w.string("")
        w.pack(4, "<I", 0)
        w.pack(4, "<I", 0)  # uv_coordinates
        w.string("")        # text
        w.string("")        # mesh_resource
        w.string("")        # mesh_file: filename, data
        w.pack(4, "<I", 0)
        w.pack(1, "<?", False)  # mesh_use_embedded_materials
    return ENCAPSULATION_LE + bytes(w.buf)
