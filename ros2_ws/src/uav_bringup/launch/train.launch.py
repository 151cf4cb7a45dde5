# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup train.launch.py [ARG:=VALUE ...]

Profile `train`: N sims in lockstep (namespaces uavK), a bridge (+delta) + policy each, one trainer over all.
The same node set as `./deltanav up train` (both come from uav_bringup.profiles). The arguments:
`ros2 launch uav_bringup train.launch.py --show-args`; the nodes: `python -m uav_bringup.profiles --show train`.
"""

from uav_bringup.launch_description import profile_launch_description


def generate_launch_description():
    return profile_launch_description('train')
