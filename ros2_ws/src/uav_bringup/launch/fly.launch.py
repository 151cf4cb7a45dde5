# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup fly.launch.py [ARG:=VALUE ...]

Profile `fly`: sim + bridge + delta + policy: one vehicle flies the shipped policy (the default graph).
The same node set as `./deltanav up fly` (both come from uav_bringup.profiles). The arguments:
`ros2 launch uav_bringup fly.launch.py --show-args`; the nodes: `python -m uav_bringup.profiles --show fly`.
"""

from uav_bringup.launch_description import profile_launch_description


def generate_launch_description():
    return profile_launch_description('fly')
