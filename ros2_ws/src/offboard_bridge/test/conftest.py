"""Make the shared test helpers in the repository's ``tests/`` (kinematic_sitl) importable."""

import sys
from pathlib import Path

TESTS = str(Path(__file__).resolve().parents[4] / "tests")
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)
