"""ruff over the repository (rules and layout in ruff.toml): any lint finding or unformatted file fails the test."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def ruff_command():
    exe = Path(sys.executable).with_name('ruff')
    if exe.is_file():
        return [str(exe)]
    found = shutil.which('ruff')
    if found:
        return [found]
    pytest.fail('ruff is not installed (tools/requirements.txt pins it; run ./deltanav setup)')


def test_ruff_check_passes():
    res = subprocess.run(
        [*ruff_command(), 'check', '--no-cache', '--output-format', 'concise', '.'],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, f'ruff found problems (ruff check --fix fixes some):\n{res.stdout}{res.stderr}'


def test_ruff_format_check_passes():
    res = subprocess.run(
        [*ruff_command(), 'format', '--check', '--no-cache', '.'], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, f'files not in ruff format (`ruff format .` rewrites them):\n{res.stdout}{res.stderr}'
