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

"""ROS image buffers (sensor_msgs/Image fields) -> numpy images the detector reads."""
from __future__ import annotations

import cv2
import numpy as np

from .config import CHANNELS


# ROS sensor_msgs/image_encodings -> (bytes per pixel, channels)
_ENCODINGS = {
    "mono8": (1, 1), "8UC1": (1, 1),
    "bgr8": (3, 3), "rgb8": (3, 3), "8UC3": (3, 3),
    "bgra8": (4, 4), "rgba8": (4, 4),
    "mono16": (2, 1), "16UC1": (2, 1),
    "bayer_rggb8": (1, 1), "bayer_bggr8": (1, 1), "bayer_gbrg8": (1, 1), "bayer_grbg8": (1, 1),
}
# ROS Bayer names -> OpenCV codes (OpenCV names the pattern by the second row; cv_bridge's mapping)
_BAYER_TO_GRAY = {
    "bayer_rggb8": cv2.COLOR_BayerBG2GRAY, "bayer_bggr8": cv2.COLOR_BayerRG2GRAY,
    "bayer_gbrg8": cv2.COLOR_BayerGR2GRAY, "bayer_grbg8": cv2.COLOR_BayerGB2GRAY,
}
SUPPORTED_ENCODINGS = tuple(_ENCODINGS)


class ImageFormatError(ValueError):
    """
    The image buffer cannot be interpreted.

    ``kind`` names the problem (size, encoding, step, length).
    """

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


def image_to_gray(data, width: int, height: int, step: int, encoding: str,
                  is_bigendian: bool = False, channel: str = "gray") -> np.ndarray:
    """
    8-bit grey H x W view/copy of a sensor_msgs/Image-like buffer, honouring ``step``.

    ``channel`` (colour encodings only): "gray" (or "auto") = luma, or one of "red", "green",
    "blue" (a coloured tape whose luma is close to the floor's stands out in one channel).
    Raises ImageFormatError with the reason when the buffer does not describe an image.
    """
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    if width <= 0 or height <= 0:
        raise ImageFormatError(f"zero-sized image ({width}x{height})", "size")
    if encoding not in _ENCODINGS:
        raise ImageFormatError(f"unsupported encoding '{encoding}' "
                               f"(supported: {', '.join(SUPPORTED_ENCODINGS)})", "encoding")
    bpp, channels = _ENCODINGS[encoding]
    if step < width * bpp:
        raise ImageFormatError(
            f"step {step} < width {width} x {bpp} bytes per pixel for {encoding}", "step")
    buf = np.frombuffer(data, dtype=np.uint8)
    if buf.size != height * step:
        raise ImageFormatError(
            f"data length {buf.size} != height {height} x step {step} = {height * step}", "length")
    if bpp == 2:
        if step % 2:
            raise ImageFormatError(f"odd step {step} for 16-bit encoding {encoding}", "step")
        dtype = ">u2" if is_bigendian else "<u2"
        rows = np.frombuffer(data, dtype=dtype).reshape(height, step // 2)
        img16 = rows[:, :width]
        peak = int(img16.max())
        # Scale by the frame's peak: 10/12-bit sensors in 16-bit words keep their contrast.
        return cv2.convertScaleAbs(img16.astype(np.float32), alpha=255.0 / max(peak, 1))
    rows = buf.reshape(height, step)[:, :width * bpp]
    if channels == 1:
        if encoding in _BAYER_TO_GRAY:
            return cv2.cvtColor(np.ascontiguousarray(rows), _BAYER_TO_GRAY[encoding])
        return rows
    img = rows.reshape(height, width, channels)
    if channel not in ("gray", "auto"):
        order = "rgb" if encoding.startswith("rgb") else "bgr"
        return cv2.extractChannel(img, order.index(channel[0]))
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "8UC3": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[encoding]
    return cv2.cvtColor(img, code)


def decode_image(data, width: int, height: int, step: int, encoding: str,
                 is_bigendian: bool = False) -> tuple[np.ndarray, str]:
    """
    (image, channel order) of a sensor_msgs/Image-like buffer.

    Colour encodings give an H x W x 3 view/copy and "rgb" or "bgr" (alpha dropped), every
    other one image_to_gray's H x W grey image and "". Raises ImageFormatError like
    image_to_gray.
    """
    if encoding not in _ENCODINGS or _ENCODINGS[encoding][1] == 1:
        return image_to_gray(data, width, height, step, encoding, is_bigendian), ""
    gray_or_error = None
    if width <= 0 or height <= 0 or step < width * _ENCODINGS[encoding][0] \
            or np.frombuffer(data, dtype=np.uint8).size != height * step:
        gray_or_error = image_to_gray(data, width, height, step, encoding, is_bigendian)  # raises
    del gray_or_error
    bpp, channels = _ENCODINGS[encoding]
    rows = np.frombuffer(data, dtype=np.uint8).reshape(height, step)[:, :width * bpp]
    img = rows.reshape(height, width, channels)
    order = "rgb" if encoding.startswith("rgb") else "bgr"
    if channels == 4:
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2RGB)  # drops alpha; keeps the order
    return img, order


def decode_frame(data, width: int, height: int, step: int, encoding: str, is_bigendian: bool,
                 color_channel: str) -> tuple[np.ndarray, str]:
    """
    Decode an image buffer as the detector reads it: (image, channel order '' | 'rgb' | 'bgr').

    ``color_channel`` auto keeps the colours; otherwise one grey channel (order ''). Raises
    ImageFormatError for a buffer that is no image.
    """
    if color_channel == "auto":
        return decode_image(data, width, height, step, encoding, is_bigendian)
    return image_to_gray(data, width, height, step, encoding, is_bigendian, color_channel), ""
