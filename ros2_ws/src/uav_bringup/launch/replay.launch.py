# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup replay.launch.py [ARG:=VALUE ...]

Profile `replay`: replay a recorded bag (scan, odometry) into delta + policy, no sim.
The same node set as `./deltanav up replay` (both come from uav_bringup.profiles). The arguments:
`ros2 launch uav_bringup replay.launch.py --show-args`; the nodes: `python -m uav_bringup.profiles --show replay`.
"""

from uav_bringup.launch_description import profile_launch_description


def generate_launch_description():
    return profile_launch_description('replay')
