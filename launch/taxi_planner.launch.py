"""Launch the planner, the mock aircraft and a route publisher (ROS 2 installs only).

ros2 launch taxi_planner taxi_planner.launch.py route:=/path/to/route.geojson
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    config = os.path.join(get_package_share_directory("taxi_planner"), "config",
                          "taxi_planner.yaml")
    route = LaunchConfiguration("route")
    time_scale = LaunchConfiguration("time_scale")
    return LaunchDescription([
        DeclareLaunchArgument("route", default_value="reference"),
        DeclareLaunchArgument("time_scale", default_value="1.0"),
        Node(package="taxi_planner", executable="planner", name="taxi_planner",
             parameters=[config]),
        Node(package="taxi_planner", executable="mock_aircraft", name="mock_aircraft",
             parameters=[{"time_scale": time_scale}]),
        Node(package="taxi_planner", executable="route_publisher", name="route_publisher",
             parameters=[{"route": route}]),
    ])
