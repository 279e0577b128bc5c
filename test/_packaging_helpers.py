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

"""Helpers for the packaging tests: source scanning and copying the package source."""
from __future__ import annotations

import ast
import functools
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

REPO_ROOT = Path(__file__).resolve().parent.parent


def source_tree_env(*more: Path) -> dict[str, str]:
    """
    Return this process's environment with the source tree (and ``more``) first on PYTHONPATH.

    The rest of PYTHONPATH stays: under ``colcon test`` it holds the install's metadata, where
    the simulator's plug-ins are declared.
    """
    import os

    paths = [str(REPO_ROOT), *map(str, more), os.environ.get("PYTHONPATH", "")]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in paths if p))


PACKAGE = "visionpf_ros"
FIRST_PARTY = frozenset({"visionpf_ros", "sim_node"})
# Every Python file of the repository, for the lint tests (repo-relative; scripts/ if any).
LINT_PATHS = tuple(p for p in ("visionpf_ros", "sim_node", "test", "bench", "launch", "scripts",
                               "setup.py") if (REPO_ROOT / p).exists())

# Never copied into a temporary build: environments, build outputs, caches.
_IGNORED = shutil.ignore_patterns(
    ".git", ".venv", "build", "install", "log", "results", "__pycache__", "*.pyc",
    "*.egg-info", ".pytest_cache", ".hypothesis", "*.mcap", "bags",
)


@dataclass(frozen=True)
class ImportSite:
    path: Path
    line: int
    module: str  # full dotted name, e.g. "rclpy.node"
    by_name: bool = False  # importlib.import_module("x") / __import__("x"), not a statement

    @property
    def top(self) -> str:
        return self.module.split(".")[0]

    def __str__(self) -> str:
        return f"{self.path.relative_to(REPO_ROOT)}:{self.line}: {self.module}"


def imports_in_source(source: str, path: Path) -> list[ImportSite]:
    """
    Every absolute import in ``source``, at any depth (also inside functions).

    Also ``importlib.import_module("x")`` / ``__import__("x")`` with a literal name.
    """
    sites: list[ImportSite] = []
    for node in ast.walk(ast.parse(source, filename=str(path))):
        if isinstance(node, ast.Import):
            sites += [ImportSite(path, node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module:
                sites.append(ImportSite(path, node.lineno, node.module))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in {"import_module", "__import__"} and isinstance(node.args[0].value, str):
                sites.append(ImportSite(path, node.lineno, node.args[0].value, by_name=True))
    return sites


def python_files(*relative: str) -> Iterator[Path]:
    """Yield the .py files under the given repo-relative directories or files (skip missing)."""
    for rel in relative:
        target = REPO_ROOT / rel
        if target.is_file():
            yield target
        elif target.is_dir():
            yield from sorted(p for p in target.rglob("*.py") if "__pycache__" not in p.parts)


@functools.lru_cache(maxsize=None)
def _imports_in_file(path: Path, mtime_ns: int) -> tuple[ImportSite, ...]:
    """Parse each file once per test session (until it changes): several tests scan the tree."""
    return tuple(imports_in_source(path.read_text(encoding="utf-8"), path))


def imports_under(*relative: str) -> list[ImportSite]:
    sites: list[ImportSite] = []
    for path in python_files(*relative):
        sites += _imports_in_file(path, path.stat().st_mtime_ns)
    return sites


def _setup_constant(name: str) -> object:
    """Read the literal ``name = ...`` of setup.py without running setup()."""
    tree = ast.parse((REPO_ROOT / "setup.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise AssertionError(f"setup.py defines no {name}")


def setup_executables() -> dict[str, str]:
    """Read ``EXECUTABLES`` (name -> "module:function") from setup.py."""
    return _setup_constant("EXECUTABLES")


def setup_plugins() -> tuple[str, dict[str, str]]:
    """Read ``PLUGIN_GROUP`` and ``PLUGINS`` (name -> "module[:object]") from setup.py."""
    return _setup_constant("PLUGIN_GROUP"), _setup_constant("PLUGINS")


def _git_visible_files() -> list[str] | None:
    """Tracked and untracked-but-not-ignored files (the working tree as git sees it)."""
    try:
        out = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "ls-files", "-z", "--cached", "--others",
             "--exclude-standard"],
            capture_output=True, check=True, timeout=30,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return [f for f in out.decode().split("\0") if f and (REPO_ROOT / f).is_file()]


def copy_package_source(destination: Path) -> Path:
    """Copy the package source tree to ``destination`` (no venv, git-ignored or build files)."""
    files = _git_visible_files() if (REPO_ROOT / ".git").exists() else None
    if files is None:
        shutil.copytree(REPO_ROOT, destination, ignore=_IGNORED, symlinks=True)
        return destination
    for rel in files:
        target = destination / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO_ROOT / rel, target)
    return destination
