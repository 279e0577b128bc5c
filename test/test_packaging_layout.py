"""The installed layout that ``ros2 run`` / launch_ros / ament_index rely on.

Both install routes are exercised on a copy of the source tree:
``pip install . --prefix`` (wheel: setup.cfg is ignored, scripts/ wrappers land in
lib/visionpf_ros as data_files) and ``colcon build`` (setup.cfg's install_scripts puts the
console scripts in lib/visionpf_ros too; both routes must coexist).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from _packaging_helpers import (
    PACKAGE, REPO_ROOT, copy_package_source, module_source_exists, setup_executables,
)

EXECUTABLES = setup_executables()
SUBPROCESS_TIMEOUT_S = 120


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment without this checkout on PYTHONPATH, so imports must come from the prefix."""
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "AMENT_PREFIX_PATH"}}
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
        assert installed.read_bytes() == (REPO_ROOT / rel).read_bytes(), f"{installed} differs from {rel}"


def _check_executables(prefix: Path) -> None:
    lib = prefix / "lib" / PACKAGE
    for name in EXECUTABLES:
        exe = lib / name
        assert exe.is_file(), f"executable missing: {exe}"
        assert os.access(exe, os.X_OK), f"not executable: {exe}"
        assert exe.read_text(encoding="utf-8").startswith("#!"), f"no shebang: {exe}"


def _check_entry_points_import(prefix: Path) -> None:
    """Each installed executable's file loads and its entry point resolves from the prefix alone
    (with AMENT_PREFIX_PATH = the prefix, as after sourcing a colcon install)."""
    site_packages, lib = _site_packages(prefix), prefix / "lib" / PACKAGE
    landed = {n: t for n, t in EXECUTABLES.items() if module_source_exists(t.split(":")[0])}
    probe = (
        "import importlib, importlib.metadata, runpy, sys\n"
        "site, lib = sys.argv[1], sys.argv[2]\n"
        "sys.path.insert(0, site)\n"
        "for spec in sys.argv[3:]:\n"
        "    name, target = spec.split('=')\n"
        "    module, func = target.split(':')\n"
        "    mod = importlib.import_module(module)\n"
        "    assert mod.__file__.startswith(site), (module, mod.__file__)\n"
        "    assert callable(getattr(mod, func)), target\n"
        # Runs the wrapper's imports without calling main() (that would start a node).
        "    runpy.run_path(f'{lib}/{name}', run_name='visionpf_probe')\n"
        # The installed metadata's console_scripts (what colcon's lib/ scripts load) resolve too.
        "    dist, = [d for d in importlib.metadata.distributions(path=[site])\n"
        "             if d.metadata['Name'].replace('-', '_') == 'visionpf_ros']\n"
        "    ep, = [e for e in dist.entry_points if e.group == 'console_scripts' and e.name == name]\n"
        "    assert ep.value == target and callable(ep.load()), (ep, target)\n"
        "print('ok', len(sys.argv) - 3)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe, str(site_packages), str(lib)]
        + [f"{n}={t}" for n, t in landed.items()],
        cwd=site_packages.parent, env=_clean_env(AMENT_PREFIX_PATH=str(prefix)),
        capture_output=True, text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip() == f"ok {len(landed)}"
    missing = sorted(set(EXECUTABLES) - set(landed))
    if missing:
        pytest.skip(f"entry-point modules not written yet (layout checked, import not): {missing}")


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


def test_scripts_wrap_the_setup_py_entry_points() -> None:
    """scripts/<name> (installed by pip) and the console script (installed by colcon) run the same code."""
    import ast

    assert EXECUTABLES, "setup.py lists no executables"
    for name, target in EXECUTABLES.items():
        module, func = target.split(":")
        script = REPO_ROOT / "scripts" / name
        assert script.is_file(), f"scripts/{name} missing for executable {name}"
        assert os.access(script, os.X_OK), f"scripts/{name} is not executable"
        imports = {
            (node.module, alias.name)
            for node in ast.walk(ast.parse(script.read_text(encoding="utf-8")))
            if isinstance(node, ast.ImportFrom)
            for alias in node.names
        }
        assert (module, func) in imports, f"scripts/{name} does not import {target}"
    extra = {p.name for p in (REPO_ROOT / "scripts").iterdir()} - set(EXECUTABLES)
    assert not extra, f"scripts/ has wrappers that setup.py does not list: {sorted(extra)}"


def test_pip_install_layout(pip_prefix: Path) -> None:
    _check_share_layout(pip_prefix)
    _check_executables(pip_prefix)
    for name in EXECUTABLES:  # the wheel's console scripts still go to bin/
        assert (pip_prefix / "bin" / name).is_file()


def test_pip_install_is_found_by_ament_index(pip_prefix: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from ament_index_python.packages import (
        get_package_prefix, get_package_share_directory, get_packages_with_prefixes,
    )

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(pip_prefix))
    assert get_packages_with_prefixes() == {PACKAGE: str(pip_prefix)}
    assert get_package_prefix(PACKAGE) == str(pip_prefix)
    share = Path(get_package_share_directory(PACKAGE))
    assert (share / "config" / "paper.yaml").is_file()


def test_pip_installed_executables_import(pip_prefix: Path) -> None:
    _check_entry_points_import(pip_prefix)


def _colcon_command() -> list[str] | None:
    beside_python = Path(sys.executable).parent / "colcon"
    if beside_python.is_file():
        return [str(beside_python)]
    found = shutil.which("colcon")
    return [found] if found else None


@pytest.mark.colcon
def test_colcon_build_layout(tmp_path: Path) -> None:
    colcon = _colcon_command()
    if colcon is None:
        pytest.skip("colcon is not installed (pip install colcon-common-extensions)")
    copy_package_source(tmp_path / "src" / PACKAGE)
    env = _clean_env(COLCON_HOME=str(tmp_path / "colcon_home"),
                     PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    for key in [k for k in env if k.startswith("COLCON_") and k != "COLCON_HOME"]:
        del env[key]  # an outer `colcon test` must not leak its prefix chain or log settings
    result = subprocess.run(
        colcon + ["--log-base", str(tmp_path / "log"), "build", "--base-paths", "src",
                  "--event-handlers", "console_cohesion+", "--packages-select", PACKAGE],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
    )
    assert result.returncode == 0, f"colcon build failed:\n{result.stdout[-4000:]}\n{result.stderr[-2000:]}"
    prefix = tmp_path / "install" / PACKAGE
    _check_share_layout(prefix)
    _check_executables(prefix)
    # colcon's console scripts carry an absolute shebang to the building interpreter.
    shebang = (prefix / "lib" / PACKAGE / next(iter(EXECUTABLES))).read_text().splitlines()[0]
    assert Path(shebang[2:].strip()).name.startswith("python"), shebang
    assert (prefix / "share" / PACKAGE / "local_setup.sh").is_file() or (prefix / "share" / PACKAGE / "package.sh").is_file()
    _check_entry_points_import(prefix)
