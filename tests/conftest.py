"""Cross-package tests: make the shared helpers in this folder importable (pytest runs in importlib mode), here and
in the processes the tests start (toy_envs in a training run's env workers)."""

import os
import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
sys.path.insert(0, HERE)
os.environ["PYTHONPATH"] = os.pathsep.join(
    [HERE] + [x for x in os.environ.get("PYTHONPATH", "").split(os.pathsep) if x]
)
