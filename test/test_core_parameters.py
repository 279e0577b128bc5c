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

"""The declarative parameter layer, ROS-free half: specs, coercion, checks, builder, docs."""
from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from visionpf_ros.core.parameters import ParameterError, ParameterSet, ParamSpec


@dataclass(frozen=True)
class _Config:
    gain: float
    mode: str
    topics: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.mode == "fast" and self.gain < 1.0:
            raise ValueError("gain must be >= 1 in mode 'fast'")


SPECS = ParameterSet(
    (ParamSpec("gain", 2.0, "a gain", unit="1/s", low=0.1, high=10.0),
     ParamSpec("mode", "slow", "how fast", choices=("slow", "fast")),
     ParamSpec("topics", [], "topics to use", type="string_array"),
     ParamSpec("period", 5, "a period", unit="ticks", low=1, high=100, read_only=True),
     ParamSpec("rgb", [1.0, 2.0, 3.0], "a colour", low=0.0, high=255.0, length=(3,))),
    builder=lambda v: _Config(v["gain"], v["mode"], tuple(v["topics"])))


def test_types_are_inferred_from_defaults() -> None:
    assert [s.type for s in SPECS] == ["double", "string", "string_array", "int", "double_array"]


def test_defaults_build_the_config() -> None:
    values, config = SPECS.validate({})
    assert config == _Config(2.0, "slow", ())
    assert values == SPECS.defaults()


def test_integers_become_floats_and_empty_arrays_of_any_type_become_lists() -> None:
    values, config = SPECS.validate({"gain": 3, "topics": b"", "rgb": [0, 0, 255]})
    assert isinstance(values["gain"], float) and config.gain == 3.0
    assert values["topics"] == [] and values["rgb"] == [0.0, 0.0, 255.0]


@pytest.mark.parametrize("values, match", [
    ({"gain": 11.0}, r"gain: must be in \[0.1, 10.0\], got 11.0"),
    ({"gain": math.nan}, r"gain: must be finite"),
    ({"gain": "x"}, r"gain: must be of type double"),
    ({"gain": True}, r"gain: must be of type double"),
    ({"mode": "medium"}, r"mode: must be one of \['slow', 'fast'\]"),
    ({"topics": ["a", 3]}, r"topics: must be of type string_array"),
    ({"period": 0}, r"period: must be in \[1, 100\]"),
    ({"rgb": [1.0, 2.0]}, r"rgb: must have 3 elements, got 2"),
    ({"rgb": [1.0, 2.0, 300.0]}, r"rgb: must be in \[0.0, 255.0\], got 300.0"),
    ({"nope": 1}, r"nope: unknown parameter"),
])
def test_a_bad_value_names_its_field(values: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match) as info:
        SPECS.validate(values)
    assert info.value.name == next(iter(values))


def test_the_config_dataclass_is_the_semantic_validator() -> None:
    with pytest.raises(ValueError, match="gain must be >= 1 in mode 'fast'"):
        SPECS.validate({"mode": "fast", "gain": 0.5})
    assert SPECS.build({"mode": "fast", "gain": 1.0}).mode == "fast"


def test_a_spec_with_an_invalid_default_is_refused() -> None:
    with pytest.raises(ParameterError, match="x: must be in"):
        ParamSpec("x", 20.0, "out of its own range", low=0.0, high=1.0)
    with pytest.raises(TypeError, match="give both low and high"):
        ParamSpec("x", 0.5, "half a range", low=0.0)
    with pytest.raises(TypeError, match="cannot infer a parameter type"):
        ParamSpec("x", [], "empty array without a type")


def test_duplicate_names_are_refused() -> None:
    with pytest.raises(TypeError, match="duplicate parameter names"):
        ParameterSet((ParamSpec("a", 1, "a"), ParamSpec("a", 2, "b")), builder=dict)


def test_markdown_table_lists_every_spec_with_unit_range_and_read_only() -> None:
    table = SPECS.markdown_table().splitlines()
    assert table[0].startswith("| parameter | type | default | unit | range |")
    assert len(table) == 2 + len(SPECS.specs)
    assert "| `gain` | double | `2` | 1/s | [0.1, 10] | a gain |" in table
    assert any(r.startswith("| `mode` |") and "slow \\| fast" in r for r in table)
    assert any(r.startswith("| `period` |") and r.endswith("(read-only) |") for r in table)


# ---- one home per parameter: the config dataclasses take defaults and ranges from the specs
def test_the_supervisors_settings_are_the_specs() -> None:
    from visionpf_ros.core.control.supervisor import SUPERVISOR_PARAMETERS, SupervisorSettings

    assert SUPERVISOR_PARAMETERS.build() == SupervisorSettings()
    assert {n: getattr(SupervisorSettings(), n) for n in SUPERVISOR_PARAMETERS.names} == \
        SUPERVISOR_PARAMETERS.defaults()
    # built without the set, the same ranges apply (the spec's, not a second copy)
    with pytest.raises(ParameterError, match=r"stop_decel: must be in \[0.05, 20.0\]"):
        SupervisorSettings(stop_decel=25.0)
    with pytest.raises(ParameterError, match="clock_timeout: must be in"):
        SupervisorSettings(clock_timeout=0.01)


def test_the_detectors_config_is_the_specs_and_keeps_its_automatic_zero() -> None:
    from visionpf_ros.core.line_detection import DetectorConfig
    from visionpf_ros.core.vision.config import DETECTOR_PARAMETERS
    from visionpf_ros.core.vision.settings import LINE_DETECTOR_PARAMETERS

    assert DETECTOR_PARAMETERS.build() == DetectorConfig()
    assert LINE_DETECTOR_PARAMETERS.build().detector == DetectorConfig()
    for config in (DetectorConfig, lambda **kw: LINE_DETECTOR_PARAMETERS.build(kw)):
        # 0 = automatic, else at least 1 px (the rule in effect for the node and the API)
        assert config(tape_width_px=0.0) and config(tape_width_px=1.0)
        with pytest.raises(ValueError, match="tape_width_px must be 0"):
            config(tape_width_px=0.5)
        with pytest.raises(ValueError, match=r"tape_width_px: must be in \[0.0, 200.0\]"):
            config(tape_width_px=250.0)
        with pytest.raises(ValueError, match="min_length_px must be 0"):
            config(min_length_px=1.0)
    with pytest.raises(ParameterError, match="max_jump_theta: must be in"):
        DetectorConfig(max_jump_theta=4.0)
    with pytest.raises(ParameterError, match="roi_y: must be in"):
        DetectorConfig(roi=(0, -1, 0, 0))


def test_select_shares_a_spec_with_its_own_read_only() -> None:
    live = SPECS.select("gain", read_only=False)[0]
    fixed = SPECS.select("gain", read_only=True)[0]
    assert live == SPECS["gain"] and fixed.read_only
    assert (fixed.default, fixed.low, fixed.high, fixed.description) == \
        (live.default, live.low, live.high, live.description)


def test_section_names_follow_rcls_file_layout() -> None:
    from visionpf_ros.core.parameters import section_names

    document = {"/**": {"ros__parameters": {}}, "robot1": {"controller": {"ros__parameters": {}}},
                "controller": {"ros__parameters": {"a": 1}}}
    assert section_names(document) == ["/**", "/robot1/controller", "/controller"]
    assert section_names(None) == [] and section_names([1]) == []
