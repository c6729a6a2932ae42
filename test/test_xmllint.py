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


"""package.xml checks: well-formed XML, format 3, and what colcon will see.

There is no xmllint binary on the pip path, so well-formedness is checked
with the standard library and validity with catkin_pkg, the parser colcon
uses: a package.xml it rejects (an invalid maintainer e-mail is enough)
silently degrades the package to plain Python with no ament hooks.
"""

import os
import xml.etree.ElementTree as ElementTree

from catkin_pkg.package import parse_package

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_package_xml_well_formed_format_3():
    """package.xml parses and declares format 3."""
    root = ElementTree.parse(os.path.join(REPO, 'package.xml')).getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'


def test_package_xml_valid_for_colcon():
    """catkin_pkg accepts package.xml as an ament_python package with the run deps."""
    package = parse_package(os.path.join(REPO, 'package.xml'))
    package.validate()
    assert package.name == 'manip_dynamics'
    assert package.get_build_type() == 'ament_python'
    exec_depends = {d.name for d in package.exec_depends}
    for dep in ('rclpy', 'sensor_msgs', 'std_msgs', 'geometry_msgs', 'trajectory_msgs',
                'pinocchio', 'example-robot-data'):
        assert dep in exec_depends, dep
    assert 'python3-pytest' in {d.name for d in package.test_depends}
