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
Stages 1-2: colour channels and the multi-scale ridge (bar) response over a pyramid.

A tape is a bar: across it the scale-normalised second derivative sigma^2 L_nn of the
Gaussian-smoothed image peaks at sigma = width / 2 with 0.48 times the contrast, whatever the
width (Lindeberg's scale selection with gamma = 1). One scale per pyramid octave loses at most
15 % of that peak, so the pyramid's levels are the scales: a tape from 3 px to a quarter of the
view is found at the level where it is 3-6 px wide.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from .curve import line_fits

CHANNELS = ('gray', 'red', 'green', 'blue')
_BGR_INDEX = {'blue': 0, 'green': 1, 'red': 2}
DARK, LIGHT = 1, -1       # sign of the response: a dark tape has positive curvature across


def channel_image(image: np.ndarray, channel: str) -> np.ndarray:
    """Return one channel of a grey or BGR uint8 image as float32."""
    if image.ndim == 2:
        return image.astype(np.float32)
    if channel == 'gray':
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    return image[..., _BGR_INDEX[channel]].astype(np.float32)


def channel_order(image: np.ndarray, preferred: str) -> list[str]:
    """Return the channels to search, the preferred one first (grey images have only grey)."""
    if image.ndim == 2:
        return ['gray']
    first = 'gray' if preferred == 'auto' else preferred
    return [first] + [c for c in CHANNELS if c != first]


class Pyramid:
    """A Gaussian pyramid whose levels are computed when first asked for."""

    def __init__(self, base: np.ndarray) -> None:
        self.images = [base]

    def __getitem__(self, level: int) -> np.ndarray:
        while len(self.images) <= level:
            self.images.append(cv2.pyrDown(self.images[-1]))
        return self.images[level]


def level_count(shape: tuple[int, int], min_side: int) -> int:
    """Return how many pyramid levels an image of ``shape`` has down to ``min_side``."""
    count, side = 1, min(shape)
    while side // 2 >= min_side:
        count, side = count + 1, (side + 1) // 2
    return count


def level_sigma(level: int, sigma: float) -> float:
    """Effective Gaussian scale at ``level`` in that level's pixels (pyrDown adds 1/3 px^2)."""
    return float(np.sqrt(sigma ** 2 + (1.0 - 4.0 ** -level) / 3.0))


@dataclass(frozen=True)
class Response:
    """The signed ridge strength at one level (+ dark bar, - light bar) and its Hessian."""

    level: int
    sigma: float          # effective scale in level pixels
    strength: np.ndarray  # sigma^2 times the across curvature with the along one removed
    half: np.ndarray      # (Lxx - Lyy) / 2, for the normal's direction at the ridge points
    lxy: np.ndarray
    noise: float          # robust spread of the strength over the level

    def normals(self, vs: np.ndarray, us: np.ndarray) -> np.ndarray:
        """Return the unit vectors across the ridge at the given pixels (half-angle formulas)."""
        return self.normals_at(np.ravel_multi_index((vs, us), self.strength.shape))

    def normals_at(self, flat: np.ndarray) -> np.ndarray:
        """Return :meth:`normals` at the pixels of the given row-major (flat) indices."""
        half, lxy = self.half.reshape(-1)[flat], self.lxy.reshape(-1)[flat]
        r = np.maximum(np.hypot(half, lxy), 1e-12)
        cos2 = half / r
        cu = np.sqrt(np.clip(0.5 * (1 + cos2), 0, 1))
        su = np.sqrt(np.clip(0.5 * (1 - cos2), 0, 1)) * np.where(lxy < 0, -1.0, 1.0)
        light = self.strength.reshape(-1)[flat] < 0    # the other eigenvector: rotate by 90 deg
        return np.column_stack((np.where(light, -su, cu), np.where(light, cu, su)))

    def steps_at(self, flat: np.ndarray) -> np.ndarray:
        """Return the flat-index step to the nearest pixel along :meth:`normals_at`."""
        # a rounded half-angle cosine is 1 where the float32 sqrt exceeds a half: where its
        # argument exceeds the largest float32 whose sqrt rounds to 0.5 (no sqrt, the same)
        half, lxy = self.half.reshape(-1)[flat], self.lxy.reshape(-1)[flat]
        cos2 = half / np.maximum(np.hypot(half, lxy), 1e-12)
        cu = (0.5 * (1 + cos2) > _SQRT_HALF_BOUND).astype(np.intp)
        su = (0.5 * (1 - cos2) > _SQRT_HALF_BOUND).astype(np.intp)
        np.negative(su, out=su, where=lxy < 0)
        light = self.strength.reshape(-1)[flat] < 0
        return np.where(light, cu, su) * self.strength.shape[1] + np.where(light, -su, cu)


def _sqrt_half_bound() -> np.float32:
    """Return the largest float32 x whose float32 sqrt rounds to at most 0.5."""
    x = np.float32(0.25)
    while np.sqrt(np.nextafter(x, np.float32(1))) <= np.float32(0.5):
        x = np.nextafter(x, np.float32(1))
    return x


_SQRT_HALF_BOUND = _sqrt_half_bound()


def ridge_response(image: np.ndarray, level: int, sigma: float) -> Response:
    """
    Return the scale-normalised ridge response of one pyramid level.

    With A = (Lxx + Lyy) / 2 and B = sqrt(((Lxx - Lyy) / 2)^2 + Lxy^2) the Hessian's
    eigenvalues are A +- B; |A + B| - |A - B| = 2 sign(A) min(|A|, B) is the across
    curvature of a ridge and vanishes on blobs (both curvatures alike) and saddles.
    """
    # five level-sized arrays, the rest in place: a large array costs its page faults on
    # every frame (the allocator hands fresh pages), often more than the filter itself
    smooth = cv2.GaussianBlur(image, (0, 0), sigma)
    lxx = cv2.Sobel(smooth, cv2.CV_32F, 2, 0, ksize=3, scale=0.25)
    lyy = cv2.Sobel(smooth, cv2.CV_32F, 0, 2, ksize=3, scale=0.25)
    lxy = cv2.Sobel(smooth, cv2.CV_32F, 1, 1, ksize=3, scale=0.25)
    s = level_sigma(level, sigma)
    a = cv2.addWeighted(lxx, 0.5, lyy, 0.5, 0.0, dst=smooth)
    half = cv2.addWeighted(lxx, 0.5, lyy, -0.5, 0.0, dst=lxx)
    b = cv2.magnitude(half, lxy, magnitude=lyy)
    strength = np.abs(a)
    np.minimum(strength, b, out=strength)
    # np.copysign(strength, a) by the sign bit (strength >= 0): the same bits, a third the time
    sign_bits = np.bitwise_and(a.view(np.uint32), np.uint32(0x80000000), out=a.view(np.uint32))
    np.bitwise_or(strength.view(np.uint32), sign_bits, out=strength.view(np.uint32))
    strength *= np.float32(2.0 * s * s)
    # the lower quartile of |response| / 0.319 is the spread of Gaussian noise, and stays so
    # when a wide tape covers much of a coarse level (the median would not)
    noise = float(lower_quartile(np.abs(strength[::4, ::4]))) / 0.319
    return Response(level, s, strength, half, lxy, noise)


def lower_quartile(values: np.ndarray) -> np.floating:
    """
    Return np.percentile(values, 25) of a finite array (the same value), reordering it.

    numpy's linear interpolation between the two order statistics, without its generality.
    """
    flat = values.reshape(-1)
    virtual = (flat.size - 1) * 0.25
    lo = int(virtual)
    hi = min(lo + 1, flat.size - 1)
    gamma = virtual - lo
    # one selection and the least value above it: numpy's partition at two ranks costs ten
    # times one (its second selection starts from the first's order)
    flat.partition(lo)
    a = flat[lo]
    b = flat[hi:].min() if hi > lo else a
    diff = b - a
    return b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma


def median_rows(values: np.ndarray) -> np.ndarray:
    """Return np.median(values, axis=-1) of a float array (the same values), by a partition."""
    n = values.shape[-1]
    half = n // 2
    if n == 0 or np.isnan(values).any():
        return np.median(values, axis=-1)       # NaN, as numpy gives (and warns); its NaNs' bits
    part = np.partition(values, half, axis=-1)
    if n % 2:
        return part[..., half]
    # the next lower order statistic is the largest before the partition's rank (one
    # selection: two ranks cost numpy several times one); np.mean of the two, in their dtype
    return (part[..., :half].max(axis=-1) + part[..., half]) / 2


def nearest_pixels(x: np.ndarray) -> np.ndarray:
    """Return np.rint(np.nan_to_num(x, nan=-1.0)).astype(int): the nearest pixel, NaN at -1."""
    if not np.isfinite(x).all():       # nan_to_num's checks only where there is something
        x = np.nan_to_num(x, nan=-1.0)
    return np.rint(x).astype(int)


def ridge_points(resp: Response, sign: int, noise_k: float, min_response: float) -> np.ndarray:
    """Return a mask of the ridge's centre points of one polarity (non-maximum suppression)."""
    return ridge_masks(resp, (sign,), noise_k, min_response)[sign]


def ridge_masks(resp: Response, signs, noise_k: float,
                min_response: float) -> dict[int, np.ndarray]:
    """
    Return :func:`ridge_points`' mask of each polarity in ``signs``, in one pass for both.

    A point is kept when its strength, in its own polarity, is at least its neighbour's
    across the ridge on one side and above it on the other.
    """
    out = {}
    for sign, (vs, us) in ridge_point_sets(resp, signs, noise_k, min_response).items():
        mask = np.zeros(resp.strength.shape, bool)
        mask[vs, us] = True
        out[sign] = mask
    return out


def ridge_point_sets(resp: Response, signs, noise_k: float,
                     min_response: float) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Return the rows and columns of :func:`ridge_masks`' points (row-major), no masks."""
    strength = resp.strength
    level = max(min_response, noise_k * resp.noise)
    if len(signs) == 1:
        mask = strength > level if signs[0] > 0 else strength < -level
    else:
        mask = np.abs(strength) > level
    mask[:1] = mask[-1:] = False
    mask[:, :1] = mask[:, -1:] = False
    # the points by their flat indices: a 1-D gather costs less than a 2-D one
    flat = np.flatnonzero(mask)
    vs, us = np.divmod(flat, mask.shape[1])
    if len(vs) == 0:
        return {sg: (vs, us) for sg in signs}
    step = resp.steps_at(flat)
    values = strength.reshape(-1)
    here = values[flat]
    own = np.where(here > 0, 1.0, -1.0).astype(np.float32)
    here = here * own
    keep = (here >= values[flat + step] * own) & (here > values[flat - step] * own)
    if len(signs) == 1:
        return {signs[0]: (vs[keep], us[keep])}
    out = {}
    for sg in signs:
        sel = keep & (own == sg)
        out[sg] = (vs[sel], us[sel])
    return out


def mask_points(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the rows and columns of a 2-D mask's set pixels in row-major order (np.nonzero's)."""
    # np.nonzero of a 2-D mask costs four times the flat search and one division
    return np.divmod(np.flatnonzero(mask), mask.shape[1])


@dataclass(frozen=True)
class Ridge:
    """A candidate: ridge centre points of one polarity at one scale, in view pixels."""

    points: np.ndarray    # (N, 2) (u, v)
    weights: np.ndarray   # (N,) response
    width_px: float       # from the scale: the response peaks at sigma = width / 2
    level: int
    sign: int
    channel: str


def ridge_components(mask: np.ndarray, resp: Response, sign: int, channel: str,
                     min_px: int, keep: int) -> list[Ridge]:
    """Return the strongest connected ridge lines of a non-maximum-suppressed mask."""
    return point_components(*mask_points(mask), resp, sign, channel, min_px, keep)


def point_components(vs: np.ndarray, us: np.ndarray, resp: Response, sign: int, channel: str,
                     min_px: int, keep: int) -> list[Ridge]:
    """Return :func:`ridge_components` of the mask whose points (row-major) are given."""
    if len(vs) == 0:
        return []
    # the labels of the set pixels' bounding box (raster order, so the same numbers); a
    # 16-bit label per pixel when the provisional labels (at most one a point) fit
    v0, v1 = int(vs[0]), int(vs[-1]) + 1
    u0, u1 = int(us.min()), int(us.max()) + 1
    box = np.zeros((v1 - v0, u1 - u0), np.uint8)
    box[vs - v0, us - u0] = 1
    count, labels = cv2.connectedComponents(
        box, connectivity=8, ltype=cv2.CV_16U if len(vs) < 65000 else cv2.CV_32S)
    lab = labels[vs - v0, us - u0].astype(np.intp)
    mag = resp.strength[vs, us] * sign
    size = np.bincount(lab, minlength=count)
    total = np.bincount(lab, weights=mag, minlength=count)
    total[size < min_px] = 0.0
    total[0] = 0.0
    best = np.argsort(total)[::-1][:keep]
    best = best[total[best] > 0].tolist()          # in that order, no element by element
    scale = 2.0 ** resp.level
    out = []
    for i in best:      # a component's points in raster order (a stable sort's, no sort)
        idx = np.flatnonzero(lab == i)
        pts = np.empty((len(idx), 2))     # np.column_stack's values, with no int copy
        pts[:, 0], pts[:, 1] = us[idx], vs[idx]
        pts *= scale
        out.append(Ridge(pts, mag[idx], 2.0 * resp.sigma * scale, resp.level, sign, channel))
    return out


def merge_collinear(ridges: list[Ridge], angle_deg: float, offset_widths: float) -> list[Ridge]:
    """Join pieces of one polarity and scale that lie on one line (wear, occlusion, crossings)."""
    if len(ridges) < 2:
        return ridges
    lines = line_fits([r.points for r in ridges], [r.weights for r in ridges])
    cen = np.array([c.origin for c in lines])
    dirs = np.array([c.tangent for c in lines])
    width = np.array([r.width_px for r in ridges])
    same = (np.array([r.sign for r in ridges])[:, None] == np.array([r.sign for r in ridges])) \
        & (np.array([r.level for r in ridges])[:, None] == np.array([r.level for r in ridges]))
    parallel = np.abs(dirs @ dirs.T) > np.cos(np.radians(angle_deg))
    rel = cen[None, :, :] - cen[:, None, :]
    normals = np.column_stack((-dirs[:, 1], dirs[:, 0]))
    offset = np.abs(np.einsum('ijk,ik->ij', rel, normals))
    near = offset <= offset_widths * np.maximum(width[:, None], width[None, :])
    link = same & parallel & near & near.T
    pairs = np.nonzero(np.triu(link, 1))
    if len(pairs[0]) == 0:      # nothing to join: every ridge its own group, in order
        return list(ridges)
    group = np.arange(len(ridges))
    for i, j in zip(*pairs):
        gi, gj = group[i], group[j]
        group[group == gj] = gi
    out = []
    order = np.argsort(group, kind='stable')      # by group, each in its members' order
    by_group = group[order]
    starts = np.flatnonzero(np.concatenate(([True], by_group[1:] != by_group[:-1])))
    bounds, order = np.append(starts, len(order)).tolist(), order.tolist()
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if hi - lo == 1:
            out.append(ridges[order[lo]])
            continue
        members = [ridges[i] for i in order[lo:hi]]
        first = members[0]
        out.append(Ridge(np.vstack([m.points for m in members]),
                         np.concatenate([m.weights for m in members]), first.width_px,
                         first.level, first.sign, first.channel))
    return out
