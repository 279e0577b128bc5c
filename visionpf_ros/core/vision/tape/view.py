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

"""The interface of the tape finder: the floor view, the prior, the result, the track."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FloorView:
    """
    The floor seen from above, metric, with the same scale in both axes.

    Pixel (col u, row v) is the floor point (x, y) = (origin_x - v * mpx, origin_y - u * mpx):
    image up is forward, image left is left (the downward camera's convention).
    """

    image: np.ndarray
    valid: np.ndarray
    metres_per_px: float
    origin_m: tuple[float, float]

    def to_floor(self, uv: np.ndarray) -> np.ndarray:
        """Map (N, 2) pixel coordinates (u, v) to (N, 2) floor points (x, y) in metres."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        ox, oy = self.origin_m
        return np.column_stack((ox - uv[:, 1] * self.metres_per_px,
                                oy - uv[:, 0] * self.metres_per_px))

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Map (N, 2) floor points (x, y) in metres to (N, 2) pixel coordinates (u, v)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        ox, oy = self.origin_m
        return np.column_stack(((oy - xy[:, 1]) / self.metres_per_px,
                                (ox - xy[:, 0]) / self.metres_per_px))


@dataclass(frozen=True)
class TapePrior:
    """What is expected of the tape: priors order the search, they never gate it."""

    width_m: float | None = None
    polarity: str = 'auto'
    channel: str = 'auto'
    # told vs default width, round 6: a default width orders the search, it is no evidence
    width_told: bool = True       # False: width_m is a default, no measure of this tape
    # the view's scale from a told mount, round 6: a tape's width in metres is then measured
    scale_known: bool = False     # True: metres_per_px is the mount's, not a height's prior


@dataclass(frozen=True)
class TapeCurve:
    """The tape one frame found: ordered centre points along travel and its evidence."""

    points_m: np.ndarray
    width_m: float
    confidence: float
    ends_in_view: bool
    polarity: str
    channel: str
    evidence: tuple[float, ...]


@dataclass(frozen=True)
class Track:
    """
    The tracker's state between frames (immutable; None means no track).

    The width is learned while tracking; polarity and channel are kept; ``points_m`` is the
    last centreline, around which the next frame looks first.
    """

    points_m: np.ndarray
    width_m: float
    polarity: str
    channel: str
    frames: int = 1
    misses: int = 0
    near: bool = False    # found in a near part: the tape bends beyond one circle


@dataclass(frozen=True)
class Tuning:
    """Every constant of the tape finder (pixel values are in the floor view's pixels)."""

    # multi-scale ridge response (one Gaussian scale per pyramid octave)
    sigma_px: float = 1.5             # Gaussian scale at every pyramid level
    min_level_side_px: int = 12       # the coarsest level's smaller side
    min_width_px: float = 3.0         # narrowest tape looked for
    max_width_fraction: float = 0.25  # widest tape looked for, of the view's smaller side
    # candidates
    ridge_noise_k: float = 4.0        # ridge threshold over the response's robust noise
    ridge_min_response: float = 2.0   # grey levels (scale-normalised response)
    min_ridge_px: int = 4             # smallest ridge component at its level
    candidates_per_scale: int = 6
    merge_angle_deg: float = 8.0      # ridge pieces on one line are joined (wear, occlusion)
    merge_offset_widths: float = 0.75
    # robust curve fit
    max_degree: int = 4               # an arc turning by 120 deg needs the fourth power
    degree_gain: float = 0.8          # a higher degree must cut the residual by this factor
    robust_k: float = 2.5             # Tukey-like cut-off [robust sigmas]
    robust_iterations: int = 4
    min_residual_px: float = 0.3
    correction_degree: int = 3        # of the centre correction measured at the edges
    fit_tolerance_widths: float = 0.1  # the robust scale is at least this fraction of the width
    # evidence
    stations: int = 16
    profile_min_width_px: float = 16.0  # profiles are read where the tape is this wide
    profile_samples: int = 25
    profile_half_widths: float = 1.6  # profile extent on each side [tape widths]
    inside_half_widths: float = 0.3
    outside_from_widths: float = 0.8
    edge_noise_k: float = 3.0         # an edge is there when its step exceeds k noise
    noise_floor: float = 1.0          # grey levels
    contrast_base_floor: float = 8.0  # grey levels: relative contrast on a black floor
    # score and selection
    refined_candidates: int = 4       # the most promising few get the robust curve fit
    structure_coverage: float = 0.5   # candidates this well covered count for the rejectors
    colour_probe_level: int = 2       # the colour channel to search is chosen at this level
    accept: float = 0.5               # lowest confidence reported as a tape
    early_accept: float = 0.8         # a search stage this sure ends the search (calibrated)
    confidence_file: str = 'confidence.json'
    # rejectors of floor structure
    reject_twins: bool = True         # a parallel twin of the same width and contrast: seams
    reject_grid: bool = True          # two crossing families of such lines: tiles, grout
    reject_thin: bool = True          # narrower than any tape looked for: cracks, seams
    thin_fraction: float = 0.7        # of min_width_px
    twin_angle_deg: float = 5.0
    twin_width_ratio: float = 1.35
    twin_contrast_ratio: float = 1.6
    twin_min_separation_widths: float = 2.5
    grid_angle_deg: float = 12.0
    # tape end and tracker
    end_margin_widths: float = 1.5
    end_margin_px: float = 4.0
    roi_margin_widths: float = 3.0
    roi_margin_fraction: float = 0.12  # of the view's smaller side (motion between frames)
    width_learning_rate: float = 0.3
    track_stations: int = 24
    track_samples_per_width: float = 4.0
    track_max_samples: int = 160
    track_min_stations: int = 6
    max_misses: int = 3
    # the tape is on the floor the camera sees
    reject_off_view: bool = True      # stations off the valid view: the remap's border streaks
    min_on_view: float = 0.8          # fraction of a candidate's stations on the valid view
    shoulder_widths: float = 0.45     # a bar's top reaches this far from its centre [widths]
    # far tape, round 4: a view reaching far ahead holds more tape than one curve explains
    near_retry: bool = True           # no tape: search again the view up to the explained part
    near_candidates: int = 2          # the best few candidates' explained parts are tried
    near_min_coverage: float = 0.8    # of stations with both edges: a tape's candidate
    near_min_unexplained: float = 0.2  # of its ridge points beyond the curve's extent
    near_max_length_ratio: float = 0.5  # or its curve covers at most this of the view's chord
    near_min_depth_widths: float = 10.0  # the near view's depth at least [tape widths]
    near_station_spacing_widths: float = 0.5  # the near part's result points [tape widths]
    near_match_widths: float = 0.5    # the near view's tape runs along the candidate's
    near_circle_widths: float = 0.05  # the near part kept as far as one circle follows it
    # calibration, round 5: the evidence of the width expected and of the reference point
    max_width_ratio: float = 2.0      # |log(width / expected)| clipped (a factor e^2)
    max_extrapolation: float = 3.0    # reference point beyond the curve [its lengths], clipped
    max_turning: float = 0.5          # wiggle [rad] counted (evidence.turning), clipped
    # ends, round 5: a tape that ends in view covers the view's chord up to its end
    chord_to_end: bool = True         # the length evidence's chord stops at a cut end
    end_inside_widths: float = 0.5    # the bar read this far inside each end [tape widths]
    end_outside_widths: tuple[float, ...] = (1.5, 2.5)   # and the floor this far past it
    end_contrast_share: float = 0.5   # of the candidate's contrast, just inside a cut end
    end_min_length_widths: float = 4.0  # a shorter candidate's ends are no tape's
    end_edge_widths: float = 2.0      # its other end this near the view's edge [tape widths]
    end_min_chord_share: float = 0.5  # the chord up to a cut end: at least this of the whole
    # calibration, round 5 (CAL2): the evidence of a curve much shorter than the view's chord
    max_shortness: float = 4.0        # log(chord / length) clipped (a curve e^-4 of the chord)
    off_edge_widths: float = 3.0      # a nearer end this many widths inside: off the view's edge
    # curves, round 6: a bent tape's ridge is ranked by its curve, not by its chord
    rank_bent_by_curve: bool = True   # a ridge its line leaves off the tape: curve first
    bent_residual_widths: float = 0.15  # the line's RMS residual beyond this [ridge widths]
    bent_min_length_widths: float = 6.0  # and the ridge at least this long [ridge widths]
    bent_from_edge: bool = True       # its end nearer the robot at the view's edge
    bent_candidates: int = 12         # the strongest few bent ridges of a search stage
    bent_max_residual_widths: float = 1.0  # its curve explains it within this [ridge widths]
    reject_corners: bool = True       # two straight pieces meeting (a tile's corner) keep it
    corner_gain: float = 1.25         # two lines this much closer than the curve: a corner
    # stop rule, round 6: a stage's sure line ends the search only when it is the whole tape;
    # off until a refit needs it (with today's model it costs 1 point of dev hits, gains none)
    stop_explained: bool = False      # early_accept only on a line both ends of which the view
    #                                   explains (at its edge, or a cut end: ends.cut_ends)
    # false lines, round 6: on a view whose scale is known, nothing wider than any tape
    reject_wide: bool = True          # a candidate wider than max_tape_width_m is no tape
    max_tape_width_m: float = 0.10    # twice the widest common tape (floor marking, 50 mm)
    # calibration, round 7: the reported line is right within these (the benchmarks' hit)
    right_theta_deg: float = 1.0      # the physical (downward) camera's direction
    right_theta_virtual_deg: float = 2.0   # a tilted mount's virtual camera's direction
    sigma_ratio_log_range: tuple[float, float] = (-3.0, 1.5)  # log(sigma / tolerance) clipped
    # misses, round 7: a branch touching a bent tape's ridge is no part of its curve
    follow_branches: bool = True      # a bent ridge that does not follow its curve: its part
    #                                   that does, refitted, if it holds most of its weight
    follow_min_share: float = 0.75    # of the ridge's weight within bent_max_residual_widths
    follow_part_residual_widths: float = 0.25  # and the part's curve explains it within this
    # false lines, round 8: the centre correction is measured, not extrapolated
    verify_correction_ends: bool = True   # past the first / last station with both edges seen,
    #                                       a station keeps the correction only if its corrected
    #                                       place shows both edges, else the ridge's curve


TUNING = Tuning()
