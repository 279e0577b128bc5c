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

"""A frame's contrast channels at the processing resolution, computed on demand."""
from __future__ import annotations

import cv2
import numpy as np

from .camera_plan import CameraPlan
from .search import Hypothesis


class FrameImages:
    """
    The frame's processing-resolution contrast channels, computed on demand.

    ``pyramid`` (shared by the plans of one frame: the width search's second pass) keeps the
    reduced, unsmoothed images per pyramid level, so a coarser plan continues from them, and the
    contrast channels per level, which a plan of the same level reuses.
    """

    # in RGB order
    _CHROMA = {"chroma1": (0.5, -0.5, 0.0, 128.0), "chroma2": (0.25, 0.25, -0.5, 128.0)}

    def __init__(self, image: np.ndarray, order: str, plan: CameraPlan, sigma: float,
                 pyramid: dict | None = None) -> None:
        self.image = image
        self.order = order
        self.plan = plan
        self.sigma = sigma
        self.colour = image.ndim == 3
        self._pyramid: dict = {} if pyramid is None else pyramid

    def _reduce(self, name: str, img: np.ndarray) -> np.ndarray | list[np.ndarray]:
        """
        ``img`` (the full-resolution image called ``name``) cropped and reduced for the plan.

        A colour image comes as its planes: OpenCV's 3-channel pyrDown is ~2x slower than three
        1-channel ones (same values).
        """
        levels = self.plan.levels
        pyramid = self._pyramid
        key = (name, self.plan.roi)
        colour = img.ndim == 3
        level = max((k for k in range(levels + 1) if (key, k) in pyramid), default=-1)
        if level < 0:
            x0, y0, x1, y1 = self.plan.roi
            crop = img[y0:y1, x0:x1]
            level, pyramid[key, 0] = 0, (list(cv2.split(crop)) if colour else crop)
        out = pyramid[key, level]
        while level < levels:
            level += 1
            out = [cv2.pyrDown(c) for c in out] if colour else cv2.pyrDown(out)
            pyramid[key, level] = out
        return out

    def _smooth(self, img: np.ndarray) -> np.ndarray:
        return cv2.GaussianBlur(img, (0, 0), self.sigma) if self.sigma > 0 else img

    def planes(self) -> list[np.ndarray]:
        """Colour frame's planes at the processing resolution, unsmoothed, in image order."""
        return self._reduce("rgb", self.image)

    def rgb(self) -> np.ndarray:
        """Colour frame at the processing resolution, unsmoothed, channels in image order."""
        key = ("rgb merged", self.plan.roi, self.plan.levels)
        if key not in self._pyramid:
            x0, y0, x1, y1 = self.plan.roi
            self._pyramid[key] = (self.image[y0:y1, x0:x1] if self.plan.levels == 0
                                  else cv2.merge(self.planes()))
        return self._pyramid[key]

    def _chroma(self, channel: str, planes: list[np.ndarray] | None = None) -> np.ndarray:
        """
        Return a chroma channel: the weighted planes, rounded half to even (cv2.transform's).

        ``planes``: the colour planes in image order (default: the processing resolution's).
        With these weights every product and partial sum is a multiple of 1/4 below 1024, exact
        in float32 in any order, so two cv2.addWeighted give cv2.transform's values bit for bit
        (its 3-to-1 channel loop is 4-10x slower).
        """
        planes = self.planes() if planes is None else planes
        r, g, b = (planes[self.order.index(c)] for c in "rgb")
        wr, wg, wb, offset = self._CHROMA[channel]
        rg = cv2.addWeighted(r, wr, g, wg, offset, dtype=cv2.CV_32F)
        return cv2.addWeighted(rg, 1.0, b, wb, 0.0, dtype=cv2.CV_8U)

    def full(self, hyp: Hypothesis) -> np.ndarray | None:
        """Full-resolution single channel (grey or one colour), None for the derived ones."""
        if not self.colour:
            return self.image
        if hyp.channel == "gray":
            if "full_gray" not in self._pyramid:
                code = cv2.COLOR_RGB2GRAY if self.order == "rgb" else cv2.COLOR_BGR2GRAY
                self._pyramid["full_gray"] = cv2.cvtColor(self.image, code)
            return self._pyramid["full_gray"]
        if hyp.channel in ("red", "green", "blue"):
            return cv2.extractChannel(self.image, self.order.index(hyp.channel[0]))
        return None

    def full_channel(self, hyp: Hypothesis, box: tuple[int, int, int, int]
                     ) -> np.ndarray:
        """
        Return the hypothesis's channel at full resolution in ``box`` (x0, y0, x1, y1), unsmoothed.

        The derived channels (chroma, colour projection) are computed in the box only.
        """
        x0, y0, x1, y1 = box
        img = self.full(hyp)
        if img is not None:
            return img[y0:y1, x0:x1]
        crop = self.image[y0:y1, x0:x1]
        if hyp.channel in self._CHROMA:
            return self._chroma(hyp.channel, list(cv2.split(crop)))
        return cv2.transform(crop, np.array([hyp.projection], np.float32))

    def get(self, hyp: Hypothesis) -> np.ndarray:
        key = ("channel", hyp.channel, hyp.projection, self.plan.roi, self.plan.levels)
        if key in self._pyramid:
            return self._pyramid[key]
        img = self.image
        if not self.colour or hyp.channel in ("gray", "red", "green", "blue"):
            if self.colour:
                img = self.full(hyp)
            out = self._smooth(self._reduce(hyp.channel, img))
        elif hyp.channel in self._CHROMA:
            out = self._smooth(self._chroma(hyp.channel))
        else:   # colour: a projection (weights in image order)
            m = np.array([hyp.projection], np.float32)
            out = self._smooth(cv2.transform(self.rgb(), m))
        self._pyramid[key] = out
        return out
