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
package.xml declares every dependency the code imports.

Each top-level import in the installed code (visionpf_ros/, sim_node/, launch/) must map to an
<exec_depend>/<depend>; imports in test/ may also use <test_depend>.
ROS packages are imported under their own name (rclpy, std_msgs, ...); the table below maps
Python modules to their rosdep key, or marks them PyPI-only (then requirements.txt must pin them).
A new third-party import that is in neither the table nor package.xml fails here.
"""
from __future__ import annotations

import importlib.util
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from _packaging_helpers import FIRST_PARTY, REPO_ROOT, ImportSite, imports_in_source, imports_under

# Python module -> rosdep key (None: not in rosdep, installed from PyPI via requirements.txt).
MODULE_TO_ROSDEP: dict[str, str | None] = {
    "numpy": "python3-numpy",
    "cv2": "python3-opencv",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "mpl_toolkits": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "PIL": "python3-pil",
    "scipy": "python3-scipy",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "rosbags": "python3-rosbags",
    "zstandard": "python3-zstandard",  # mcap's chunk compression, read directly (bag_reader)
    "pymunk": None,
    "mcap": None,
    "mcap_ros2": None,
    "dask": None,
    "distributed": None,
    "pyarrow": None,
    "foxglove": None,  # foxglove-sdk: the optional live view (visionpf_ros/live)
}
# PyPI distribution for the PyPI-only modules (checked against requirements.txt).
PYPI_ONLY_DISTRIBUTION = {"pymunk": "pymunk", "mcap": "mcap", "mcap_ros2": "mcap-ros2-support",
                          "dask": "dask", "distributed": "distributed", "pyarrow": "pyarrow",
                          "foxglove": "foxglove-sdk"}

RUNTIME_DIRS = ("visionpf_ros", "sim_node", "launch")
PYTHON_PACKAGES = ("visionpf_ros", "sim_node")
RUNTIME_TAGS = ("depend", "exec_depend", "build_export_depend")
TEST_TAGS = RUNTIME_TAGS + ("test_depend",)


def declared(tags: tuple[str, ...]) -> set[str]:
    root = ET.parse(REPO_ROOT / "package.xml").getroot()
    return {el.text.strip() for tag in tags for el in root.findall(tag) if el.text}


def pinned_distributions() -> set[str]:
    names = set()
    for line in (REPO_ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines():
        match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", line.split("#")[0])
        if match:
            names.add(re.sub(r"[-_.]+", "-", match.group(1)).lower())
    return names


def local_test_modules() -> set[str]:
    """Return test/'s own modules, and bench/ (the detector tests score like its benchmark)."""
    return {p.stem for p in (REPO_ROOT / "test").glob("*.py")} | {"bench"}


def undeclared(sites: list[ImportSite], keys: set[str],
               local: set[str] = frozenset()) -> list[str]:
    """Import sites whose module has no declared dependency, as readable messages."""
    problems = []
    for site in sites:
        top = site.top
        if top in sys.stdlib_module_names or top in FIRST_PARTY or top in local:
            continue
        if top in MODULE_TO_ROSDEP:
            key = MODULE_TO_ROSDEP[top]
            if key is None:
                dist = PYPI_ONLY_DISTRIBUTION[top]
                if dist not in pinned_distributions():
                    problems.append(f"{site}  (PyPI-only: pin {dist} in requirements.txt)")
                continue
        else:
            key = top  # a ROS package is imported under its package name
        if key not in keys:
            problems.append(f"{site}  (add <exec_depend>{key}</exec_depend> to package.xml"
                            + ("" if top in MODULE_TO_ROSDEP
                               else f", or map it in {Path(__file__).name}") + ")")
    return problems


def test_package_xml_is_format_3_ament_python() -> None:
    root = ET.parse(REPO_ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "visionpf_ros"
    assert root.findtext("export/build_type") == "ament_python"
    assert root.findtext("version") in (REPO_ROOT / "setup.py").read_text(encoding="utf-8")


def test_checker_flags_an_undeclared_import() -> None:
    """The scan itself works: an undeclared ROS, mapped or PyPI-only import is reported."""
    source = (
        "import rclpy\nimport tf2_ros\nfrom scipy import signal\nimport os.path\n"
        "def f():\n    import importlib\n    importlib.import_module('diagnostic_msgs.msg')\n"
    )
    sites = imports_in_source(source, REPO_ROOT / "visionpf_ros" / "example.py")
    problems = undeclared(sites, keys={"rclpy"})
    assert [p.split(": ")[1].split()[0] for p in problems] == [
        "tf2_ros", "scipy", "diagnostic_msgs.msg"]


def test_runtime_imports_are_declared_in_package_xml() -> None:
    sites = imports_under(*RUNTIME_DIRS)
    assert any(s.top == "numpy" for s in sites), "scan found no imports at all: scanner broken?"
    problems = undeclared(sites, declared(RUNTIME_TAGS))
    assert not problems, "undeclared runtime imports:\n" + "\n".join(problems)


def test_test_imports_are_declared_in_package_xml() -> None:
    sites = imports_under("test")
    problems = undeclared(sites, declared(TEST_TAGS), local_test_modules())
    assert not problems, "undeclared test imports:\n" + "\n".join(problems)


@pytest.mark.parametrize("top", sorted({s.top for s in imports_under(*PYTHON_PACKAGES)}
                                       - set(sys.stdlib_module_names) - FIRST_PARTY))
def test_runtime_import_is_installed_by_requirements(top: str) -> None:
    """What the package imports is in the venv that ./run.sh builds from requirements.txt."""
    assert importlib.util.find_spec(top) is not None, f"{top} is imported but not installed"
