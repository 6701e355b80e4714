"""ROS 2 launch file: biped_dynamics_node with a parameter file, and optionally the demo gait.

    ros2 launch launch_scripts/biped_dynamics.launch.py [demo:=true] [namespace:=/biped]
        [params_file:=config/node_params.yaml] [config_file:=config/small_biped.yaml]

The binaries are this repository's `target/release/` (cargo build --release), or set
`bin_dir:=`. Plain ExecuteProcess actions, so no ament package is needed; the commands
themselves come from biped_launch_common.py (tested without ROS 2 launch).
"""

import os
import sys

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import biped_launch_common as common  # noqa: E402


def launch_setup(context):
    values = {k: LaunchConfiguration(k).perform(context) for k in common.DEFAULTS}
    return [ExecuteProcess(name=name, cmd=argv, output="screen") for name, argv in common.commands(**values)]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v) for k, v in common.DEFAULTS.items()]
        + [OpaqueFunction(function=launch_setup)]
    )
