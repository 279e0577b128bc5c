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
Line (tape) detection in a downward camera image -> image-plane features (rho, theta).

Pipeline (docs/line_detector.md explains the choices):

1. grey image, region of interest, ``downsample`` pyramid levels (cv2.pyrDown, which also
   low-pass filters) and a Gaussian of ``smoothing_sigma`` against sensor noise;
2. background flattening: morphological black-hat (dark tape) or top-hat (light tape) with a
   square a few tape widths wide, so that floor shading and illumination gradients vanish and
   only thin structures of the tape's polarity remain (optionally divided by the local floor
   level to make the contrast independent of the illumination);
3. threshold: fixed, or automatic = max(Otsu, background median + k * noise sigma (MAD),
   min_contrast); connected components of the mask are the line candidates;
4. each candidate gets a robust line (PCA, or RANSAC when it is not a clean strip, e.g. two
   crossing tapes); the dominant one (longest support) is chosen, or, while tracking, the one
   continuous with the previous frame;
5. refinement: every mask pixel within a band around that line (all collinear pieces, so a
   partly occluded tape counts whole), weighted by its flattened contrast, in undistorted pixel
   coordinates; weighted total least squares (principal axis) with band re-selection.
   Sub-pixel: the symmetric cross-section profile makes the weighted centre unbiased;
6. (rho, theta) from two points of the fitted line through CameraIntrinsics and
   ``features_from_points``; the (rho, theta) ~ (-rho, theta + pi) ambiguity is resolved with
   the direction of travel: closest to the previous theta, or on the first frame within
   +-90 deg of ``forward_direction``;
7. confidence in [0, 1]: a logistic model (fitted on the benchmark's development seed) of the
   cross-sections' evidence (both edges, the expected width, contrast to noise, a straight
   centre), the line's length and its coverage of the visible chord; below ``min_confidence``
   (or support shorter than ``min_length``) -> no line. A new line beside a parallel twin of
   its width and contrast, or crossed by a grid of them, is floor structure: no line.

No rclpy here: the node converts messages and calls :class:`LineDetector`.

Modules, in the order a frame meets them: ``decoding`` (ROS image buffers), ``config``
(parameters and the result), ``camera_plan`` (per-camera work), ``channels`` (contrast channels
at the processing resolution), ``detector`` (the search: hypotheses, widths, tracking),
``candidates`` (lines in a component), ``evidence`` (cross-sections, floor structure),
``numeric`` (fits and statistics on point arrays), ``search`` (what a search keeps), ``drawing``.
"""
from .camera_plan import undistortion_table
from .config import CHANNELS, POLARITIES, DetectorConfig, LineMeasurement
from .decoding import (SUPPORTED_ENCODINGS, ImageFormatError, decode_frame, decode_image,
                       image_to_gray)
from .detector import LineDetector
from .drawing import draw_detection

__all__ = ["CHANNELS", "POLARITIES", "SUPPORTED_ENCODINGS", "DetectorConfig", "ImageFormatError",
           "LineDetector", "LineMeasurement", "decode_frame", "decode_image", "draw_detection",
           "image_to_gray", "undistortion_table"]
