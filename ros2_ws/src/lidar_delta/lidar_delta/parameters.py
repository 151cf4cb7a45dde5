"""The parameters of ``delta_node`` (plain data: read by the node, the supervisor, the docs and the tests).

The node builds a :class:`~lidar_delta.stream.DeltaStream` from them, whose ``validate()`` is the check.
"""

from uav_common.parameters import Param

DELTA_NODE = (
    Param("num_beams", 360, "beams per scan (a scan with another count is dropped)", min=1, max=100_000),
    Param("range_max", 5.0, "m: ranges are clipped to this, no return reads as this", min=0.01, max=1000.0),
    Param("max_pose_age", 0.1, "s: how close to a scan's stamp its pose must be", min=0.001, max=10.0, read_only=False),
    Param("max_wait", 0.05, "s of wall time a scan waits for its odometry", min=0.0, max=10.0, read_only=False),
)

NODES = {"delta_node": DELTA_NODE}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""
