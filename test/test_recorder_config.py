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
The recorder's parameters (visionpf_ros.recording.config) without DDS.

Specs and defaults, every rejection with its reason, topic names checked as rclpy resolves
them, the parameter table of docs/recording.md and the recorder section of config/paper.yaml.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from visionpf_ros.bringup.params import load_parameter_file, node_parameters
from visionpf_ros import topics
from visionpf_ros.recording.config import (RECORDER_PARAMETERS, RecorderConfig,
                                           full_topic_name_problem, recorder_parameters)

REPO = Path(__file__).resolve().parent.parent
YAML_TYPES = {"bool": bool, "int": int, "double": float, "string": str}
START_ONLY = {"bag_dir", "overwrite", "compression", "chunk_size", "run_metadata_yaml", "seed",
              "fsync", "image_format", "jpeg_quality"}


def test_defaults_build_the_default_config() -> None:
    config = RECORDER_PARAMETERS.build()
    assert config == RecorderConfig()
    assert config.topics == tuple(topics.RECORDED) and config.exclude_topics == (
        "/rosout", "/parameter_events")
    assert {s.name for s in RECORDER_PARAMETERS if s.read_only} == START_ONLY
    assert {s.name for s in RECORDER_PARAMETERS if s.is_array} == {"topics", "exclude_topics"}


def test_live_values_are_accepted() -> None:
    config = RECORDER_PARAMETERS.build({"topics": ["/a", "b/c", ""], "all_topics": True,
                                        "exclude_topics": [], "flush_period": 2,
                                        "chunk_size": 4096, "qos_depth": 5})
    assert config.topics == ("/a", "b/c", "") and config.exclude_topics == ()
    assert config.flush_period == 2.0 and isinstance(config.flush_period, float)


@pytest.mark.parametrize("values, match", [
    ({"compression": "gzip"}, r"compression: must be one of \['zstd', 'lz4', 'none'\]"),
    ({"topics": 5}, "topics: must be of type string_array"),
    ({"topics": ["/ok", "not a topic!"]}, "topics: invalid topic name 'not a topic!'"),
    ({"exclude_topics": ["/a//b"]}, "exclude_topics: invalid topic name '/a//b'"),
    ({"topics": ["odom/1st"]}, "invalid topic name 'odom/1st'"),
    ({"chunk_size": 10}, r"chunk_size: must be in \[1024"),
    ({"discovery_period": 0.0}, "discovery_period: must be in"),
    ({"seed": -2}, "seed: must be in"),
    ({"flush_period": float("nan")}, "flush_period: must be finite"),
    ({"qos_depth": 1.5}, "qos_depth: must be of type int"),
    ({"bogus": 1}, "bogus: unknown parameter"),
])
def test_bad_values_are_rejected_with_the_field_and_the_reason(values: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RECORDER_PARAMETERS.validate(values)


def test_paths_are_checked(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(ValueError, match="bag_dir .* exists and is not a directory"):
        RECORDER_PARAMETERS.build({"bag_dir": str(a_file)})
    with pytest.raises(ValueError, match="run_metadata_yaml names a file that does not exist"):
        RECORDER_PARAMETERS.build({"run_metadata_yaml": str(tmp_path / "missing.yaml")})
    assert RECORDER_PARAMETERS.build({"run_metadata_yaml": "a: 1\n", "bag_dir": str(tmp_path)})


def test_topic_names_are_checked_as_the_node_resolves_them() -> None:
    from rclpy.expand_topic_name import expand_topic_name

    in_robot1 = recorder_parameters(lambda name: expand_topic_name(name, "recorder", "/robot1"))
    assert in_robot1.build({"topics": ["~/state", "{node}/x", "odom", "/clock"]})
    for name in ("~ab", "{unknown}", "a b"):
        with pytest.raises(ValueError, match="topics: invalid topic name"):
            in_robot1.validate({"topics": [name]})


@given(st.text(alphabet="/_aZ09~{} .", max_size=12))
@example("/a/_b9")
@example("/a/9b")
@example("//a")
@example("/")
@example("a")
def test_full_topic_name_check_agrees_with_rclpy(name: str) -> None:
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        validate_full_topic_name(name)
        valid = True
    except Exception:  # noqa: BLE001 - rclpy raises several types
        valid = False
    assert (full_topic_name_problem(name) == "") == valid, name


def test_full_topic_name_length_limit() -> None:
    assert full_topic_name_problem("/" + "a" * 246) == ""
    assert "longer than 247" in full_topic_name_problem("/" + "a" * 247)


def test_docs_table_is_generated_from_the_specs() -> None:
    text = (REPO / "docs" / "recording.md").read_text(encoding="utf-8")
    table = RECORDER_PARAMETERS.markdown_table()
    assert table in text, "regenerate the table in docs/recording.md:\n" + table


def test_paper_yaml_section_is_known_valid_and_typed_as_declared() -> None:
    section = node_parameters(load_parameter_file(REPO / "config" / "paper.yaml"), "recorder",
                              declared=RECORDER_PARAMETERS)
    assert section.pop("use_sim_time") is True  # rclpy's own parameter
    RECORDER_PARAMETERS.validate(section)
    for name, value in section.items():
        spec = RECORDER_PARAMETERS[name]
        # rclpy refuses an integer for a double parameter (write 1.0, not 1)
        assert spec.is_array or type(value) is YAML_TYPES[spec.type], (name, value)
