"""Command-line arguments checked where they are parsed: argparse ``type=`` functions with ranges and path checks,
and a parser whose usage error is one line and exit code 2.

Also the check that an output folder can take what a command will write (``check_free_space``).

Plain Python (no rclpy). A refused value is an ``argparse.ArgumentTypeError``, which argparse reports as
``PROG: error: argument --NAME: REASON`` with exit code 2, before any work starts.
"""

from __future__ import annotations

import argparse
import math
import os
from typing import Callable


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse.ArgumentParser`` whose usage error is one line (``--help`` still prints the usage)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _named(fn: Callable, name: str) -> Callable:
    fn.__name__ = name  # argparse names the type in "invalid <name> value" messages
    return fn


def _bounds(lo, hi, kind: str) -> str:
    if lo is not None and hi is not None:
        return f"{kind} in [{lo}, {hi}]"
    if lo is not None:
        return f"{kind} >= {lo}"
    if hi is not None:
        return f"{kind} <= {hi}"
    return kind


def int_range(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """An integer in ``[lo, hi]`` (either bound may be None)."""
    want = _bounds(lo, hi, "an integer")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}") from None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"expected {want}, got {value}")
        return value

    return _named(parse, "integer")


def float_range(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False) -> Callable[[str], float]:
    """A finite number in ``[lo, hi]`` (``lo_open``: ``(lo, hi]``)."""
    want = _bounds(lo, hi, "a number")
    if lo_open:
        want = f"a number > {lo}" if hi is None else f"a number in ({lo}, {hi}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}") from None
        if (
            not math.isfinite(value)
            or (lo is not None and (value <= lo if lo_open else value < lo))
            or (hi is not None and value > hi)
        ):
            raise argparse.ArgumentTypeError(f"expected {want}, got {text}")
        return value

    return _named(parse, "number")


def existing_file(text: str) -> str:
    """A file that exists and is readable."""
    if not text:
        raise argparse.ArgumentTypeError("empty path")
    if not os.path.exists(text):
        raise argparse.ArgumentTypeError(f"{text!r}: no such file")
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected a file")
    if not os.access(text, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is not readable")
    return text


def existing_dir(text: str) -> str:
    """A folder that exists."""
    if not text or not os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r}: no such folder")
    return text


def output_file(text: str) -> str:
    """A file to be written: refused now when it is a folder or its folder cannot be created or written."""
    if not text:
        raise argparse.ArgumentTypeError("empty path")
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected a file path")
    _creatable(os.path.dirname(os.path.abspath(text)), text)
    return text


def output_dir(text: str) -> str:
    """A folder to be written into (created if needed): refused now when that cannot work."""
    if not text:
        raise argparse.ArgumentTypeError("empty path")
    if os.path.exists(text) and not os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a file, expected a folder")
    _creatable(os.path.abspath(text), text)
    return text


def _creatable(folder: str, text: str) -> None:
    """``folder`` exists and is writable, or its nearest existing parent is a writable folder."""
    probe = folder
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if not os.path.isdir(probe):
        raise argparse.ArgumentTypeError(f"{text!r}: {probe} is not a folder")
    if not os.access(probe, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text!r}: {probe} is not writable")


def check_free_space(folder: str | os.PathLike, need_bytes: int, *, label: str, refusal: str) -> None:
    """Fail early, with a clear message, when ``folder`` cannot take ``need_bytes`` of output: create it, then
    write (and remove) a probe of that size, which catches a read-only folder, a full disk and a file-size limit
    alike. Raises :class:`OSError` reading ``<label> <folder> cannot take N MiB (<cause>); <refusal>``."""
    probe = os.path.join(folder, f".write-probe-{os.getpid()}")
    try:
        os.makedirs(folder, exist_ok=True)
        with open(probe, "wb") as f:
            chunk = b"\0" * (1 << 20)
            left = int(need_bytes)
            while left > 0:
                f.write(chunk[: min(left, len(chunk))])
                left -= len(chunk)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        raise OSError(
            exc.errno, f"{label} {folder} cannot take {need_bytes / 2**20:.0f} MiB ({exc.strerror or exc}); {refusal}"
        ) from exc
    finally:
        try:
            os.unlink(probe)
        except OSError:
            pass


def nonempty(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty value")
    return text
