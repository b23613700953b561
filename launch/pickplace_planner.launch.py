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

"""
Start the pickplace_planner node.

    ros2 launch pickplace_ros pickplace_planner.launch.py
    ros2 launch pickplace_ros pickplace_planner.launch.py \
        params_file:=my_planner.yaml node_name:=planner_left namespace:=cell1 log_level:=debug

A params file names the node it is for: its top-level key must be the node's full name (the
installed config/planner.yaml says pickplace_planner) or the wildcard /**; a node it does not
name starts with the declared defaults. Ctrl-C (launch forwards SIGINT) ends the node cleanly.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch.substitutions import PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    """Return the launch description: four arguments and the planner node."""
    arguments = [
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution(
                [FindPackageShare('pickplace_ros'), 'config', 'planner.yaml']),
            description='YAML parameters file of the planner (limits, update_rate, ...)'),
        DeclareLaunchArgument(
            'node_name', default_value='pickplace_planner',
            description='name of the node: its services and topics are /<namespace>/<name>/...'),
        DeclareLaunchArgument(
            'namespace', default_value='', description='namespace of the node (empty: none)'),
        DeclareLaunchArgument(
            'log_level', default_value='info',
            description='logger level: debug, info, warn, error or fatal'),
    ]
    planner = Node(
        package='pickplace_ros',
        executable='pickplace_planner',
        name=LaunchConfiguration('node_name'),
        namespace=LaunchConfiguration('namespace'),
        parameters=[LaunchConfiguration('params_file')],
        ros_arguments=['--log-level', LaunchConfiguration('log_level')],
        # The node's log lines as they come, in colour on a terminal.
        output='screen',
        emulate_tty=True,
    )
    return LaunchDescription(arguments + [planner])
