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
The tape finder's fast paths (speed, round 4) give what the plain ones give, bit for bit.

The fit's Horner polynomial and weighted mean against numpy's, the chords and gaps of the
view looked up at once against each alone, the on-floor filter of many ridges at once against
one ridge at a time, the ridge response's sign bits and lower quartile against numpy's
copysign and percentile, and ridge points and components without level-sized masks against
those with them; round 6: the profiles of one level without a selection, the scoring's
measures without the features it does not read, the evidence's cross-sections without its
features, the detector's re-measured centres at once, the ridge points by flat indices;
round 7: the ridge points' rounded normal steps without the square roots, the components'
points without np.column_stack, the row medians by a partition, the collinear merge's groups,
the tracked strip's box means by slices, the profiles' maps per coordinate, the detector's
tuning made once; round 8: the fit's LAPACK calls without np.linalg's wrappers (their errors
too), linspace, norms and polynomial derivatives, the correction's padding, the row medians
with NaN (numpy's own NaNs) and the fit of a tracked strip against the plain numpy fit;
round 8, second step: the evidence and the cut ends by reductions on the profile's
runs, the chord's features alone measured again, the nearest pixels.
"""

import cv2
import numpy as np
import pytest
from test_tape_finder import draw, straight
from test_tape_ridges import bars_image

from visionpf_ros.core.vision.tape import evidence, finder, TUNING
from visionpf_ros.core.vision.tape.curve import polyval
from visionpf_ros.core.vision.tape.ridges import (DARK, level_sigma, LIGHT, lower_quartile,
                                                  mask_points, point_components, Pyramid,
                                                  Response, Ridge, ridge_components, ridge_masks,
                                                  ridge_point_sets, ridge_points,
                                                  ridge_response)


def ring_view(shape=(120, 160)):
    """Return a valid mask that is a disc with a hole (a view with edges inside it)."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w]
    r = np.hypot(u - w / 2, v - h / 2)
    return (r < 0.48 * w) & (r > 10)


def test_the_horner_polynomial_is_numpys():
    rng = np.random.default_rng(5)
    for degree in range(5):
        coeffs = rng.normal(size=degree + 1)
        x = rng.uniform(-2, 2, 57)
        assert np.array_equal(polyval(coeffs, x), np.polyval(coeffs, x))


def test_the_weighted_mean_is_numpys():
    rng = np.random.default_rng(6)
    pts, w = rng.normal(size=(301, 2)) * 100, rng.random(301) + 1e-9
    assert np.array_equal((pts * w[:, None]).sum(axis=0) / w[:, None].sum(axis=0),
                          np.average(pts, axis=0, weights=w))
    inlier = rng.random(301) > 0.3
    assert (inlier * w).sum() / w.sum() == np.average(inlier, weights=w)


@pytest.mark.parametrize('count', [1, 3, 17])
def test_chords_and_gaps_at_once_are_each_alone(count):
    rng = np.random.default_rng(count)
    valid = ring_view()
    origins = rng.uniform([0, 0], [160, 120], (count, 2))
    angle = rng.uniform(0, np.pi, count)
    tangents = np.column_stack((np.cos(angle), np.sin(angle))) * rng.uniform(0.5, 2, (count, 1))
    ends = rng.uniform([-20, -20], [180, 140], (2 * count, 2))
    ends[0] = np.nan                         # a degenerate curve's end
    a = rng.uniform(0, 2 * np.pi, 2 * count)
    directions = np.column_stack((np.cos(a), np.sin(a)))
    chord, gap = finder._chords_gaps(valid, origins, tangents, ends, directions)
    assert np.array_equal(chord, finder._chords(valid, origins, tangents))
    assert np.array_equal(gap, finder._gaps(valid, ends, directions))
    assert chord.max() > 0 and gap.max() > 0


def test_the_on_floor_filter_of_many_ridges_is_that_of_each():
    rng = np.random.default_rng(7)
    valid = ring_view()
    ridges = [Ridge(rng.uniform([-10, -10], [170, 130], (n, 2)), rng.random(n), 4.0, 0, DARK,
                    'gray') for n in (1, 5, 40, 200)]
    ridges.append(Ridge(np.array([[80.0, 20.0], [90.0, 20.0]]), np.ones(2), 4.0, 0, DARK,
                        'gray'))                               # all on the floor
    many = finder._on_floor_many(ridges, valid)
    each = [finder._on_floor(r, valid) for r in ridges]
    assert len(many) == len(each)
    assert any(len(r.points) < len(q.points) for r, q in zip(each, ridges))
    for a, b in zip(many, each):
        assert np.array_equal(a.points, b.points) and np.array_equal(a.weights, b.weights)
    inside = [replace_points(r, valid) for r in ridges]
    assert all(x is y for x, y in zip(finder._on_floor_many(inside, valid), inside))


def replace_points(ridge: Ridge, valid: np.ndarray) -> Ridge:
    """Return the ridge with only its points on the valid view (so nothing is dropped)."""
    kept = finder._on_floor(ridge, valid)
    if len(kept.points):
        return kept
    return Ridge(np.array([[80.0, 20.0]]), np.ones(1), 4.0, 0, DARK, 'gray')


def plain_response(image: np.ndarray, level: int, sigma: float):
    """Return the ridge strength and noise as computed before the bit tricks (numpy's own)."""
    smooth = cv2.GaussianBlur(image, (0, 0), sigma)
    lxx = cv2.Sobel(smooth, cv2.CV_32F, 2, 0, ksize=3, scale=0.25)
    lyy = cv2.Sobel(smooth, cv2.CV_32F, 0, 2, ksize=3, scale=0.25)
    lxy = cv2.Sobel(smooth, cv2.CV_32F, 1, 1, ksize=3, scale=0.25)
    s = level_sigma(level, sigma)
    a = cv2.addWeighted(lxx, 0.5, lyy, 0.5, 0.0)
    b = cv2.magnitude(cv2.addWeighted(lxx, 0.5, lyy, -0.5, 0.0), lxy)
    strength = np.copysign(np.minimum(np.abs(a), b), a) * np.float32(2.0 * s * s)
    return strength, float(np.percentile(np.abs(strength[::4, ::4]), 25)) / 0.319


@pytest.mark.parametrize('level', [0, 1, 3])
def test_the_response_by_sign_bits_and_partition_is_the_plain_one(level):
    image = Pyramid(bars_image(level))[level]
    resp = ridge_response(image, level, 1.5)
    strength, noise = plain_response(image, level, 1.5)
    assert (strength < 0).any() and (strength > 0).any()
    assert strength.tobytes() == resp.strength.tobytes() and noise == resp.noise


def test_the_lower_quartile_is_numpys():
    rng = np.random.default_rng(8)
    for n in (1, 2, 3, 4, 5, 8, 9, 100, 1001, 19200):
        for values in (rng.normal(size=n).astype(np.float32),
                       np.round(rng.normal(size=n) * 3).astype(np.float32)):
            expected = np.percentile(values, 25)
            got = lower_quartile(values.copy())
            assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize('level', [0, 2])
def test_point_sets_and_their_components_are_the_masks_and_theirs(level):
    image = Pyramid(bars_image(10 + level))[level]
    resp = ridge_response(image, level, 1.5)
    sets = ridge_point_sets(resp, (DARK, LIGHT), 4.0, 2.0)
    masks = ridge_masks(resp, (DARK, LIGHT), 4.0, 2.0)
    for sign in (DARK, LIGHT):
        vs, us = mask_points(masks[sign])
        assert len(vs) > 10
        assert np.array_equal(sets[sign][0], vs) and np.array_equal(sets[sign][1], us)
        fast = point_components(*sets[sign], resp, sign, 'gray', 4, 6)
        plain = ridge_components(masks[sign], resp, sign, 'gray', 4, 6)
        assert len(fast) == len(plain) > 0
        for a, b in zip(fast, plain):
            assert np.array_equal(a.points, b.points) and np.array_equal(a.weights, b.weights)
    single = ridge_point_sets(resp, (LIGHT,), 4.0, 2.0)[LIGHT]
    assert np.array_equal(single[0], mask_points(ridge_points(resp, LIGHT, 4.0, 2.0))[0])


def plain_profiles(levels, level_of, centres, normals, widths, tuning):
    """Return the profiles as read before round 6 (a selection and a division per level)."""
    m = tuning.profile_samples
    offs = np.linspace(-tuning.profile_half_widths, tuning.profile_half_widths, m)
    pts = (centres[:, :, None, :]
           + offs[None, None, :, None] * widths[:, None, None, None] * normals[:, :, None, :])
    out = np.empty(pts.shape[:3], np.float32)
    for level in np.unique(level_of):
        sel = level_of == level
        p = (pts[sel] / 2.0 ** level).astype(np.float32)
        c, k = p.shape[:2]
        flat = p.reshape(c * k, m, 2)
        out[sel] = cv2.remap(levels[level], flat[..., 0], flat[..., 1], cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REPLICATE).reshape(c, k, m)
    return out


@pytest.mark.parametrize('level_of', [[0], [2], [1, 1, 1], [0, 2, 1, 0], []])
def test_profiles_of_one_level_or_many_are_the_plain_ones(level_of):
    rng = np.random.default_rng(len(level_of) + sum(level_of))
    levels = Pyramid(bars_image(3))
    c = len(level_of)
    centres = rng.uniform(-20, 340, (c, 16, 2))       # some off the image: its border
    centres[:, 3] = np.nan if c else 0.0              # a degenerate curve's stations
    angle = rng.uniform(0, np.pi, (c, 16))
    normals = np.stack((np.cos(angle), np.sin(angle)), axis=-1)
    widths = rng.uniform(2, 30, c)
    got = evidence.profiles(levels, np.array(level_of, int), centres, normals, widths, TUNING)
    want = plain_profiles(levels, np.array(level_of, int), centres, normals, widths, TUNING)
    assert got.shape == want.shape == (c, 16, TUNING.profile_samples)
    assert got.tobytes() == want.tobytes()
    assert c == 0 or np.ptp(got[np.isfinite(got)]) > 10     # the bars are in them


def tape_search(seed=4):
    """Return a search of a view with tapes, its stage's ridges scored (a cold frame's)."""
    shape = (240, 320)
    image = draw(straight(20.0 + 10 * seed, 15.0, shape), 8.0, shape, seed=seed)
    image = np.minimum(image, draw(straight(100.0, -40.0, shape), 5.0, shape, seed=seed + 1))
    search = finder._Search(image, np.ones(image.shape, bool), TUNING, 0.0,
                            np.array([160.0, 120.0]))
    found = []
    for level in (0, 1, 2):
        resp = search.response('gray', level)
        points = ridge_point_sets(resp, (DARK,), 4.0, 2.0)
        found += point_components(*points[DARK], resp, DARK, 'gray', 4, 6)
    return search, found


def test_measures_without_features_have_the_full_ones_widths_and_centres():
    search, ridges = tape_search()
    assert len(ridges) >= 2
    curves = finder.line_fits([r.points for r in ridges], [r.weights for r in ridges])
    widths = np.array([r.width_px for r in ridges])
    full, centres, normals = search._measure(ridges, curves, widths, 'gray')
    part, centres_p, normals_p = search._measure(ridges, curves, widths, 'gray', features=False)
    for a, b in ((full.width_px, part.width_px), (full.offsets, part.offsets),
                 (full.valid_stations, part.valid_stations), (centres, centres_p),
                 (normals, normals_p)):
        assert a.tobytes() == b.tobytes()
    assert np.isnan(part.features).all() and np.isfinite(full.features).all()
    assert full.valid_stations.any()


@pytest.mark.parametrize('count', [1, 6])
def test_the_cross_sections_without_features_are_the_full_evidences(count):
    rng = np.random.default_rng(count)
    m, k = TUNING.profile_samples, TUNING.stations
    offs = evidence.profile_offsets(TUNING.profile_half_widths, m)
    bar = np.where(np.abs(offs) <= 0.5 + rng.uniform(-0.2, 0.2, (count, 1, 1)), 60.0, 0.0)
    signs = rng.choice([DARK, LIGHT], count).astype(float)
    prof = 100.0 - bar * signs[:, None, None] + rng.normal(0, 4, (count, k, m))
    prof[0, : k // 2] = 100.0 + rng.normal(0, 4, (k // 2, m))   # a stretch without the tape
    widths = rng.uniform(4, 12, count)
    values = [rng.uniform(1, 50, count) for _ in range(4)]
    full = evidence.evidence(prof, signs, widths, *values, TUNING, 6.0, values[0], values[1])
    part = evidence.evidence(prof, signs, widths, *values, TUNING, features=False)
    for a, b in ((full.width_px, part.width_px), (full.contrast, part.contrast),
                 (full.offsets, part.offsets), (full.valid_stations, part.valid_stations)):
        assert a.tobytes() == b.tobytes()
    assert part.features.shape == full.features.shape and np.isnan(part.features).all()
    assert np.isfinite(full.features).all()
    assert full.valid_stations.any() and not full.valid_stations.all()   # both kinds of station


@pytest.mark.parametrize('count', [1, 2, 5])
def test_scoring_without_the_unread_features_is_the_plain_scoring(count, monkeypatch):
    _, ridges = tape_search(count)
    ridges = sorted(ridges, key=lambda r: -len(r.points))[:count]
    assert len(ridges) == count

    def scored(search):
        out = search._score(ridges, 'gray')
        return [(s.curve.coeffs.tobytes(), s.curve.origin.tobytes(), s.width_px, s.confidence,
                 s.features.tobytes(), s.rejected) for s in out], search.lines

    fast = scored(tape_search(count)[0])
    plain_measure = finder._Search._measure
    monkeypatch.setattr(finder._Search, '_measure',
                        lambda self, *a, features=True: plain_measure(self, *a))
    plain = scored(tape_search(count)[0])
    assert fast[0] == plain[0] and len(fast[0]) == min(count, TUNING.refined_candidates)
    assert all(x.tobytes() == y.tobytes() for a, b in zip(fast[1], plain[1])
               for x, y in zip(map(np.asarray, a), map(np.asarray, b)))
    features = np.array([np.frombuffer(s[4]) for s in fast[0]])
    assert np.isfinite(features).all()                   # every one measured in full
    assert features[:, evidence.FEATURES.index('coverage')].max() > 0.4   # a tape among them


def plain_recentred(view, tape, points_m):
    """Return the detector's re-measured centre points as computed before round 6 (a loop)."""
    from visionpf_ros.core.vision.detector import (CENTRE_STEP_PX, END_MIN_CONTRAST,
                                                   END_SIDE_WIDTHS)
    from visionpf_ros.core.vision.tape.ridges import channel_image
    mpx = view.metres_per_px
    width = tape.width_m / mpx
    uv = view.to_pixels(points_m)
    tangent = np.gradient(uv, axis=0)
    tangent /= np.maximum(np.hypot(*tangent.T), 1e-9)[:, None]
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    reach = END_SIDE_WIDTHS * width
    offsets = np.arange(-reach, reach + CENTRE_STEP_PX, CENTRE_STEP_PX)
    across = uv[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    h, w = view.valid.shape
    u, v = np.rint(across[..., 0]).astype(int), np.rint(across[..., 1]).astype(int)
    seen = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    seen &= view.valid[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)]
    grey = cv2.remap(channel_image(view.image, tape.channel), across[..., 0].astype(np.float32),
                     across[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)
    outside = np.abs(offsets) >= 0.9 * reach
    floor = np.median(grey[:, outside], axis=1)
    core = np.abs(offsets) <= 0.25 * width
    contrast = np.median(grey[:, core], axis=1) - floor
    noise = 1.4826 * np.median(np.abs(grey[:, outside] - floor[:, None]), axis=1) + 1.0
    share = (grey - floor[:, None]) / np.where(contrast == 0.0, 1.0, contrast)[:, None]
    mid = len(offsets) // 2
    moved = uv.copy()
    for i in np.flatnonzero(seen.all(axis=1) & (np.abs(contrast) >= END_MIN_CONTRAST * noise)):
        on = share[i] > 0.5
        if not on[mid] or on[:mid + 1].all() or on[mid:].all():
            continue
        left = mid - int(np.argmin(on[mid::-1]))
        right = mid + int(np.argmin(on[mid:]))
        a = offsets[left] + (0.5 - share[i, left]) / max(share[i, left + 1] - share[i, left],
                                                         1e-9) * CENTRE_STEP_PX
        b = offsets[right - 1] + (share[i, right - 1] - 0.5) / max(
            share[i, right - 1] - share[i, right], 1e-9) * CENTRE_STEP_PX
        if abs(b - a - width) <= 0.5 * width:
            moved[i] = uv[i] + 0.5 * (a + b) * normal[i]
    return view.to_floor(moved)


@pytest.mark.parametrize('seed', range(4))
def test_the_detectors_recentred_points_at_once_are_the_plain_loops(seed):
    from visionpf_ros.core.vision import detector
    from visionpf_ros.core.vision.tape import FloorView, TapeCurve
    from visionpf_ros.core.vision.tape.ridges import channel_image
    rng = np.random.default_rng(seed)
    shape, mpx, width = (240, 320), 0.002, 9.0
    image = draw(straight(30.0 * seed, 10.0, shape), width, shape, seed=seed)
    image[:, :40] = image[:, :40] // 2 + 100        # a floor of another shade: edges lost
    valid = np.ones(shape, bool)
    valid[:30] = False                               # stations off the valid view
    view = FloorView(image, valid, mpx, ((shape[0] - 1) / 2 * mpx, (shape[1] - 1) / 2 * mpx))
    ends = straight(30.0 * seed, 10.0 + rng.uniform(-2, 2), shape, length=400.0)
    uv = ends[0] + np.linspace(0, 1, 40)[:, None] * (ends[1] - ends[0])
    uv += rng.normal(0, 1.0, uv.shape)               # centres off by a pixel or so
    points = view.to_floor(uv)
    tape = TapeCurve(points, (width + rng.uniform(-1, 1)) * mpx, 0.9, False, 'dark', 'gray', ())
    got = detector._recentred(view, channel_image(image, 'gray'), tape, points)
    want = plain_recentred(view, tape, points)
    assert got.tobytes() == want.tobytes()
    moved = np.any(got != points, axis=1)
    assert 0 < moved.sum() < len(points)            # some re-measured, some not


def plain_normals(resp, vs, us):
    """Return the unit vectors across the ridge as computed before round 6 (2-D gathers)."""
    half, lxy = resp.half[vs, us], resp.lxy[vs, us]
    cos2 = half / np.maximum(np.hypot(half, lxy), 1e-12)
    cu = np.sqrt(np.clip(0.5 * (1 + cos2), 0, 1))
    su = np.sqrt(np.clip(0.5 * (1 - cos2), 0, 1)) * np.where(lxy < 0, -1.0, 1.0)
    light = resp.strength[vs, us] < 0
    return np.column_stack((np.where(light, -su, cu), np.where(light, cu, su)))


def plain_point_sets(resp, signs, noise_k, min_response):
    """Return the ridge points of each polarity as found before round 6 (2-D gathers)."""
    strength = resp.strength
    mask = np.abs(strength) > max(min_response, noise_k * resp.noise)
    mask[:1] = mask[-1:] = False
    mask[:, :1] = mask[:, -1:] = False
    vs, us = np.nonzero(mask)
    n = plain_normals(resp, vs, us)
    du, dv = np.rint(n[:, 0]).astype(np.intp), np.rint(n[:, 1]).astype(np.intp)
    here = strength[vs, us]
    own = np.where(here > 0, 1.0, -1.0).astype(np.float32)
    here = here * own
    keep = (here >= strength[vs + dv, us + du] * own) \
        & (here > strength[vs - dv, us - du] * own)
    return {sg: (vs[keep & (own == sg)], us[keep & (own == sg)]) for sg in signs}


@pytest.mark.parametrize('level', [0, 1, 2])
def test_ridge_points_by_flat_indices_are_the_plain_ones(level):
    image = Pyramid(bars_image(20 + level))[level]
    resp = ridge_response(image, level, 1.5)
    want = plain_point_sets(resp, (DARK, LIGHT), 4.0, 2.0)
    got = ridge_point_sets(resp, (DARK, LIGHT), 4.0, 2.0)
    for sign in (DARK, LIGHT):
        assert len(want[sign][0]) > 10
        assert np.array_equal(got[sign][0], want[sign][0])
        assert np.array_equal(got[sign][1], want[sign][1])
    vs, us = np.nonzero(np.abs(resp.strength) > 1.0)
    assert resp.normals(vs, us).tobytes() == plain_normals(resp, vs, us).tobytes()
    assert (np.abs(resp.normals(vs, us)) > 0.9).any(axis=1).mean() > 0.3   # some axis-aligned


def plain_features(self, tape, reference, view):
    """Return the detector's line and curve features as computed before round 6 (4 fits)."""
    from visionpf_ros.core.vision.detector import (_end_ahead, _recentred, centreline_features,
                                                   channel_image, math, np, wrap_angle)
    cfg, plan = self._config, self._plan
    points = np.asarray(tape.points_m, float)
    ends, beyond = tape.ends_in_view, 0.0

    def fit(window, bend, near=False):
        return centreline_features(points, plan.gamma, tape.width_m, ends, window,
                                   plan.metres_per_px, bend, beyond, near)

    line = fit(math.inf, False)
    if line is not None and abs(wrap_angle(line.theta - reference)) > 0.5 * math.pi:
        # (the whole tape's direction decides: a short window's could be across it)
        # travelled the other way: the finder's end is then the tape's start behind
        points, ends = points[::-1], False
        line = fit(math.inf, False)
    if line is None:
        return None, None, "degenerate tape"
    grey = channel_image(view.image, tape.channel)   # both read the tape's channel
    ends, beyond = _end_ahead(view, grey, tape, points, ends)
    points = _recentred(view, grey, tape, points)
    length_m = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    points = self._memory.behind(self._stamp, points, tape.width_m,  # seen, now under us
                                 beyond if ends else None)
    line = fit(math.inf, False) or line       # on the re-measured points, the end read
    if cfg.min_length_px > 0.0 and length_m < cfg.min_length_px * plan.metres_per_px:
        return None, None, f"tape {length_m:.3f} m long, shorter than min_length_px"
    # a reference point out of view: along the near part's circle if one circle misfits
    curve = fit(2.0 * self._mount.window / plan.gamma, True, near=True) or line
    # both topics give the tangent at the reference point: a bend's, or where the window
    # shows none, the straight line of the window; of the whole tape (more points, the
    # same line) only when it shows no bend either (a bend ahead would tilt that line)
    if curve.kappa == 0.0 and fit(math.inf, True).kappa == 0.0:
        curve = line
    line = curve
    jump = abs(wrap_angle(curve.theta - reference))
    if self._theta is not None and jump > cfg.max_jump_theta:
        return None, None, (f"direction jumps {math.degrees(jump):.0f} deg from the tracked "
                            f"one (max_jump_theta {cfg.max_jump_theta:g} rad)")
    return line, curve, ""


def detector_measurements():
    """Return a detector's measurements of realistic dev frames, cold and moved, pickled."""
    import pickle

    from bench import bench_detector_floors as bench
    from sim_node.floors import DEV_SEED
    from visionpf_ros.core.vision.config import DetectorConfig
    from visionpf_ros.core.vision.detector import LineDetector
    out = []
    for frame in bench.generate(DEV_SEED, 12, 1, scenes='realistic'):
        det = LineDetector(DetectorConfig(camera_height=frame.camera_height))
        intr = bench.intrinsics(frame)
        det.prepare(intr)
        for stamp, image in ((0.0, frame.image), (0.1, bench.moved_frame(frame)[0])):
            line = det.process_image(image.tobytes(), frame.width, frame.height,
                                     frame.step, frame.encoding, intr, stamp=stamp)
            curve = det.last_curve
            out.append((pickle.dumps(line), pickle.dumps(curve),     # bit for bit
                        None if curve is None else curve.kappa))
    return out


def test_the_detectors_features_fitted_where_read_are_the_four_fits(monkeypatch):
    from visionpf_ros.core.vision.detector import LineDetector
    fast = detector_measurements()
    monkeypatch.setattr(LineDetector, '_features', plain_features)
    plain = detector_measurements()
    assert fast == plain
    kappas = [kappa for _, _, kappa in fast if kappa is not None]
    assert any(k != 0.0 for k in kappas) and any(k == 0.0 for k in kappas)  # bends and lines


def plain_point_components(vs, us, resp, sign, channel, min_px, keep):
    """Return the strongest ridge lines as made before round 7 (np.column_stack's points)."""
    v0, u0 = int(vs[0]), int(us.min())
    box = np.zeros((int(vs[-1]) + 1 - v0, int(us.max()) + 1 - u0), np.uint8)
    box[vs - v0, us - u0] = 1
    count, labels = cv2.connectedComponents(box, connectivity=8, ltype=cv2.CV_32S)
    lab = labels[vs - v0, us - u0].astype(np.intp)
    mag = resp.strength[vs, us] * sign
    size = np.bincount(lab, minlength=count)
    total = np.bincount(lab, weights=mag, minlength=count)
    total[size < min_px] = 0.0
    total[0] = 0.0
    scale = 2.0 ** resp.level
    out = []
    for i in [i for i in np.argsort(total)[::-1][:keep] if total[i] > 0]:
        idx = np.flatnonzero(lab == i)
        out.append((np.column_stack((us[idx], vs[idx])).astype(float) * scale, mag[idx]))
    return out


@pytest.mark.parametrize('level', [0, 1, 2])
def test_components_points_without_column_stack_are_the_plain_ones(level):
    image = Pyramid(bars_image(30 + level))[level]
    resp = ridge_response(image, level, 1.5)
    sets = ridge_point_sets(resp, (DARK, LIGHT), 4.0, 2.0)
    for sign in (DARK, LIGHT):
        got = point_components(*sets[sign], resp, sign, 'gray', 4, 6)
        want = plain_point_components(*sets[sign], resp, sign, 'gray', 4, 6)
        assert len(got) == len(want) > 0
        for ridge, (points, weights) in zip(got, want):
            assert ridge.points.dtype == points.dtype
            assert ridge.points.tobytes() == points.tobytes()
            assert ridge.weights.tobytes() == weights.tobytes()


def test_the_rounded_normal_steps_are_those_of_the_unit_normals():
    # every direction at a fine step, and densely about the half-angle cosine's rounding
    # ties (60 and 120 deg from the axis: sqrt(0.25) = 0.5 rounds down, and so does the
    # sqrt of the float32 just above 0.25)
    rng = np.random.default_rng(7)
    near_ties = np.radians([60.0, 120.0, -60.0, -120.0])[:, None] \
        + np.linspace(-2e-6, 2e-6, 4001)[None, :]
    angle = np.concatenate((np.linspace(-np.pi, np.pi, 7201), rng.uniform(-np.pi, np.pi, 5000),
                            near_ties.ravel()))
    radius = np.where(np.arange(len(angle)) % 2, 1.0, rng.uniform(0.01, 50.0, len(angle)))
    half = (radius * np.cos(angle)).astype(np.float32)
    lxy = (radius * np.sin(angle)).astype(np.float32)
    cos2 = half / np.maximum(np.hypot(half, lxy), 1e-12)
    above = np.nextafter(np.float32(0.25), np.float32(1))
    assert (0.5 * (1 + cos2) == above).any() and (0.5 * (1 - cos2) == above).any()
    n = len(half)
    strength = np.where(np.arange(n) % 3 == 0, -1.0, 1.0).astype(np.float32)   # both polarities
    resp = Response(0, 1.5, strength.reshape(1, n), half.reshape(1, n), lxy.reshape(1, n), 1.0)
    flat = np.arange(n)
    normals = resp.normals_at(flat)
    want = np.rint(normals[:, 1]).astype(np.intp) * n + np.rint(normals[:, 0]).astype(np.intp)
    assert np.array_equal(resp.steps_at(flat), want)
    assert len(np.unique(want)) >= 6        # the normals point to most neighbours


@pytest.mark.parametrize('dtype', [np.float32, np.float64])
def test_the_row_median_is_numpys(dtype):
    from visionpf_ros.core.vision.tape.ridges import median_rows
    rng = np.random.default_rng(8)
    for cols in (1, 2, 5, 6, 61, 64):
        values = (rng.normal(size=(9, cols)) * 40).astype(dtype)
        values[0] = values[0, 0]               # ties
        assert median_rows(values).tobytes() == np.median(values, axis=1).tobytes()
        assert median_rows(values[0]).tobytes() == np.median(values[0]).tobytes()
    with pytest.warns(RuntimeWarning):
        assert np.isnan(median_rows(np.zeros((0,), dtype)))


def plain_merge_collinear(ridges, angle_deg, offset_widths):
    """Return the joined ridges as merge_collinear made them before round 7."""
    from visionpf_ros.core.vision.tape.curve import line_fits
    if len(ridges) < 2:
        return ridges
    lines = line_fits([r.points for r in ridges], [r.weights for r in ridges])
    cen = np.array([c.origin for c in lines])
    dirs = np.array([c.tangent for c in lines])
    width = np.array([r.width_px for r in ridges])
    sign = np.array([r.sign for r in ridges])
    level = np.array([r.level for r in ridges])
    same = (sign[:, None] == sign) & (level[:, None] == level)
    parallel = np.abs(dirs @ dirs.T) > np.cos(np.radians(angle_deg))
    rel = cen[None, :, :] - cen[:, None, :]
    normals = np.column_stack((-dirs[:, 1], dirs[:, 0]))
    offset = np.abs(np.einsum('ijk,ik->ij', rel, normals))
    near = offset <= offset_widths * np.maximum(width[:, None], width[None, :])
    link = same & parallel & near & near.T
    group = np.arange(len(ridges))
    for i, j in zip(*np.nonzero(np.triu(link, 1))):
        gi, gj = group[i], group[j]
        group[group == gj] = gi
    out = []
    order = np.argsort(group, kind='stable')
    starts = np.flatnonzero(np.diff(group[order], prepend=-1))
    for lo, hi in zip(starts, np.append(starts[1:], len(order))):
        members = [ridges[i] for i in order[lo:hi]]
        if len(members) == 1:
            out.append(members[0])
            continue
        first = members[0]
        out.append(Ridge(np.vstack([m.points for m in members]),
                         np.concatenate([m.weights for m in members]), first.width_px,
                         first.level, first.sign, first.channel))
    return out


@pytest.mark.parametrize('seed', range(6))
def test_the_collinear_merge_is_the_plain_one(seed):
    from visionpf_ros.core.vision.tape.ridges import merge_collinear
    rng = np.random.default_rng(seed)
    ridges = []
    for line in range(rng.integers(1, 6)):       # lines cut in pieces, and stray pieces
        origin, angle = rng.uniform(0, 300, 2), rng.uniform(0, np.pi)
        tangent = np.array([np.cos(angle), np.sin(angle)])
        sign, level = int(rng.choice([DARK, LIGHT])), int(rng.integers(0, 2))
        for start in rng.permutation(np.arange(0, 200, 40))[:rng.integers(1, 5)]:
            s = start + np.arange(0, 30, 1.0)
            pts = origin + s[:, None] * tangent + rng.normal(0, 0.3, (len(s), 2))
            ridges.append(Ridge(pts, rng.random(len(s)) + 0.1, 4.0 + level, level, sign, 'gray'))
    order = rng.permutation(len(ridges))
    ridges = [ridges[i] for i in order]
    got = merge_collinear(ridges, 8.0, 0.75)
    want = plain_merge_collinear(ridges, 8.0, 0.75)
    assert len(got) == len(want)
    for a, b in zip(got, want):
        assert a.points.tobytes() == b.points.tobytes()
        assert a.weights.tobytes() == b.weights.tobytes()
        assert (a.width_px, a.level, a.sign, a.channel) == (b.width_px, b.level, b.sign,
                                                            b.channel)
    if seed == 0:
        assert len(got) < len(ridges)             # some joined


def test_a_merge_with_nothing_to_join_keeps_every_ridge_in_order():
    from visionpf_ros.core.vision.tape.ridges import merge_collinear
    s = np.arange(0, 30, 1.0)
    ridges = [Ridge(np.column_stack((s, np.full_like(s, 20.0 * k))), np.ones(len(s)), 4.0, 0,
                    DARK, 'gray') for k in range(4)]          # parallel, far apart
    got = merge_collinear(ridges, 8.0, 0.75)
    assert [id(r) for r in got] == [id(r) for r in ridges]
    assert [id(r) for r in plain_merge_collinear(ridges, 8.0, 0.75)] == [id(r) for r in ridges]


def test_the_detectors_tuning_is_made_once_a_gate_and_follows_the_gate(monkeypatch):
    import dataclasses
    from visionpf_ros.core.vision import detector as detector_module
    det = detector_module.LineDetector()
    first = det._tuning(0.4)
    assert first == dataclasses.replace(TUNING, accept=0.4)
    assert det._tuning(0.4) is first                      # not remade every frame
    assert det._tuning(0.6).accept == 0.6
    other = dataclasses.replace(TUNING, reject_twins=not TUNING.reject_twins)
    monkeypatch.setattr(detector_module, "TUNING", other)   # a bench's or a test's tuning
    assert det._tuning(0.6) == dataclasses.replace(other, accept=0.6)


def plain_strip_ridge(view, track, tuning):
    """Return the tracked strip's candidate as found in round 6 (gathers, np.median)."""
    t = tuning
    h, w = view.valid.shape
    width = track.width_m / view.metres_per_px
    uv = view.to_pixels(track.points_m)
    prev = finder._fit(uv, np.ones(len(uv)), width, t)
    band = t.roi_margin_widths * width + t.roi_margin_fraction * min(h, w)
    lo, hi = prev.s_range
    prev = finder.replace(prev, s_range=(lo - band, hi + band))
    centres, tangents = finder.sample_many([prev], t.track_stations)
    normals = np.column_stack((-tangents[0, :, 1], tangents[0, :, 0]))
    step = max(width / t.track_samples_per_width, 2.0 * band / t.track_max_samples)
    offs = np.arange(-band, band + step, step)
    pts = centres[0][:, None, :] + offs[None, :, None] * normals[:, None, :]
    inside = (pts[..., 0] >= 0) & (pts[..., 0] <= w - 1) & (pts[..., 1] >= 0) \
        & (pts[..., 1] <= h - 1)
    strip = cv2.remap(view.image, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32),
                      cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    q = -finder.POLARITY_SIGN[track.polarity] * finder.channel_image(strip, track.channel)
    n = max(int(round(width / step)), 1)
    half = max(n // 2, 1)
    c = np.concatenate((np.zeros((len(q), 1)), np.cumsum(q, axis=1)), axis=1)

    def box(start, size):   # mean of q[:, start:start + size] for every start
        return (c[:, start + size] - c[:, start]) / size
    m = q.shape[1]
    centre_idx = np.arange(half + n // 2, m - half - n + n // 2 + 1)
    if len(centre_idx) < 3:
        return None
    left = box(centre_idx - n // 2 - half, half)
    mid = box(centre_idx - n // 2, n)
    right = box(centre_idx - n // 2 + n, half)
    resp = np.minimum(mid - left, mid - right)
    resp[~inside[:, centre_idx]] = -np.inf
    best = np.argmax(resp, axis=1)
    peak = resp[np.arange(len(q)), best]
    noise = 1.4826 * np.median(np.abs(np.diff(q, axis=1)), axis=1) / np.sqrt(2) + t.noise_floor
    ok = np.isfinite(peak) & (peak > t.edge_noise_k * noise / np.sqrt(half))
    if ok.sum() < t.track_min_stations:
        return None
    where = offs[0] + (centre_idx[best[ok]] - n // 2 + (n - 1) / 2) * step
    found = centres[0][ok] + where[:, None] * normals[ok]
    return finder.Ridge(found, peak[ok], width, 0, finder.POLARITY_SIGN[track.polarity],
                        track.channel)


@pytest.mark.parametrize('seed', range(4))
def test_the_tracked_strips_boxes_by_slices_are_the_plain_ones(seed):
    from test_tape_finder import view_of
    from visionpf_ros.core.vision.tape import find_tape, TapePrior
    rng = np.random.default_rng(seed)
    shape = (240, 320)
    angle, offset = rng.uniform(-60, 60), rng.uniform(-30, 30)
    width = (6.0, 9.0, 14.0, 4.0)[seed]
    view = view_of(draw(straight(angle, offset, shape), width, shape, seed=seed))
    _, track, _ = find_tape(view, TapePrior(), None)
    assert track is not None
    moved = view_of(draw(straight(angle + 2.0, offset + 3.0, shape), width, shape, seed=seed + 9))
    got = finder._strip_ridge(moved, track, TUNING)
    want = plain_strip_ridge(moved, track, TUNING)
    assert got is not None and want is not None
    assert got.points.tobytes() == want.points.tobytes()
    assert got.weights.tobytes() == want.weights.tobytes()
    assert got.width_px == want.width_px


def plain_fit_centreline(points, weights, max_degree=3, degree_gain=0.8, robust_k=2.5,
                         iterations=4, min_residual=0.3, bins=48):
    """Return fit_centreline as round 7 made it (np.linalg, np.linspace, two-rank medians)."""
    from visionpf_ros.core.vision.tape.curve import Centreline

    def median(values):
        n, half = len(values), len(values) // 2
        if n % 2:
            return float(np.partition(values, half)[half])
        part = np.partition(values, (half - 1, half))
        return float((part[half - 1] + part[half]) / 2)

    def solve(vander, d, w):
        a, b = vander.T @ (vander * w[:, None]), vander.T @ (w * d)
        try:
            return np.linalg.solve(a + 1e-9 * np.eye(len(a)), b)
        except np.linalg.LinAlgError:
            return np.zeros(len(a))
    pts = np.asarray(points, float)
    w0 = np.maximum(np.asarray(weights, float), 1e-9)
    origin = (pts * w0[:, None]).sum(axis=0) / w0[:, None].sum(axis=0)
    rel = pts - origin
    tangent = np.linalg.eigh((rel * w0[:, None]).T @ rel)[1][:, 1]
    normal = np.array([-tangent[1], tangent[0]])
    s_all, d_all = rel @ tangent, rel @ normal
    s, d, w = s_all, d_all, w0
    if len(s) > bins:
        edges = np.linspace(s.min(), s.max() + 1e-9, bins + 1)
        idx = np.searchsorted(edges, s, side='right') - 1
        order = np.lexsort((d, idx))
        starts = np.searchsorted(idx[order], np.arange(bins))
        sizes = np.diff(np.append(starts, len(s)))
        full = sizes > 0
        mid = order[starts[full] + sizes[full] // 2]
        s, d, w = s[mid], d[mid], np.bincount(idx, weights=w, minlength=bins)[full]
    span = max(float(np.abs(s).max()), 1e-9)
    unit = s / span
    top = int(min(max_degree, max(len(s) // 5 - 1, 0)))
    vander = unit[:, None] ** np.arange(top, -1, -1)[None, :]
    weights = w
    coeffs = solve(vander, d, weights)
    for _ in range(iterations):
        r = d - np.polyval(coeffs, unit)
        scale = max(1.4826 * median(np.abs(r)), min_residual)
        u = np.minimum(np.maximum(r / (robust_k * scale), -1.0), 1.0)
        weights = w * (1.0 - u * u) ** 2 + 1e-12
        coeffs = solve(vander, d, weights)

    def rms(c):
        r = d - np.polyval(c, unit)
        return float(np.sqrt((r * r * weights).sum() / weights.sum()))
    best, best_rms = coeffs, rms(coeffs)
    for degree in range(top - 1, -1, -1):
        c = solve(np.ascontiguousarray(vander[:, top - degree:]), d, weights)
        if rms(c) * degree_gain > best_rms:
            break
        best = c
    best = best / span ** np.arange(len(best) - 1, -1, -1)
    inlier = weights > 0.1 * w
    r_all = np.abs(d_all - np.polyval(best, s_all))
    near = r_all <= robust_k * max(1.4826 * median(r_all), min_residual)
    s_in = s_all[near] if near.any() else s_all
    return Centreline(origin, tangent, best, (float(s_in.min()), float(s_in.max())),
                      rms(coeffs), float((inlier * w).sum() / w.sum()))


def same_curve(a, b):
    return all(np.asarray(getattr(a, f)).tobytes() == np.asarray(getattr(b, f)).tobytes()
               for f in ('origin', 'tangent', 'coeffs', 's_range', 'residual',
                         'inlier_fraction'))


@pytest.mark.parametrize('seed', range(5))
def test_the_fit_without_numpys_wrappers_is_the_plain_one(seed):
    from visionpf_ros.core.vision.tape.curve import fit_centreline
    rng = np.random.default_rng(seed)
    for n in (3, 12, 47, 48, 49, 200):
        t = np.sort(rng.uniform(0, 1, n))
        pts = np.column_stack((300 * t, 40 * np.sin(3 * t) + rng.normal(0, 1, n)))
        pts[rng.random(n) < 0.1] += rng.normal(0, 30, 2)          # a few outliers
        w = rng.random(n)
        for args in ((), (1,), (3, 0.8, 2.5, 4, 0.3, 16)):
            assert same_curve(fit_centreline(pts, w, *args), plain_fit_centreline(pts, w, *args))
    # points on one spot: a singular system, whose fallback is the same too
    assert same_curve(fit_centreline(np.ones((20, 2)), np.ones(20)),
                      plain_fit_centreline(np.ones((20, 2)), np.ones(20)))


def test_the_lapack_calls_are_numpys_with_its_errors():
    from visionpf_ros.core.vision.tape import curve
    rng = np.random.default_rng(3)
    for size in (1, 2, 4):
        a = rng.normal(size=(size, size))
        a = a @ a.T + 0.1 * np.eye(size)
        b = rng.normal(size=size)
        assert curve._solve(a, b).tobytes() == np.linalg.solve(a, b).tobytes()
        for mine, numpys in zip(curve._eigh(a), np.linalg.eigh(a)):
            assert mine.tobytes() == numpys.tobytes()
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(np.zeros((3, 3)), np.ones(3))
    with pytest.raises(np.linalg.LinAlgError):
        curve._solve(np.zeros((3, 3)), np.ones(3))
    # what numpy gives or raises on a matrix of infinities and NaNs, they give or raise
    for bad in (np.full((2, 2), np.inf), np.array([[1.0, np.nan], [np.nan, 1.0]])):
        for mine, numpys in ((curve._solve, np.linalg.solve), (curve._eigh, np.linalg.eigh)):
            args = (bad, np.ones(2)) if numpys is np.linalg.solve else (bad,)
            try:
                want = np.concatenate([np.ravel(x) for x in np.atleast_1d(*numpys(*args))])
            except np.linalg.LinAlgError:
                with pytest.raises(np.linalg.LinAlgError):
                    mine(*args)
                continue
            got = np.concatenate([np.ravel(x) for x in np.atleast_1d(*mine(*args))])
            assert got.tobytes() == want.tobytes()


def test_linspace_norms_and_the_derivative_are_numpys():
    from visionpf_ros.core.vision.tape import curve
    rng = np.random.default_rng(4)
    for start, stop in ((0.0, 1.0), (-3.7, 12.25), (5.0, 5.0), (1e-310, 1.5e-310),
                        (2.0, -7.0), (rng.normal(), rng.normal())):
        for num in (2, 3, 16, 49):
            assert curve.linspace(start, stop, num).tobytes() == \
                np.linspace(start, stop, num).tobytes()
    assert curve.unit_steps(16).tobytes() == np.linspace(0.0, 1.0, 16).tobytes()
    v = rng.normal(size=(3, 7, 2)) * 50
    assert curve._norms(v).tobytes() == np.linalg.norm(v, axis=-1, keepdims=True).tobytes()
    c = rng.normal(size=4)
    assert (c[:-1] * curve._falling(3)).tobytes() == np.polyder(c).tobytes()


def test_samples_lengths_and_corrections_are_the_plain_ones():
    from visionpf_ros.core.vision.tape.curve import Centreline
    rng = np.random.default_rng(9)
    for degree in range(4):
        tangent = rng.normal(size=2)
        tangent /= np.linalg.norm(tangent)
        curve = Centreline(rng.normal(size=2) * 100, tangent, rng.normal(size=degree + 1),
                           (-80.0, 95.0), 1.0, 1.0)
        pts, tan = curve.sample(33)
        s = np.linspace(-80.0, 95.0, 33)
        n = np.array([-tangent[1], tangent[0]])
        slope = np.polyval(np.polyder(curve.coeffs), s) if degree else np.zeros_like(s)
        plain = curve.origin + s[:, None] * tangent + np.polyval(curve.coeffs, s)[:, None] * n
        plain_tan = tangent[None, :] + slope[:, None] * n[None, :]
        assert pts.tobytes() == plain.tobytes()
        assert tan.tobytes() == (plain_tan / np.linalg.norm(plain_tan, axis=1,
                                                            keepdims=True)).tobytes()
        p32 = curve.sample(32)[0]
        assert curve.length() == float(np.linalg.norm(np.diff(p32, axis=0), axis=1).sum())
        moved = pts + rng.normal(0, 2, pts.shape)
        for correction in (0, 1, 2):
            rel = moved - curve.origin
            corr = np.polyfit(rel @ tangent, rel @ n - np.polyval(curve.coeffs, rel @ tangent),
                              correction)
            size = max(len(corr), len(curve.coeffs))
            want = np.pad(curve.coeffs, (size - len(curve.coeffs), 0)) \
                + np.pad(corr, (size - len(corr), 0))
            assert curve.corrected(moved, correction).coeffs.tobytes() == want.tobytes()


def test_the_row_median_keeps_numpys_nans():
    from visionpf_ros.core.vision.tape.ridges import median_rows
    values = np.arange(24, dtype=float).reshape(4, 6)
    values[1, 2] = np.nan
    values[2, 5] = -np.float64(np.nan)             # a NaN of the other sign
    values[3, 0] = np.inf - np.inf
    assert median_rows(values).tobytes() == np.median(values, axis=1).tobytes()


def plain_evidence(prof, signs, widths, residual, length, chord, gap, tuning, expected=0.0,
                   beyond=None, turn=None):
    """Return the evidence's features, widths, contrast and offsets by masks and np.mean/std."""
    from visionpf_ros.core.vision.tape.ridges import median_rows
    offs = evidence.profile_offsets(tuning.profile_half_widths, prof.shape[2])
    inside = np.abs(offs) <= tuning.inside_half_widths
    left, right = offs <= -tuning.outside_from_widths, offs >= tuning.outside_from_widths
    p = -prof * signs[:, None, None]
    inn, lft, rgt = (p[:, :, m].mean(axis=2) for m in (inside, left, right))
    noise = np.maximum(0.5 * (p[:, :, left].std(axis=2) + p[:, :, right].std(axis=2)),
                       tuning.noise_floor)
    noise_c = median_rows(noise)
    step_l, step_r = inn - lft, inn - rgt
    both = (step_l > tuning.edge_noise_k * noise_c[:, None]) \
        & (step_r > tuning.edge_noise_k * noise_c[:, None])
    contrast = median_rows(np.minimum(step_l, step_r))
    floor = 0.5 * (lft + rgt)
    frac = np.minimum((p - floor[:, :, None]) / np.maximum(inn - floor, 1e-6)[:, :, None], 1)
    frac = frac * (np.abs(offs) <= 0.5 * (1 + tuning.outside_from_widths))
    area = frac.sum(axis=2)
    width_k = area * ((offs[1] - offs[0]) * widths)[:, None]
    centre_k = (frac * offs).sum(axis=2) / np.maximum(area, 1e-6) * widths[:, None]
    width = np.where(both.any(axis=1), evidence.masked_median(width_k, both), widths)
    spread = np.where(both.sum(axis=1) >= 2, evidence.masked_median(
        np.abs(width_k - width[:, None]), both) / width, 1.0)
    base = np.maximum(np.abs(floor).mean(axis=1), tuning.contrast_base_floor)
    balance = median_rows(np.minimum(step_l, step_r)
                          / np.maximum(np.maximum(step_l, step_r), 1e-6))
    shoulder = (np.abs(offs) > tuning.inside_half_widths) \
        & (np.abs(offs) <= tuning.shoulder_widths)
    flat = median_rows((p[:, :, shoulder].mean(axis=2) - floor) / np.maximum(inn - floor, 1e-6))
    n = len(p)
    feats = np.column_stack((
        np.log1p(np.maximum(contrast, 0) / noise_c), both.mean(axis=1),
        np.clip(length / np.maximum(chord, 1.0), 0, 1.5),
        np.clip(np.nan_to_num(spread, nan=1.0), 0, 1),
        np.clip(residual / np.maximum(width, 1.0), 0, 2), np.clip(contrast / base, -1, 2),
        np.clip(balance, -1, 1), np.clip(gap / np.maximum(chord, 1.0), 0, 1),
        np.clip(flat, -1, 1.5), *evidence.width_ratio(width, expected, tuning),
        np.clip((np.zeros(n) if beyond is None else beyond) / np.maximum(length, 1.0), 0,
                tuning.max_extrapolation),
        np.clip(np.zeros(n) if turn is None else turn, 0, tuning.max_turning),
        evidence.shortness(length, chord, gap, width, tuning)))
    return feats, np.clip(width, 1.0, None), contrast, centre_k, both


def noisy_profiles(rng, count):
    """Return (count, K, M) profiles of bars of either polarity, one stretch without the tape."""
    m, k = TUNING.profile_samples, TUNING.stations
    offs = evidence.profile_offsets(TUNING.profile_half_widths, m)
    bar = np.where(np.abs(offs) <= 0.5 + rng.uniform(-0.2, 0.2, (count, 1, 1)), 60.0, 0.0)
    signs = rng.choice([DARK, LIGHT], count)
    prof = (100.0 - bar * signs[:, None, None] + rng.normal(0, 4, (count, k, m))
            ).astype(np.float32)
    prof[0, : k // 2] = 100.0 + rng.normal(0, 4, (k // 2, m))
    return prof, signs


@pytest.mark.parametrize('count', [1, 7])
def test_the_evidence_by_reductions_on_the_profiles_runs_is_the_plain_one(count):
    rng = np.random.default_rng(20 + count)
    prof, signs = noisy_profiles(rng, count)
    widths = rng.uniform(4, 12, count)
    values = [rng.uniform(1, 50, count) for _ in range(4)]
    values[3][0] = 0.0                              # an end at the view's edge
    for expected, beyond, turn in ((0.0, None, None), (6.0, values[0], values[1])):
        got = evidence.evidence(prof, signs, widths, *values, TUNING, expected, beyond, turn)
        want = plain_evidence(prof, signs, widths, *values, TUNING, expected, beyond, turn)
        for a, b in zip((got.features, got.width_px, got.contrast, got.offsets,
                         got.valid_stations), want):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
        assert got.valid_stations.any() and not got.valid_stations.all()
        # another chord: its features alone measured again are the whole evidence's
        chord = values[2] * rng.uniform(0.3, 1.0, count)
        again = evidence.with_chord(got, values[1], chord, values[3], TUNING)
        whole = evidence.evidence(prof, signs, widths, values[0], values[1], chord, values[3],
                                  TUNING, expected, beyond, turn)
        assert again.features.tobytes() == whole.features.tobytes()
        assert not np.array_equal(again.features, got.features)
        assert again.width_px.tobytes() == whole.width_px.tobytes()


def plain_cut_ends(levels, level_of, centres, tangents, widths, signs, contrast, valid,
                   tuning):
    """Return cut_ends' (C, 2) bools by one past_end a side, masks and np.mean/std/clip."""
    from visionpf_ros.core.vision.tape.ends import past_end
    c = len(centres)
    steps = np.concatenate(([-tuning.end_inside_widths], tuning.end_outside_widths))
    along = steps[None, :] * widths[:, None]
    p = len(steps)
    first = past_end(centres[:, ::-1], -tangents[:, ::-1], along)
    last = past_end(centres, tangents, along)
    probes = np.stack((first[0], last[0]), axis=1)
    out = np.stack((first[1], last[1]), axis=1)
    normals = np.stack((-out[..., 1], out[..., 0]), axis=-1)
    prof = evidence.profiles(levels, level_of, probes.reshape(c, 2 * p, 2),
                             normals.reshape(c, 2 * p, 2), widths, tuning).reshape(c, 2, p, -1)
    offs = np.linspace(-tuning.profile_half_widths, tuning.profile_half_widths, prof.shape[-1])
    inside = np.abs(offs) <= tuning.inside_half_widths
    left, right = offs <= -tuning.outside_from_widths, offs >= tuning.outside_from_widths
    bar = -prof * signs[:, None, None, None]
    inn, lft, rgt = (bar[..., m].mean(axis=-1) for m in (inside, left, right))
    noise = np.maximum(0.5 * (bar[..., left].std(axis=-1) + bar[..., right].std(axis=-1)),
                       tuning.noise_floor)
    step = np.minimum(inn - lft, inn - rgt)
    strong = np.maximum(tuning.end_contrast_share * contrast, 0.0)[:, None]
    tape_inside = (step[..., 0] >= strong) & (step[..., 0] > tuning.edge_noise_k * noise[..., 0])
    floor_in = 0.5 * (lft[..., :1] + rgt[..., :1])
    near = tuning.edge_noise_k * noise[..., :1]
    floor_past = (np.abs(inn[..., 1:] - floor_in) <= near) \
        & (np.abs(0.5 * (lft + rgt)[..., 1:] - floor_in) <= near)
    h, w = valid.shape
    u = np.rint(np.nan_to_num(probes[..., 1:, 0], nan=-1.0)).astype(int)
    v = np.rint(np.nan_to_num(probes[..., 1:, 1], nan=-1.0)).astype(int)
    seen = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    seen &= valid[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)]
    long = np.linalg.norm(np.diff(centres, axis=1), axis=2).sum(axis=1) \
        >= tuning.end_min_length_widths * widths
    return tape_inside & (floor_past & seen).all(axis=-1) & long[:, None]


def test_both_ends_cut_at_once_are_the_plain_cut_ends():
    from visionpf_ros.core.vision.tape.curve import Centreline, sample_many
    from visionpf_ros.core.vision.tape.ends import cut_ends
    shape = (240, 320)
    # a tape ending in view (its end cut), one across the whole view, a bent one
    image = draw(np.array([[40.0, 200.0], [200.0, 110.0]]), 8.0, shape, seed=3)
    image = np.minimum(image, draw(straight(80.0, 50.0, shape), 6.0, shape, seed=4))
    valid = np.ones(shape, bool)
    valid[:, :12] = False
    levels = [image.astype(np.float32), cv2.pyrDown(image).astype(np.float32)]
    direction = np.array([160.0, -90.0]) / np.hypot(160.0, -90.0)
    tangent2 = np.array([np.sin(np.radians(80.0)), -np.cos(np.radians(80.0))])
    curves = [Centreline(np.array([120.0, 155.0]), direction, np.zeros(2), (-80.0, 92.0),
                         0.5, 1.0),
              Centreline(np.array([159.5, 119.5]) + 50.0 * np.array([-tangent2[1], tangent2[0]]),
                         tangent2, np.zeros(2), (-150.0, 150.0), 0.5, 1.0),
              Centreline(np.array([150.0, 60.0]), np.array([1.0, 0.0]),
                         np.array([0.004, 0.0, 0.0]), (-90.0, 60.0), 0.5, 1.0),
              Centreline(np.array([np.nan, 60.0]), np.array([1.0, 0.0]), np.zeros(2),
                         (-20.0, 20.0), 0.5, 1.0)]             # a degenerate curve's NaN
    centres, tangents = sample_many(curves, TUNING.stations)
    widths = np.array([8.0, 6.0, 7.0, 6.0])
    signs = np.array([DARK, DARK, DARK, DARK])
    contrast = np.array([120.0, 120.0, 40.0, 10.0])
    for level_of in (np.zeros(4, int), np.array([0, 1, 0, 1])):
        args = (levels, level_of, centres, tangents, widths, signs, contrast, valid, TUNING)
        want = plain_cut_ends(*args)
        length = np.linalg.norm(np.diff(centres, axis=1), axis=2).sum(axis=1)
        for got in (cut_ends(*args), cut_ends(*args, length)):
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
    assert want[0].any() and not want[1].any()       # the first tape ends in view, not the other


def test_the_nearest_pixels_are_those_of_nan_to_num():
    from visionpf_ros.core.vision.tape.ridges import nearest_pixels
    x = np.array([[0.4, 1.5, -2.5, 319.6], [np.nan, 2.0, -0.5, 7.49]])
    for values in (x, x[:, 1:], np.nan_to_num(x, nan=3.0)):
        want = np.rint(np.nan_to_num(values, nan=-1.0)).astype(int)
        assert nearest_pixels(values).tobytes() == want.tobytes()
