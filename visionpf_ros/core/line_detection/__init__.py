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
The line detector's stable entry point, kept where benchmark scripts outside the package import it.

The code lives in :mod:`visionpf_ros.core.vision` (``detector``, ``config``, ``decoding``,
``drawing``); this name re-exports its public API: ``LineDetector(DetectorConfig(...))``,
``prepare(intrinsics)``, ``process_image(data, width, height, step, encoding, intrinsics,
stamp)``.
"""
from ..vision.config import (CHANNELS, POLARITIES, CurveMeasurement, DetectorConfig,
                             LineMeasurement)
from ..vision.decoding import (SUPPORTED_ENCODINGS, ImageFormatError, decode_frame, decode_image,
                               image_to_gray)
from ..vision.detector import FloorMount, LineDetector
from ..vision.drawing import draw_detection

__all__ = ["CHANNELS", "POLARITIES", "SUPPORTED_ENCODINGS", "CurveMeasurement", "DetectorConfig",
           "FloorMount", "ImageFormatError", "LineDetector", "LineMeasurement", "decode_frame",
           "decode_image", "draw_detection", "image_to_gray"]
