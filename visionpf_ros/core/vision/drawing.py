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

"""The detected line drawn on the frame (the node's debug image)."""
from __future__ import annotations

import math

import cv2
import numpy as np

from .config import LineMeasurement


def draw_detection(image: np.ndarray, result: LineMeasurement,
                   roi: tuple[int, int, int, int] | None = None,
                   channel_order: str = "bgr") -> np.ndarray:
    """
    Return a BGR copy of the frame with the detected line drawn on it.

    The frame is grey, or colour in ``channel_order``; the direction of travel is drawn too.
    """
    if image.ndim == 2:
        img = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    else:
        img = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if channel_order == "rgb" else image.copy()
    if roi is not None:
        cv2.rectangle(img, (roi[0], roi[1]), (roi[2] - 1, roi[3] - 1), (255, 128, 0), 1)
    if result.found and result.endpoints_px is not None:
        (u0, v0), (u1, v1) = result.endpoints_px
        cv2.arrowedLine(img, (int(round(u0)), int(round(v0))), (int(round(u1)), int(round(v1))),
                        (0, 0, 255), 2, cv2.LINE_AA, tipLength=0.05)
        text = (f"rho {result.rho:+.3f} theta {math.degrees(result.theta):+.1f} deg "
                f"conf {result.confidence:.2f}")
    else:
        text = f"no line: {result.reason}"
    cv2.putText(img, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 255), 1, cv2.LINE_AA)
    return img
