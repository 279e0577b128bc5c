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
The ROS-standard flake8 check of an ament_python package (ament_flake8's config).

It runs in a child process: flake8 forks its checkers, and a fork of a test process that
already runs threads (a Dask client, rclpy executors) can deadlock.
"""

import subprocess
import sys

import pytest
from _packaging_helpers import LINT_PATHS, REPO_ROOT

pytestmark = pytest.mark.slow  # the whole tree (-m linter runs the style checks alone)


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8() -> None:
    proc = subprocess.run([sys.executable, "-m", "ament_flake8.main", *LINT_PATHS],
                          cwd=REPO_ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"code style errors / warnings:\n{proc.stdout}{proc.stderr}"
