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


"""Linter as a test: flake8 with ament_flake8's settings (Google import order, 99 columns)."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_flake8():
    """The package, tests, benchmarks and launch files pass flake8 (setup.cfg settings)."""
    targets = [p for p in ('manip_dynamics', 'test', 'bench', 'launch', 'setup.py')
               if os.path.exists(os.path.join(REPO, p))]
    # The settings (99 columns, google import order, single quotes, the application
    # modules) are setup.cfg's [flake8] section, which flake8 reads from REPO.
    done = subprocess.run([sys.executable, '-m', 'flake8'] + targets,
                          cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f'flake8 found:\n{done.stdout}{done.stderr}'
