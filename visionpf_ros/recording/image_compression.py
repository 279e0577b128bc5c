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
Record-time image compression: CDR sensor_msgs/Image -> CDR sensor_msgs/CompressedImage (no rclpy).

The recorder subscribes a raw image topic ``T`` and stores it as ``T/compressed`` (type
``sensor_msgs/msg/CompressedImage``, image_transport's name and format, see
``visionpf_ros.core.vision.image_codec``), as ``ros2 bag record`` of a robot's
``image_raw/compressed`` would. The CDR is read and written here directly (XCDR1, little or
big endian as the message came): the header is copied byte for byte, only the pixels are
compressed, so the conversion costs the encoder and one copy.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Callable, Optional

from visionpf_ros.core.vision import image_codec

IMAGE_TYPE = "sensor_msgs/msg/Image"
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"
COMPRESSED_SUFFIX = "/compressed"  # image_transport's topic for the compressed transport
IMAGE_FORMATS = ("png", "jpeg", "raw")  # the recorder's image_format choices
JPEG_QUALITY = 80  # the recorder's default: the camera's sensor noise makes more cost size


def _align(offset: int, n: int = 4) -> int:
    return (offset + n - 1) // n * n


@dataclass(frozen=True)
class CdrImage:
    """A CDR Image split where the recorder needs it (offsets past the 4-byte encapsulation)."""

    encapsulation: bytes
    header: bytes  # stamp and frame_id as serialized, from offset 0
    image: image_codec.RawImage


def parse_image(cdr: bytes) -> CdrImage:
    """Split a CDR sensor_msgs/Image; ValueError if it is not one."""
    if len(cdr) < 4 or cdr[0] != 0 or cdr[1] not in (0, 1):
        raise ValueError("not a CDR message (unknown encapsulation)")
    endian = "<" if cdr[1] == 1 else ">"
    body = memoryview(cdr)[4:]
    u32 = struct.Struct(endian + "I")

    def string_at(offset: int) -> tuple[str, int]:
        offset = _align(offset)
        (n,) = u32.unpack_from(body, offset)
        start = offset + 4
        if n == 0 or start + n > len(body):
            raise ValueError("truncated CDR string")
        return bytes(body[start:start + n - 1]).decode("utf-8"), start + n

    try:
        _, header_end = string_at(8)  # stamp.sec, stamp.nanosec, then frame_id
        offset = _align(header_end)
        height, width = struct.unpack_from(endian + "II", body, offset)
        encoding, offset = string_at(offset + 8)
        is_bigendian = body[offset]
        offset = _align(offset + 1)
        step, n = struct.unpack_from(endian + "II", body, offset)
        start = offset + 8
    except struct.error as exc:
        raise ValueError(f"truncated CDR Image: {exc}") from None
    if start + n > len(body):
        raise ValueError(f"truncated CDR Image: {n} data bytes announced, "
                         f"{len(body) - start} present")
    del is_bigendian  # 8-bit encodings only: byte order does not apply
    return CdrImage(bytes(cdr[:4]), bytes(body[:header_end]),
                    image_codec.RawImage(body[start:start + n], width, height, step, encoding))


def compressed_cdr(encapsulation: bytes, header: bytes, fmt: str, data: bytes) -> bytes:
    """Serialize a sensor_msgs/CompressedImage from a serialized header, format and data."""
    endian = "<" if encapsulation[1] == 1 else ">"
    fmt_bytes = fmt.encode("utf-8") + b"\0"
    out = bytearray(encapsulation)
    out += header
    out += b"\0" * (_align(len(header)) - len(header))
    out += struct.pack(endian + "I", len(fmt_bytes)) + fmt_bytes
    body_len = len(out) - 4
    out += b"\0" * (_align(body_len) - body_len)
    out += struct.pack(endian + "I", len(data))
    out += data
    return bytes(out)


def compress_image_cdr(cdr: bytes, fmt: str = "png", jpeg_quality: int = JPEG_QUALITY) -> bytes:
    """Return the CDR CompressedImage of a CDR Image; ValueError (a reason) if it cannot be."""
    parsed = parse_image(cdr)
    raw = parsed.image
    out_format, data = image_codec.encode(raw.data, raw.width, raw.height, raw.step,
                                          raw.encoding, fmt, jpeg_quality=jpeg_quality)
    return compressed_cdr(parsed.encapsulation, parsed.header, out_format, data)


def recorded_as(topic: str, type_name: str, image_format: str) -> tuple[str, str]:
    """(bag topic, bag type) of a subscribed topic: raw images become ``T/compressed``."""
    if image_format == "raw" or type_name != IMAGE_TYPE:
        return topic, type_name
    return topic + COMPRESSED_SUFFIX, COMPRESSED_TYPE


def converter(type_name: str, image_format: str, jpeg_quality: int = JPEG_QUALITY
              ) -> Optional[Callable[[bytes], bytes]]:
    """Return the writer-thread conversion of one subscribed type, None if stored as it came."""
    if image_format == "raw" or type_name != IMAGE_TYPE:
        return None
    return lambda cdr: compress_image_cdr(cdr, image_format, jpeg_quality)
