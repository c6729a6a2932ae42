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


"""Linter as a test: every source file carries the Apache-2.0 header, as declared."""

import os
import xml.etree.ElementTree as ElementTree

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEADER = ('# Copyright 2026 manip_dynamics contributors\n#\n'
          '# Licensed under the Apache License, Version 2.0 (the "License");\n')


def python_files():
    """Yield every Python file of the package, tests, benchmarks and setup.py."""
    yield os.path.join(REPO, 'setup.py')
    for top in ('manip_dynamics', 'test', 'bench'):
        for root, _, files in os.walk(os.path.join(REPO, top)):
            for name in sorted(files):
                if name.endswith('.py'):
                    yield os.path.join(root, name)


def test_copyright_headers():
    """Each Python file starts with the Apache-2.0 header."""
    missing = []
    for path in python_files():
        with open(path, encoding='utf-8') as stream:
            if not stream.read(len(HEADER)) == HEADER:
                missing.append(os.path.relpath(path, REPO))
    assert not missing, f'files without the Apache-2.0 header: {missing}'


def test_license_is_declared_consistently():
    """package.xml, setup.py and the LICENSE file agree on Apache-2.0."""
    root = ElementTree.parse(os.path.join(REPO, 'package.xml')).getroot()
    assert [e.text for e in root.findall('license')] == ['Apache-2.0']
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as stream:
        assert "license='Apache-2.0'" in stream.read()
    with open(os.path.join(REPO, 'LICENSE'), encoding='utf-8') as stream:
        assert 'Apache License' in stream.read(200)
