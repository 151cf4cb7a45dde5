"""The ROS parameters of uav_bringup's executables: none (record and replay take command-line arguments)."""

NODES = {"record": (), "replay": ()}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""
