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
./run.sh on an existing venv.

Fast path, environment, dispatch, per-run DDS isolation (test/conftest.py's, which ./run.sh
test, plain pytest and colcon test share).
"""
from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from _packaging_helpers import REPO_ROOT, setup_executables, setup_plugins

RUN_SH = REPO_ROOT / "run.sh"
VENV = REPO_ROOT / ".venv"

pytestmark = pytest.mark.skipif(
    Path(sys.prefix).resolve() != VENV.resolve(),
    reason="run.sh manages <repo>/.venv; this interpreter is another environment "
    "(running run.sh here would build a second venv)",
)


def run(*args: str, env_drop: tuple[str, ...] = (), **env_set: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in env_drop}
    env.update(env_set)
    return subprocess.run([str(RUN_SH), *args], cwd="/", env=env, capture_output=True,
                          text=True, timeout=120, stdin=subprocess.DEVNULL)


def test_python_runs_in_the_venv_with_the_source_tree_and_a_dev_ament_prefix() -> None:
    probe = (
        "import sys, visionpf_ros\n"
        "from ament_index_python.packages import get_package_share_directory, get_package_prefix\n"
        "print(sys.prefix)\n"
        "print(visionpf_ros.__file__)\n"
        "print(get_package_share_directory('visionpf_ros'))\n"
        "print(get_package_prefix('rclpy'))\n"
    )
    result = run("python", "-c", probe)
    assert result.returncode == 0, result.stderr
    prefix, module, share, rclpy_prefix = result.stdout.split()
    assert Path(prefix).resolve() == VENV.resolve()
    assert Path(module).resolve().is_relative_to(REPO_ROOT)
    assert (Path(share) / "config").resolve() == (REPO_ROOT / "config").resolve()
    assert Path(rclpy_prefix).resolve() == VENV.resolve()
    assert "installing" not in result.stderr, "an up-to-date venv must not be reinstalled"
    stamp = (VENV / ".requirements.sha256").read_text().strip()
    assert stamp == hashlib.sha256((REPO_ROOT / "requirements.txt").read_bytes()).hexdigest()


def _announced_domain(result: subprocess.CompletedProcess) -> tuple[int, str]:
    match = re.search(r"ROS_DOMAIN_ID=(\d+) ROS_AUTOMATIC_DISCOVERY_RANGE=(\w+)", result.stderr)
    assert match, result.stderr
    return int(match.group(1)), match.group(2)


def _hold_domains(lock_dir: Path, domains) -> list:
    import fcntl

    held = []
    for domain in domains:
        handle = open(lock_dir / f"visionpf-ros-domain-{domain}.lock", "w")
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.append(handle)
    return held


@pytest.mark.slow
def test_test_command_picks_an_isolated_domain_unless_given() -> None:
    selection = ("test", "-q", "--collect-only", "-p", "no:cacheprovider",
                 "test/test_packaging_fixtures.py")
    chosen = run(*selection, env_drop=("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"))
    assert chosen.returncode == 0, chosen.stdout + chosen.stderr
    domain, discovery = _announced_domain(chosen)
    assert 1 <= domain <= 100 and discovery == "LOCALHOST"
    given = run(*selection, ROS_DOMAIN_ID="42", ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    assert _announced_domain(given) == (42, "SUBNET")


@pytest.mark.slow
def test_concurrent_runs_get_different_domains(tmp_path: Path) -> None:
    """
    A run holds a lock on its domain for its whole life.

    With all but one domain taken by other runs, the next run must get the free one.
    """
    free = 37
    held = _hold_domains(tmp_path, [d for d in range(1, 101) if d != free])
    try:
        result = run("test", "-q", "--collect-only", "-p", "no:cacheprovider",
                     "test/test_packaging_fixtures.py",
                     env_drop=("ROS_DOMAIN_ID",), TMPDIR=str(tmp_path))
        assert result.returncode == 0, result.stdout + result.stderr
        assert _announced_domain(result)[0] == free
        assert "free, locked for this run" in result.stderr
    finally:
        for handle in held:
            handle.close()


@pytest.mark.slow
def test_a_run_says_so_when_every_domain_is_taken(tmp_path: Path) -> None:
    held = _hold_domains(tmp_path, range(1, 101))
    try:
        result = run("test", "-q", "--collect-only", "-p", "no:cacheprovider",
                     "test/test_packaging_fixtures.py",
                     env_drop=("ROS_DOMAIN_ID",), TMPDIR=str(tmp_path))
        assert result.returncode == 0, result.stdout + result.stderr
        assert 1 <= _announced_domain(result)[0] <= 100
        assert "WARNING: every domain 1..100 is held by another test run" in result.stderr
    finally:
        for handle in held:
            handle.close()


@pytest.mark.slow
def test_executables_run_through_the_dev_prefix_launchers(tmp_path: Path) -> None:
    """
    ./run.sh <executable> runs lib/visionpf_ros/<executable> of the source-tree prefix.

    setup.py's launcher for the venv's python, which also runs without the venv on PATH.
    """
    result = run("plot", "--help")
    assert result.returncode == 0 and result.stdout.startswith("usage: plot"), result.stderr
    lib = VENV / "visionpf_dev_prefix" / "lib" / "visionpf_ros"
    assert sorted(p.name for p in lib.iterdir()) == sorted(setup_executables())
    for launcher in lib.iterdir():
        assert launcher.read_text().splitlines()[0] == f"#!{VENV / 'bin' / 'python'}", launcher
    bare = subprocess.run([str(lib / "experiment"), "--help"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, env={"PATH": "/usr/bin:/bin",
                                                       "HOME": str(tmp_path)})
    assert bare.returncode == 0 and bare.stdout.startswith("usage: experiment"), bare.stderr


def test_the_source_tree_has_its_plugins_as_an_install_has() -> None:
    """run.sh's dist-info in the venv: the plug-ins resolve to this checkout's modules."""
    group, plugins = setup_plugins()
    probe = ("from importlib.metadata import entry_points\n"
             f"for ep in sorted(entry_points(group={group!r}), key=lambda e: e.name):\n"
             "    print(ep.name, ep.value, ep.load().__file__)\n")
    result = run("python", "-c", probe)
    assert result.returncode == 0, result.stderr
    found = [line.split() for line in result.stdout.splitlines()]
    assert [(name, value) for name, value, _ in found] == sorted(plugins.items())
    for _, _, path in found:
        assert Path(path).resolve().is_relative_to(REPO_ROOT), path


def test_unknown_command_is_an_error_with_usage() -> None:
    result = run("no_such_command")
    assert result.returncode == 2
    assert "unknown command" in result.stderr and "./run.sh test" in result.stderr
