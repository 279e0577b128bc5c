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
sensor_msgs/CompressedImage payloads as image_transport's ``compressed`` plug-in makes them.

``encode`` turns a raw image buffer (sensor_msgs/Image fields) into (format, bytes);
``decode`` turns (format, bytes) back into a raw buffer. The format string is
compressed_image_transport's: ``"<encoding>; <png|jpeg> compressed <stored encoding>"``, where
colour images are stored as bgr8 (OpenCV's order) and grey ones as mono8, so
``"rgb8; png compressed bgr8"`` decodes back to rgb8. A bare ``"png"`` or ``"jpeg"`` (Foxglove's
spelling) decodes to mono8 or bgr8. PNG is lossless: a png round trip gives the same bytes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

FORMATS = ("png", "jpeg")
PNG_LEVEL = 1  # zlib level: 1 is 3-4x faster than OpenCV's 3 and only a few % larger here
JPEG_QUALITY = 95  # compressed_image_transport's default
_CHANNELS = {"mono8": 1, "8UC1": 1, "rgb8": 3, "bgr8": 3, "8UC3": 3, "rgba8": 4, "bgra8": 4}
ENCODINGS = tuple(_CHANNELS)


class ImageCodecError(ValueError):
    """An image that cannot be compressed, or a payload that cannot be decoded."""


@dataclass(frozen=True)
class RawImage:
    """The fields of a sensor_msgs/Image buffer (no header)."""

    data: bytes
    width: int
    height: int
    step: int
    encoding: str


def pixels_of(data: Any, width: int, height: int, step: int, encoding: str) -> np.ndarray:
    """Return a raw 8-bit buffer as an H x W (x C) array view; ImageCodecError if malformed."""
    channels = _CHANNELS.get(encoding)
    if channels is None:
        raise ImageCodecError(f"cannot compress encoding {encoding!r} "
                              f"(supported: {', '.join(ENCODINGS)})")
    buf = np.frombuffer(data, dtype=np.uint8)
    if width <= 0 or height <= 0 or step < width * channels or buf.size != height * step:
        raise ImageCodecError(f"malformed {encoding} image: {width}x{height}, step {step}, "
                              f"{buf.size} bytes")
    rows = buf.reshape(height, step)[:, :width * channels]
    return rows if channels == 1 else rows.reshape(height, width, channels)


def encode(data: Any, width: int, height: int, step: int, encoding: str, fmt: str = "png",
           png_level: int = PNG_LEVEL, jpeg_quality: int = JPEG_QUALITY) -> tuple[str, bytes]:
    """Compress a raw image buffer: (CompressedImage.format, CompressedImage.data)."""
    if fmt not in FORMATS:
        raise ImageCodecError(f"unknown compressed format {fmt!r} (use {' or '.join(FORMATS)})")
    pixels = pixels_of(data, width, height, step, encoding)
    stored = "mono8" if pixels.ndim == 2 else "bgr8"
    if encoding.startswith("rgb"):
        pixels = cv2.cvtColor(pixels, cv2.COLOR_RGBA2BGR if encoding == "rgba8"
                              else cv2.COLOR_RGB2BGR)
    elif encoding == "bgra8":
        pixels = cv2.cvtColor(pixels, cv2.COLOR_BGRA2BGR)
    params = ([cv2.IMWRITE_PNG_COMPRESSION, int(png_level)] if fmt == "png"
              else [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    ok, out = cv2.imencode(".png" if fmt == "png" else ".jpg", pixels, params)
    if not ok:
        raise ImageCodecError(f"OpenCV could not {fmt}-encode a {width}x{height} {encoding} image")
    return f"{encoding}; {fmt} compressed {stored}", out.tobytes()


def parse_format(fmt: str) -> tuple[str, str]:
    """Return (encoding to restore or '', 'png' | 'jpeg') of a CompressedImage.format."""
    head, _, tail = fmt.partition(";")
    words = (tail if tail else head).lower().split()
    kind = next((w for w in words if w in ("png", "jpeg", "jpg")), "")
    if not kind:
        raise ImageCodecError(f"unsupported CompressedImage format {fmt!r} "
                              "(expected png or jpeg, e.g. 'mono8; png compressed mono8')")
    return (head.strip() if tail else ""), ("jpeg" if kind == "jpg" else kind)


def decode(fmt: str, data: Any) -> RawImage:
    """Decode a CompressedImage (format, data) into a raw mono8 / bgr8 / rgb8 buffer."""
    wanted, _ = parse_format(fmt)
    pixels = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED) \
        if len(data) else None
    if pixels is None:
        raise ImageCodecError(f"CompressedImage ({fmt!r}, {len(data)} bytes) does not decode")
    if pixels.dtype != np.uint8:
        raise ImageCodecError(f"CompressedImage ({fmt!r}) holds {pixels.dtype} pixels, not 8-bit")
    if pixels.ndim == 3 and pixels.shape[2] == 4:
        pixels = cv2.cvtColor(pixels, cv2.COLOR_BGRA2BGR)
    if pixels.ndim == 2:
        encoding = "mono8"
        if wanted and _CHANNELS.get(wanted) != 1:
            pixels, encoding = cv2.cvtColor(pixels, cv2.COLOR_GRAY2BGR), "bgr8"
    elif wanted in ("rgb8", "rgba8"):
        pixels, encoding = cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB), "rgb8"
    else:
        encoding = "bgr8"
    height, width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else 3
    return RawImage(np.ascontiguousarray(pixels).tobytes(), width, height, width * channels,
                    encoding)
