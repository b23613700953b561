# Copyright 2026 The pickplace_ros Authors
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

"""Packaging of the pickplace_ros ament_python package."""

from glob import glob

from setuptools import find_namespace_packages
from setuptools import setup

package_name = 'pickplace_ros'

setup(
    name=package_name,
    version='0.1.0',
    # Namespace-aware search, so the package installs whether or not pickplace_ros/ has an
    # __init__.py.
    packages=find_namespace_packages(include=[package_name, package_name + '.*'],
                                     exclude=['*.__pycache__']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='pickplace_ros maintainers',
    maintainer_email='maintainers@pickplace-ros.invalid',
    description='Jerk-limited pick-and-place trajectory planner node for ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'pickplace_planner = pickplace_ros.node:main',
            'pickplace_demo = pickplace_ros.demo:main',
        ],
    },
)
