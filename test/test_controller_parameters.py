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
The controller's parameter specs against the documentation and the config files.

docs/controller.md's table is the generated one, and every key of the controller sections
of config/paper.yaml and config/experiment.yaml is a known, valid, well-typed parameter.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

import pytest

from visionpf_ros.bringup.params import load_parameter_file, node_parameters, read_yaml
from visionpf_ros.core.control.supervisor import PARAMETERS

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / "config" / "paper.yaml"
EXPERIMENT_YAML = REPO / "config" / "experiment.yaml"
DOC = REPO / "docs" / "controller.md"
ROS_OWN = {"use_sim_time"}  # declared by rclpy itself, not by the controller
PYTHON_TYPES = {"double": float, "string": str, "int": int, "bool": bool}


def check_section(values: Mapping[str, Any], where: str) -> None:
    """
    Check every key is known and typed as rclpy wants it, and the set valid for the core.

    A YAML 1 for a double is refused by rclpy.
    """
    unknown = sorted(set(values) - set(PARAMETERS.names) - ROS_OWN)
    assert not unknown, f"{where}: unknown controller parameters {unknown}"
    for name, value in values.items():
        if name in PARAMETERS:
            want = PYTHON_TYPES[PARAMETERS[name].type]
            assert type(value) is want, f"{where}: {name} = {value!r} must be a {want.__name__}"
    PARAMETERS.validate({k: v for k, v in values.items() if k in PARAMETERS})


def paper_section() -> dict[str, Any]:
    return node_parameters(load_parameter_file(PAPER_YAML), "controller", declared=PARAMETERS)


def test_doc_table_is_the_generated_one() -> None:
    text = DOC.read_text(encoding="utf-8")
    found = re.search(r"<!-- parameters: begin -->\n(.*?)\n<!-- parameters: end -->", text,
                      re.DOTALL)
    assert found, f"{DOC.name} has no generated parameter table"
    assert found.group(1) == PARAMETERS.markdown_table(), (
        "docs/controller.md's parameter table is out of date; regenerate it with "
        "PARAMETERS.markdown_table()")


def test_paper_yaml_controller_section_matches_the_specs() -> None:
    section = paper_section()
    check_section(section, "config/paper.yaml")
    # the paper's scenario sets every parameter explicitly
    assert set(PARAMETERS.names) <= set(section)


def test_experiment_cases_controller_overrides_match_the_specs() -> None:
    cases = read_yaml(EXPERIMENT_YAML, "cases file")["cases"]
    base = paper_section()
    for name, case in cases.items():
        overrides = (case.get("overrides") or {}).get("controller", {})
        check_section(overrides, f"config/experiment.yaml case {name}")
        check_section({**base, **overrides}, f"config/experiment.yaml case {name} on paper.yaml")
    assert any((c.get("overrides") or {}).get("controller") for c in cases.values())


@pytest.mark.parametrize("values, match", [
    ({"k_thetaa": 1.0}, "unknown controller parameters"),
    ({"k_theta": 1}, "must be a float"),
    ({"mode": "pid"}, "mode: must be one of"),
])
def test_the_section_check_catches_typos_integers_and_bad_values(values, match) -> None:
    with pytest.raises((AssertionError, ValueError), match=match):
        check_section(values, "example")
