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

"""ament_python package definition of manip_dynamics."""

from glob import glob

from setuptools import find_packages
from setuptools import setup

package_name = 'manip_dynamics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The parameter schema is read at run time (manip_dynamics/node/schema.py).
    package_data={'manip_dynamics.node': ['dynamics_node_parameters.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    # ROS packages and Pinocchio come from apt on a ROS 2 install and from
    # requirements.txt on the pip path; they are deliberately not listed here.
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='manip_dynamics maintainers',
    maintainer_email='maintainers@manip-dynamics.org',
    description='Full manipulator dynamics (B, C, g, friction, J^T h_e, tau) served over ROS 2.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'dynamics_node = manip_dynamics.node.entry:dynamics_node',
            'dynamics_terms = manip_dynamics.tools.terms_report:main',
            'dynamics_plot = manip_dynamics.tools.plot:main',
            'demo_joint_states = manip_dynamics.demo.demo_source:main',
            'dynamics_live_view = manip_dynamics.demo.live_view:main',
            'dynamics_record = manip_dynamics.demo.recorder:main',
            'dynamics_demo = manip_dynamics.demo.launcher:main',
            'dynamics_identify = manip_dynamics.tools.entry:identify',
            'dynamics_excitation = manip_dynamics.tools.entry:excitation',
            'dynamics_trajectory = manip_dynamics.tools.dynamics_trajectory:main',
        ],
    },
)
