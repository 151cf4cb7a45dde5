"""Make the package and the shared test helpers (``tests/``: toy_envs) importable when pytest runs from a source
checkout (no colcon install needed)."""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PKG_ROOT = os.path.dirname(HERE)
TESTS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(PKG_ROOT))), "tests")
for p in (PKG_ROOT, os.path.join(os.path.dirname(PKG_ROOT), "uav_sim"), TESTS):
    if p not in sys.path:
        sys.path.insert(0, p)
# spawned env workers inherit the path through the environment
os.environ["PYTHONPATH"] = os.pathsep.join(
    [PKG_ROOT, TESTS] + [x for x in os.environ.get("PYTHONPATH", "").split(os.pathsep) if x]
)

import torch  # noqa: E402

torch.set_num_threads(1)
