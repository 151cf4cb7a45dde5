# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup mavlink.launch.py [ARG:=VALUE ...]

Profile `mavlink`: bridge + delta + policy against an external autopilot (PX4 SITL or hardware) at fcu_url.
The same node set as `./deltanav up mavlink` (both come from uav_bringup.profiles). The arguments:
`ros2 launch uav_bringup mavlink.launch.py --show-args`; the nodes: `python -m uav_bringup.profiles --show mavlink`.
"""

from uav_bringup.launch_description import profile_launch_description


def generate_launch_description():
    return profile_launch_description('mavlink')
