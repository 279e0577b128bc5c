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
Check a node's ROS arguments before rclpy parses them: one line naming what is wrong.

rclpy raises on a parameter file it cannot parse (a traceback of 16 lines that names rcl's
C sources). :func:`problem` reads each ``--params-file`` itself first (not found, not UTF-8,
not YAML: with the line and column; not a mapping of node names), then lets rcl parse the
arguments and keeps the first sentence of its complaint.
"""
from __future__ import annotations

import re
from typing import Iterator, Optional, Sequence

import yaml
from rclpy.utilities import remove_ros_args

BAD_ARGUMENTS = 2  # the exit status for arguments a node cannot start with (argparse's)
# rcl's complaints end in the C sources' locations: ", at /path/parse.c:818, at ..."
_SOURCE_LOCATION = re.compile(r"(,? at /\S+:\d+)+\s*$")
_PARAMS_FILE = re.compile(r"Couldn't parse params file: '--params-file (.*)'\. Error: (.*)")


def params_files(args: Sequence[str]) -> Iterator[str]:
    """Yield the paths given as ``--params-file PATH`` inside ``--ros-args`` sections."""
    in_ros_args = False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(args):
            yield args[i + 1]


def params_file_problem(path: str) -> Optional[str]:
    """Return why ``path`` is no parameter file rclpy can read (None: it may be one)."""
    try:
        with open(path, encoding="utf-8") as stream:
            content = yaml.safe_load(stream)
    except OSError as err:
        return f"parameter file {path} cannot be read: {err.strerror or err}"
    except UnicodeDecodeError as err:
        return f"parameter file {path} is not UTF-8 text (byte {err.start})"
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = "" if mark is None else f" (line {mark.line + 1}, column {mark.column + 1})"
        what = getattr(err, "problem", None) or str(err).splitlines()[0]
        return f"parameter file {path} is not YAML: {what}{where}"
    if content is not None and not isinstance(content, dict):
        return (f"parameter file {path} is no parameter file: its top level is a "
                f"{type(content).__name__}, not '<node name>: ros__parameters: ...'")
    return None


def problem(args: Sequence[str]) -> Optional[str]:
    """Return why rclpy cannot start a node with ``args`` (None: it can), in one line."""
    for path in params_files(args):
        found = params_file_problem(path)
        if found is not None:
            return found
    try:
        remove_ros_args(list(args))
    except Exception as err:  # noqa: BLE001 - rclpy's RCLInvalidROSArgsError and kin
        text = " ".join(str(err).split())
        text = _SOURCE_LOCATION.sub("", text)
        text = text.replace("Failed to parse ROS arguments: ", "")
        params_file = _PARAMS_FILE.search(text)
        if params_file is not None:
            return f"parameter file {params_file[1]} is invalid: {params_file[2]}"
        return f"invalid ROS arguments: {text}"
    return None
