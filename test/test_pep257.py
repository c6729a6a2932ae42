# Copyright 2026 manip_dynamics contributors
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


"""Linter as a test: docstrings follow PEP 257 (pydocstyle, as ament_pep257)."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_pep257():
    """Every module, class and public function has a PEP 257 docstring."""
    targets = [p for p in ('manip_dynamics', 'test', 'bench', 'setup.py')
               if os.path.exists(os.path.join(REPO, p))]
    done = subprocess.run(
        [sys.executable, '-m', 'pydocstyle', '--convention=pep257',
         '--add-ignore=D105,D107'] + targets,
        cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f'pydocstyle found:\n{done.stdout}{done.stderr}'
