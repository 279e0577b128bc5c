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

"""The ROS-standard docstring check of an ament_python package (ament convention)."""

import pytest
from _packaging_helpers import LINT_PATHS, REPO_ROOT
from ament_pep257.main import main

pytestmark = pytest.mark.slow  # the whole tree (-m linter runs the style checks alone)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO_ROOT)
    rc = main(argv=list(LINT_PATHS))
    assert rc == 0, "Found code style errors / warnings (see the output above)"
