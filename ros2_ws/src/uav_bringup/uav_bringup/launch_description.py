"""The ``ros2 launch`` side of :mod:`uav_bringup.profiles`: one LaunchDescription for any profile.

Every ``launch/<profile>.launch.py`` returns :func:`profile_launch_description`. It declares the profile's launch
arguments (:func:`profiles.launch_arguments`) and builds the launch_ros Node actions from their values at launch
time, so ``ros2 launch`` and ``./deltanav up`` start the same nodes with the same parameters.
"""

from __future__ import annotations

import functools

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from . import profiles


def node_action(spec: profiles.NodeSpec, respawn: bool = False, stop_on_exit: bool = False) -> Node:
    """The launch_ros Node of one profile node; a node that exits leaves the others running (the sim's failsafe
    acts) unless it ends the run or ``stop_on_exit`` asks otherwise."""
    extra = {'respawn': True, 'respawn_delay': 2.0} if respawn and not spec.ends_run else {}
    if spec.ends_run or (stop_on_exit and not respawn):
        extra = {'on_exit': Shutdown()}
    return Node(
        package=spec.package,
        executable=spec.executable,
        name=spec.name,
        namespace=spec.namespace or None,
        parameters=[dict(spec.parameters)],
        remappings=list(spec.remappings),
        arguments=list(spec.arguments),
        output='screen',
        **extra,
    )


def _nodes(context, name: str) -> list[Node]:
    values = {a[0]: LaunchConfiguration(a[0]).perform(context) for a in profiles.launch_arguments(name)}
    respawn = values.pop('respawn') == 'true'
    stop_on_exit = values.pop('stop_on_exit') == 'true'
    overrides = values.pop('overrides')
    return [
        node_action(spec, respawn, stop_on_exit) for spec in profiles.build_from_launch(name, values, overrides).nodes
    ]


def profile_launch_description(name: str) -> LaunchDescription:
    """Launch arguments and nodes of profile ``name``."""
    declared = [
        DeclareLaunchArgument(n, default_value=d, description=h, **({'choices': list(c)} if c else {}))
        for n, d, h, c in profiles.launch_arguments(name)
    ]
    return LaunchDescription(declared + [OpaqueFunction(function=functools.partial(_nodes, name=name))])
