#!/bin/bash
# deltanav image entrypoint: the ROS 2 Jazzy underlay, then the deltanav workspace, then the command.
set -e
# shellcheck disable=SC1091
source "/opt/ros/${ROS_DISTRO:-jazzy}/setup.bash"
# shellcheck disable=SC1091
source /opt/deltanav/ros2_ws/install/setup.bash
exec "$@"
