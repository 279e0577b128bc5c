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
ament_python package visionpf_ros.

``ros2 run`` and launch_ros look for executables in ``<prefix>/lib/visionpf_ros/``; each
executable is installed there once, with the absolute path of the installing interpreter in its
``#!`` line, and nothing goes to ``bin/``:

- ``colcon build`` (``setup.py install``/``develop``): the console scripts of ``EXECUTABLES``,
  which setup.cfg's ``install_scripts``/``script_dir`` put in ``lib/visionpf_ros/``.
- ``pip install .`` (a wheel, which ignores setup.cfg and would put console scripts in
  ``bin/``): the wheel carries no console scripts; it installs the same entry points as
  launchers in ``lib/visionpf_ros/`` (data files), written for the interpreter that builds it.
- ``python setup.py launchers --dir D [--source-root R] [--dist-info S]``: the same launchers in
  ``D`` (run.sh's source-tree prefix; ``R`` is put first on ``sys.path``); with ``S``, also a
  minimal ``visionpf_ros_source-<version>.dist-info`` in the folder ``S`` on ``sys.path`` that
  carries the plug-ins, so that a source tree finds them as an install does.

Every route keeps the plug-ins (``PLUGINS``, entry-point group ``visionpf_ros.plugins``), how
visionpf_ros reaches the simulator without importing it (``visionpf_ros/plugins.py``).
"""
from pathlib import Path

from setuptools import Command, find_packages, setup
from setuptools.command.dist_info import dist_info as _dist_info
from setuptools.command.editable_wheel import editable_wheel as _editable_wheel

try:
    from setuptools.command.bdist_wheel import bdist_wheel as _bdist_wheel  # setuptools >= 70.1
except ImportError:
    try:
        from wheel.bdist_wheel import bdist_wheel as _bdist_wheel
    except ImportError:  # no wheel package (a colcon-only machine): no wheel builds either
        _bdist_wheel = None

PACKAGE = "visionpf_ros"
HERE = Path(__file__).resolve().parent

# executable name (in lib/visionpf_ros/) -> "module:function"
EXECUTABLES = {
    "sim_node": "sim_node.node:main",
    "line_detector": "visionpf_ros.nodes.line_detector:main",
    "controller": "visionpf_ros.nodes.controller:main",
    "recorder": "visionpf_ros.nodes.recorder:main",
    "visualizer": "visionpf_ros.nodes.visualizer:main",
    "bringup": "visionpf_ros.bringup.system:main",
    "experiment": "visionpf_ros.experiment.run:main",
    "plot": "visionpf_ros.experiment.plots:main",
    "sweep": "visionpf_ros.sweep.cli:main",
}

# plug-in name -> "module[:object]", entry-point group PLUGIN_GROUP (visionpf_ros/plugins.py)
PLUGIN_GROUP = "visionpf_ros.plugins"
PLUGINS = {
    "closed_loop": "sim_node.closed_loop",  # the sweep's core fidelity (a ClosedLoop)
    "sim_node": "sim_node.node",            # the simulator node's module (SimNode, main)
    "world": "sim_node.world",              # world files (load_world, WorldError)
}
VERSION = "0.1.0"
ENTRY_POINTS = {
    "console_scripts": [f"{name} = {target}" for name, target in EXECUTABLES.items()],
    PLUGIN_GROUP: [f"{name} = {target}" for name, target in PLUGINS.items()],
}

LAUNCHER = '''#!{python}
"""ros2 run {package} {name} -> {target} (launcher written by setup.py)."""
import sys
{path}
from {module} import {function}

if __name__ == "__main__":
    sys.exit({function}())
'''


def write_launchers(directory: Path, source_root: str = "") -> list[str]:
    """One executable launcher per entry of ``EXECUTABLES`` in ``directory``, for this Python."""
    import sys

    directory.mkdir(parents=True, exist_ok=True)
    path = f"sys.path.insert(0, {source_root!r})\n" if source_root else ""
    written = []
    for name, target in EXECUTABLES.items():
        module, function = target.split(":")
        launcher = directory / name
        launcher.write_text(LAUNCHER.format(python=sys.executable, package=PACKAGE, name=name,
                                            target=target, path=path, module=module,
                                            function=function), encoding="utf-8")
        launcher.chmod(0o755)
        written.append(str(launcher))
    return written


def write_dist_info(folder: Path) -> Path:
    """
    Write ``<folder>/visionpf_ros_source-<version>.dist-info``: the plug-ins, and nothing else.

    For a source tree on ``sys.path`` (run.sh): importlib.metadata then finds the plug-ins as
    in an install. Its own name keeps pip off it: installing or uninstalling visionpf_ros in
    the same environment (``pip install --prefix`` too) leaves it in place.
    """
    import os
    import shutil
    import tempfile

    name = f"{PACKAGE}_source"
    folder.mkdir(parents=True, exist_ok=True)
    # Written beside, then renamed: a process reading the metadata meanwhile sees one or the other.
    staging = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=folder))
    dist = folder / f"{name}-{VERSION}.dist-info"
    plugins = "".join(f"{line}\n" for line in ENTRY_POINTS[PLUGIN_GROUP])
    contents = {
        "METADATA": f"Metadata-Version: 2.1\nName: {name}\nVersion: {VERSION}\n"
                    "Summary: the plug-ins of a visionpf_ros source tree (written by run.sh)\n",
        "entry_points.txt": f"[{PLUGIN_GROUP}]\n{plugins}",
        "INSTALLER": "run.sh\n",
    }
    for file_name, text in contents.items():
        (staging / file_name).write_text(text, encoding="utf-8")
    record = [f"{dist.name}/{file_name},," for file_name in (*contents, "RECORD")]
    (staging / "RECORD").write_text("\n".join(record) + "\n", encoding="utf-8")
    staging.chmod(0o755)
    retired = []
    for path in list(folder.glob(f"{name}-*.dist-info")):
        retired.append(Path(tempfile.mkdtemp(prefix=f".{name}-old-", dir=folder)))
        os.rename(path, retired[-1] / path.name)
    os.rename(staging, dist)
    for path in retired:
        shutil.rmtree(path)
    return dist


class _WithoutConsoleScripts:
    """Wheel-shaped builds carry only the plug-ins: pip would put console scripts in ``bin/``."""

    def finalize_options(self) -> None:
        self.distribution.entry_points = {PLUGIN_GROUP: ENTRY_POINTS[PLUGIN_GROUP]}
        super().finalize_options()


if _bdist_wheel is not None:
    class bdist_wheel(_WithoutConsoleScripts, _bdist_wheel):
        """A wheel whose executables are launchers in ``lib/visionpf_ros/`` (data files)."""

        def run(self) -> None:
            build_base = Path(self.get_finalized_command("build").build_base)
            launchers = write_launchers(build_base / "launchers" / PACKAGE)
            self.distribution.data_files.append((f"lib/{PACKAGE}", launchers))
            super().run()


class editable_wheel(_WithoutConsoleScripts, _editable_wheel):
    """``pip install -e .``: no executables (use ./run.sh or colcon --symlink-install)."""


class dist_info(_WithoutConsoleScripts, _dist_info):
    """The metadata pip prepares before a wheel build matches the wheel's."""


class launchers(Command):
    """``setup.py launchers --dir D [--source-root R]``: write the launchers into ``D``."""

    description = "write the executables' launchers into a directory"
    user_options = [("dir=", None, "target directory"),
                    ("source-root=", None, "put this directory first on sys.path"),
                    ("dist-info=", None, "also write the plug-ins' dist-info into this folder")]

    def initialize_options(self) -> None:
        self.dir = None
        self.source_root = ""
        self.dist_info = ""

    def finalize_options(self) -> None:
        if not self.dir:
            raise ValueError("launchers needs --dir")

    def run(self) -> None:
        write_launchers(Path(self.dir), self.source_root)
        if self.dist_info:
            write_dist_info(Path(self.dist_info))


def files(directory: str, pattern: str = "*") -> list[str]:
    """Regular files only (a sub-directory in data_files would break the install), sorted."""
    return sorted(str(p.relative_to(HERE)) for p in (HERE / directory).glob(pattern)
                  if p.is_file())


setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    package_data={"visionpf_ros.core.vision.tape": ["confidence.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", files("config")),
        (f"share/{PACKAGE}/config/worlds", files("config/worlds")),  # world_file:=.../worlds/x
        (f"share/{PACKAGE}/launch", files("launch")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="visionpf_ros developers",
    maintainer_email="visionpf_ros@example.invalid",
    description="Adaptive vision-based path following (Lapierre, Soetanto & Pascoal, ECC 2003) "
                "for ROS 2 Jazzy",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points=ENTRY_POINTS,
    cmdclass={"editable_wheel": editable_wheel, "dist_info": dist_info, "launchers": launchers,
              **({"bdist_wheel": bdist_wheel} if _bdist_wheel is not None else {})},
)
