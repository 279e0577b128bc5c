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
The installed layout that ``ros2 run`` / launch_ros / ament_index rely on.

Both install routes are exercised on a copy of the source tree:
``pip install . --prefix`` (a wheel: setup.cfg is ignored, so setup.py's bdist_wheel ships the
executables as launchers in lib/visionpf_ros/ and no console scripts) and ``colcon build``
(setup.cfg's install_scripts puts the console scripts in lib/visionpf_ros/). Either way every
executable is there once, with an absolute interpreter, nothing lands in bin/, and each one runs
without the venv on PATH (only what sourcing the install would set). Both keep the plug-ins
(entry-point group ``visionpf_ros.plugins``), through which the bring-up and the sweep reach
the simulator.
"""
from __future__ import annotations

import ast
import importlib.metadata
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from typing import Callable

import pytest

from _packaging_helpers import (PACKAGE, REPO_ROOT, copy_package_source, setup_executables,
                                setup_plugins)
from visionpf_ros import plugins
from visionpf_ros.bringup.system import ALL_NODES
from visionpf_ros.bringup.system_spec import SYSTEM

EXECUTABLES = setup_executables()
PLUGIN_GROUP, PLUGINS = setup_plugins()
# where each plug-in is found: prints the module's file
PLUGIN_PROBE = ("from visionpf_ros import plugins\n"
                f"for name in {sorted(PLUGINS)!r}:\n"
                "    print(plugins.load(name).__file__)\n")
SUBPROCESS_TIMEOUT_S = 120
# The design card's top level: one distribution, two Python packages.
TOP_LEVEL_PACKAGES = {"visionpf_ros", "sim_node"}


def _clean_env(**extra: str) -> dict[str, str]:
    """
    Return the environment without this checkout or the venv.

    PATH has only the system folders, no PYTHONPATH, AMENT_PREFIX_PATH or VIRTUAL_ENV (the DDS
    isolation variables stay).
    """
    drop = {"PYTHONPATH", "AMENT_PREFIX_PATH", "VIRTUAL_ENV", "PATH", "PYTHONHOME"}
    env = {k: v for k, v in os.environ.items() if k not in drop and not k.startswith("COLCON_")}
    env["PATH"] = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
    env.update(extra)
    return env


def _site_packages(prefix: Path) -> Path:
    relative = Path(sysconfig.get_path("purelib")).relative_to(sysconfig.get_path("data"))
    return prefix / relative


def _expected_share_files() -> list[str]:
    files = ["package.xml"]
    files += [f"config/{p.name}" for p in sorted((REPO_ROOT / "config").glob("*")) if p.is_file()]
    files += [f"launch/{p.name}" for p in sorted((REPO_ROOT / "launch").glob("*")) if p.is_file()]
    return files


def _check_share_layout(prefix: Path) -> None:
    marker = prefix / "share/ament_index/resource_index/packages" / PACKAGE
    assert marker.is_file(), f"ament index marker missing: {marker}"
    share = prefix / "share" / PACKAGE
    for rel in _expected_share_files():
        installed = share / rel
        assert installed.is_file(), f"missing {installed}"
        assert installed.read_bytes() == (REPO_ROOT / rel).read_bytes(), f"{installed} differs"


def _check_executables(prefix: Path) -> None:
    """lib/visionpf_ros/ holds exactly the executables, each with an absolute interpreter."""
    lib = prefix / "lib" / PACKAGE
    assert sorted(p.name for p in lib.iterdir()) == sorted(EXECUTABLES)
    for name in EXECUTABLES:
        exe = lib / name
        assert os.access(exe, os.X_OK), f"not executable: {exe}"
        first = exe.read_text(encoding="utf-8").splitlines()[0]
        interpreter = Path(first[2:].strip())
        assert first.startswith("#!") and interpreter.is_absolute(), f"{exe}: {first}"
        assert interpreter.name.startswith("python") and os.access(interpreter, os.X_OK), first
    assert not (prefix / "bin").exists() or not any((prefix / "bin").iterdir()), \
        f"files in {prefix / 'bin'}: {sorted(p.name for p in (prefix / 'bin').iterdir())}"


def _invocation(name: str) -> tuple[list[str], int, str]:
    """
    Return arguments that make executable ``name`` start and stop at once.

    With its exit code and a text its output must hold: ``--help`` for the command-line tools;
    for the nodes a wrongly typed parameter, which every node rejects after rclpy initialised
    ("bad parameters").
    """
    if name in ALL_NODES:
        return ["--ros-args", "-p", "use_sim_time:=not_a_bool"], 1, "bad parameters"
    return ["--help"], 0, f"usage: {name}"


Runner = Callable[[list[str]], subprocess.CompletedProcess]


def _check_executables_run(prefix: Path, run: Runner) -> None:
    """Every executable of ``prefix`` starts and stops as expected under ``run``."""
    for name in EXECUTABLES:
        args, code, text = _invocation(name)
        result = run([str(prefix / "lib" / PACKAGE / name), *args])
        output = result.stdout + result.stderr
        assert result.returncode == code and text in output, \
            f"{name}: exit {result.returncode}\n{output[-3000:]}"
        assert "Traceback" not in output, f"{name}:\n{output[-3000:]}"


def test_executables_name_existing_entry_points() -> None:
    """Each ``module:function`` of setup.py's EXECUTABLES is in the source tree."""
    assert EXECUTABLES, "setup.py lists no executables"
    assert set(ALL_NODES) <= set(EXECUTABLES)
    for name, target in EXECUTABLES.items():
        module, function = target.split(":")
        base = REPO_ROOT.joinpath(*module.split("."))
        path = base.with_suffix(".py")
        path = path if path.is_file() else base / "__init__.py"
        assert path.is_file(), f"{name}: no module {module}"
        defined = {n.name for n in ast.parse(path.read_text(encoding="utf-8")).body
                   if isinstance(n, ast.FunctionDef)}
        assert function in defined, f"{name}: {module} defines no {function}()"


def _module_source(module: str) -> ast.Module:
    base = REPO_ROOT.joinpath(*module.split("."))
    path = base.with_suffix(".py")
    path = path if path.is_file() else base / "__init__.py"
    assert path.is_file(), f"no module {module}"
    return ast.parse(path.read_text(encoding="utf-8"))


def test_plugins_name_modules_with_what_visionpf_ros_calls() -> None:
    """setup.py's PLUGINS are visionpf_ros.plugins' names, and each module has its API."""
    assert PLUGIN_GROUP == plugins.GROUP
    assert set(PLUGINS) == {plugins.CLOSED_LOOP, plugins.SIM_NODE, plugins.WORLD} \
        == {plugins.CLOSED_LOOP, plugins.WORLD} | {n.plugin for n in SYSTEM.nodes if n.plugin}
    world = {n.name for n in _module_source(PLUGINS[plugins.WORLD]).body
             if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert {"load_world", "WorldError"} <= world  # plugins.world_files
    defined = {n.name for n in _module_source(PLUGINS[plugins.CLOSED_LOOP]).body
               if isinstance(n, ast.FunctionDef)}
    assert {"run", "validate"} <= defined  # plugins.ClosedLoop
    for node in SYSTEM.nodes:
        if node.plugin:
            body = _module_source(PLUGINS[node.plugin]).body
            assert node.class_name in {n.name for n in body if isinstance(n, ast.ClassDef)}
            assert "main" in {n.name for n in body if isinstance(n, ast.FunctionDef)}


def _check_plugins(found: str, root: Path) -> None:
    files = [Path(line) for line in found.split()]
    assert [f.name for f in files] == [
        Path(PLUGINS[name].split(":")[0].replace(".", "/")).with_suffix(".py").name
        for name in sorted(PLUGINS)], found
    assert all(f.resolve().is_relative_to(root.resolve()) for f in files), (found, root)


def test_top_level_is_one_distribution_with_two_packages() -> None:
    """What setup.py's find_packages() collects: every folder with an __init__.py."""
    top = {p.name for p in REPO_ROOT.iterdir() if (p / "__init__.py").is_file()}
    assert top == TOP_LEVEL_PACKAGES
    for sub in ("bringup", "experiment"):
        assert (REPO_ROOT / "visionpf_ros" / sub / "__init__.py").is_file()
    assert not (REPO_ROOT / "scripts").exists(), "executables come from setup.py's EXECUTABLES"


@pytest.fixture(scope="module")
def pip_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("pip_install")
    source = copy_package_source(root / "src")
    prefix = root / "prefix"
    result = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
         "--no-index", "--quiet", "--disable-pip-version-check", "--prefix", str(prefix), "."],
        cwd=source, env=_clean_env(), capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, f"pip install failed:\n{result.stdout}\n{result.stderr}"
    return prefix


@pytest.mark.slow
def test_pip_install_layout(pip_prefix: Path) -> None:
    _check_share_layout(pip_prefix)
    _check_executables(pip_prefix)
    (dist,) = importlib.metadata.distributions(path=[str(_site_packages(pip_prefix))])
    assert dist.metadata["Name"].replace("-", "_") == PACKAGE
    assert not [e for e in dist.entry_points if e.group == "console_scripts"]
    assert {e.name: e.value for e in dist.entry_points if e.group == PLUGIN_GROUP} == PLUGINS
    launcher = (pip_prefix / "lib" / PACKAGE / "controller").read_text(encoding="utf-8")
    assert launcher.splitlines()[0] == f"#!{sys.executable}"  # the interpreter that built it
    assert "from visionpf_ros.nodes.controller import main" in launcher


@pytest.mark.slow
def test_pip_installed_executables_run_without_the_venv(pip_prefix: Path, tmp_path: Path) -> None:
    """
    What ``ros2 run`` does with a pip prefix.

    The executable from lib/, its modules from the prefix (PYTHONPATH, as a prefix outside the
    venv needs), no venv on PATH.
    """
    env = _clean_env(PYTHONPATH=str(_site_packages(pip_prefix)),
                     AMENT_PREFIX_PATH=str(pip_prefix))

    def run(command: list[str]) -> subprocess.CompletedProcess:
        return subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=SUBPROCESS_TIMEOUT_S, stdin=subprocess.DEVNULL)

    _check_executables_run(pip_prefix, run)
    probe = run([sys.executable, "-c",
                 "import visionpf_ros.bringup.system as m; print(m.__file__)"])
    assert Path(probe.stdout.strip()).is_relative_to(pip_prefix), probe.stdout + probe.stderr
    probe = run([sys.executable, "-c", PLUGIN_PROBE])
    assert probe.returncode == 0, probe.stderr
    _check_plugins(probe.stdout, pip_prefix)


@pytest.mark.slow
def test_pip_install_is_found_by_ament_index(pip_prefix: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    from ament_index_python.packages import (
        get_package_prefix, get_package_share_directory, get_packages_with_prefixes,
    )

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(pip_prefix))
    assert get_packages_with_prefixes() == {PACKAGE: str(pip_prefix)}
    assert get_package_prefix(PACKAGE) == str(pip_prefix)
    share = Path(get_package_share_directory(PACKAGE))
    assert (share / "config" / "paper.yaml").is_file()


def _colcon_command() -> list[str] | None:
    beside_python = Path(sys.executable).parent / "colcon"
    if beside_python.is_file():
        return [str(beside_python)]
    found = shutil.which("colcon")
    return [found] if found else None


@pytest.mark.slow
@pytest.mark.colcon
def test_colcon_build_layout_and_executables(tmp_path: Path) -> None:
    colcon = _colcon_command()
    if colcon is None:
        pytest.skip("colcon is not installed (pip install colcon-common-extensions)")
    copy_package_source(tmp_path / "src" / PACKAGE)
    env = _clean_env(COLCON_HOME=str(tmp_path / "colcon_home"))
    env["PATH"] = f"{Path(colcon[0]).parent}{os.pathsep}{env['PATH']}"  # to build only
    result = subprocess.run(
        colcon + ["--log-base", str(tmp_path / "log"), "build", "--base-paths", "src",
                  "--event-handlers", "console_cohesion+", "--packages-select", PACKAGE],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, \
        f"colcon build failed:\n{result.stdout[-4000:]}\n{result.stderr[-2000:]}"
    prefix = tmp_path / "install" / PACKAGE
    _check_share_layout(prefix)
    _check_executables(prefix)
    share = prefix / "share" / PACKAGE
    assert (share / "local_setup.sh").is_file() or (share / "package.sh").is_file()

    def run_sourced(command: list[str]) -> subprocess.CompletedProcess:
        """``source install/setup.bash`` and run, in a shell without the venv on PATH."""
        script = f'source "{tmp_path}/install/setup.bash" && exec "$@"'
        return subprocess.run(["bash", "-c", script, "bash", *command], cwd=tmp_path,
                              env=_clean_env(), capture_output=True, text=True,
                              timeout=SUBPROCESS_TIMEOUT_S, stdin=subprocess.DEVNULL)

    _check_executables_run(prefix, run_sourced)
    probe = run_sourced([sys.executable, "-c", PLUGIN_PROBE])
    assert probe.returncode == 0, probe.stderr
    _check_plugins(probe.stdout, tmp_path / "install")
