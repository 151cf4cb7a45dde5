"""``container``: several deltanav nodes in one process on one executor, as a ROS 2 component container hosts them.

    ./deltanav run uav_bringup container \\
        --node 'offboard_bridge bridge_node --ros-args -r __node:=bridge -r __ns:=/uav0 -p fcu_url:=udp://...' \\
        --node 'lidar_delta delta_node --ros-args -r __node:=delta -r __ns:=/uav0' \\
        --node 'ppo_gru_agent policy_node --ros-args -r __node:=policy -r __ns:=/uav0 -p policy:=baseline'

Each ``--node`` is one shell-quoted string: package, executable, then that node's own arguments, exactly what the
node would get as its process's command line. They become the node's local arguments (``Node(cli_args=...)``,
applied before the container's global ones), so every node keeps the name, namespace, parameters and remappings it
has when it runs alone; ``--ros-args`` after the ``--node`` options are the container's, for every node. The
component of ``PKG EXE`` is ``COMPONENT`` of the module ``PKG.EXE`` (the executable's own module), a Node class that
takes rclpy's Node keyword arguments; a node's ``start_helpers`` runs as in its own process
(:func:`uav_common.node.spin_nodes`).

Messages between the hosted nodes still go through DDS (rclpy has no intra-process path), inside one participant.
One process means one fate: a crash of one node ends them all, so profiles compose only on request
(``./deltanav up fly --compose``); the sim, the autopilot whose failsafe must outlive a dead policy, never joins.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import shlex
import sys

COMPONENT_ATTRIBUTE = "COMPONENT"


class ComponentError(ValueError):
    pass


def parse_node(text: str) -> tuple[str, str, list[str]]:
    """``'PKG EXE ARGS...'`` -> ``(PKG, EXE, ARGS)``."""
    try:
        words = shlex.split(text)
    except ValueError as e:
        raise ComponentError(f"--node {text!r}: {e}") from None
    if len(words) < 2:
        raise ComponentError(f"--node {text!r}: expected 'PACKAGE EXECUTABLE [ARGS...]'")
    return words[0], words[1], words[2:]


def node_argument(package: str, executable: str, args: list[str]) -> str:
    """The ``--node`` value for a node run with ``args`` (the inverse of :func:`parse_node`)."""
    return shlex.join([package, executable, *args])


def component(package: str, executable: str):
    """The Node class that ``PKG EXE`` runs."""
    try:
        module = importlib.import_module(f"{package}.{executable}")
    except ImportError as e:
        raise ComponentError(f"{package} {executable}: no module {package}.{executable} ({e})") from None
    cls = getattr(module, COMPONENT_ATTRIBUTE, None)
    if cls is None:
        raise ComponentError(
            f"{package} {executable}: {package}.{executable} has no {COMPONENT_ATTRIBUTE} (it cannot be composed)"
        )
    return cls


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args
    from uav_common.node import run_nodes

    argv = list(sys.argv if argv is None else argv)
    ap = argparse.ArgumentParser(
        prog="container",
        description="Run several deltanav nodes in one process on one executor (a component container).",
    )
    ap.add_argument(
        "--node",
        action="append",
        default=[],
        metavar="'PKG EXE [ARGS...]'",
        required=True,
        help="a node and its own arguments, one shell-quoted string (repeatable; built in this order)",
    )
    args = ap.parse_args(remove_ros_args(argv)[1:])
    try:
        nodes = [parse_node(text) for text in args.node]
        classes = [component(pkg, exe) for pkg, exe, _ in nodes]
    except ComponentError as e:
        print(f"container: error: {e}", file=sys.stderr)
        return 2
    makers = []
    for cls, (pkg, exe, node_args) in zip(classes, nodes):
        make = functools.partial(cls, cli_args=node_args)
        make.__name__ = exe  # named in a configuration error that comes before the node has its name
        makers.append(make)
    return run_nodes(makers, argv)


if __name__ == "__main__":
    sys.exit(main())
