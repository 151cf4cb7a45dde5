"""Node parameters described as data: name, default, one-line description, what is allowed, read-only or not.

Plain Python (no rclpy), so the supervisor, the profiles, the docs and the tests read the same description that
the nodes declare (:mod:`uav_common.node` turns a :class:`Param` into a ROS ``ParameterDescriptor``). The ranges
here are what ROS shows (``ros2 param describe``) and refuses first; the node's plain core checks its whole
configuration again (``validate()``), the same check the in-process env runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

TYPES = ("double", "integer", "bool", "string", "string_array", "double_array")

STANDARD_PARAMETERS = ("use_sim_time",)
"""Parameters every rclpy node declares itself."""


class ConfigError(ValueError):
    """A configuration value a node or CLI refuses; the message names the parameter, the value and what is allowed."""


@dataclass(frozen=True)
class Param:
    """One declared parameter. ``default=None``: declared by type only (unset unless given)."""

    name: str
    default: Any
    description: str
    type: str = ""
    min: float | int | None = None
    max: float | int | None = None
    choices: tuple = ()
    read_only: bool = True
    nonempty: bool = False
    unset: str = ""
    """With ``default=None``: what an unset value means (for the description and the docs)."""

    def __post_init__(self):
        if not self.type:
            object.__setattr__(self, "type", type_of(self.default))
        if self.type not in TYPES:
            raise ValueError(f"parameter {self.name}: unknown type {self.type!r}")

    def allowed(self) -> str:
        """What the parameter accepts, in a few words."""
        if self.choices:
            return "one of " + ", ".join(repr(c) if c == "" else str(c) for c in self.choices)
        if self.type == "bool":
            return "true or false"
        if self.type in ("double", "integer"):
            kind = "a number" if self.type == "double" else "an integer"
            if self.min is not None and self.max is not None:
                return f"{kind} in [{_num(self.min)}, {_num(self.max)}]"
            if self.min is not None:
                return f"{kind} >= {_num(self.min)}"
            if self.max is not None:
                return f"{kind} <= {_num(self.max)}"
            return f"{'a finite number' if self.type == 'double' else 'an integer'}"
        if self.type == "string_array":
            return "a list of strings"
        if self.type == "double_array":
            return "a list of finite numbers"
        return "a non-empty string" if self.nonempty else "a string"

    def check(self, value: Any) -> str | None:
        """The reason ``value`` is refused, or None. Integers are accepted for a double parameter."""
        if value is None:
            return None if self.default is None else f"{self.name} must be set ({self.allowed()})"
        t = type_of(value) if not (self.type == "double" and type_of(value) == "integer") else "double"
        if self.type == "double_array" and t == "double_array" and not all(math.isfinite(v) for v in value):
            return f"{self.name} = {list(value)!r}: expected {self.allowed()}"
        if t != self.type:
            return f"{self.name} = {value!r} is a {t}, expected {self.allowed()}"
        if self.type == "double" and not math.isfinite(value):
            return f"{self.name} = {value!r}: expected {self.allowed()}"
        if self.choices and value not in self.choices:
            return f"{self.name} = {value!r}: expected {self.allowed()}"
        if self.type in ("double", "integer") and (
            (self.min is not None and value < self.min) or (self.max is not None and value > self.max)
        ):
            return f"{self.name} = {value!r} is out of range: expected {self.allowed()}"
        if self.nonempty and not str(value).strip():
            return f"{self.name} is empty: expected {self.allowed()}"
        return None

    def doc_default(self) -> str:
        if self.default is None:
            return f"unset ({self.unset})" if self.unset else "unset"
        if isinstance(self.default, bool):
            return "true" if self.default else "false"
        if isinstance(self.default, str):
            return repr(self.default) if self.default == "" else self.default
        if isinstance(self.default, (list, tuple)):
            return "[" + ", ".join(repr(v) for v in self.default) + "]"
        return _num(self.default)


def type_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return "string_array"
    if isinstance(value, (list, tuple)) and all(isinstance(v, float) for v in value):
        return "double_array"
    return type(value).__name__


def _num(v) -> str:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return f"{v:.1f}"
    return f"{v:,}".replace(",", "_") if isinstance(v, int) and abs(v) >= 100_000 else str(v)


def by_name(params: list[Param] | tuple[Param, ...]) -> dict[str, Param]:
    return {p.name: p for p in params}


def check_parameters(node: str, params: list[Param] | tuple[Param, ...], values: dict[str, Any]) -> dict[str, Any]:
    """``values`` (names -> values, e.g. a profile's) checked against ``params``: unknown names and refused values
    raise :class:`ConfigError`; an integer given for a double parameter comes back as a float."""
    known = by_name(params)
    out = {}
    for name, value in values.items():
        if name in STANDARD_PARAMETERS:
            out[name] = value
            continue
        p = known.get(name)
        if p is None:
            raise ConfigError(
                f"{node}: no parameter {name!r}; its parameters: "
                + ", ".join(sorted(list(known) + list(STANDARD_PARAMETERS)))
            )
        reason = p.check(value)
        if reason:
            raise ConfigError(f"{node}: {reason}")
        out[name] = float(value) if p.type == "double" and type_of(value) == "integer" else value
    return out


def markdown_table(params: list[Param] | tuple[Param, ...]) -> str:
    """The parameters as a Markdown table (name, default, allowed, run-time change, description)."""
    rows = ["| parameter | default | allowed | set at run time | description |", "|---|---|---|---|---|"]
    for p in params:
        cells = [f"`{p.name}`", p.doc_default(), p.allowed(), "no" if p.read_only else "yes", p.description]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)


def check_writable(name: str, path: str) -> None:
    """A file to be written at ``path``: refuse it now (not after the work) when its folder is missing or
    read-only, or when ``path`` is a folder."""
    import os

    if os.path.isdir(path):
        raise ConfigError(f"{name} {path!r} is a folder, expected a file path")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ConfigError(f"{name} {path!r}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"{name} {path!r}: folder {folder} is not writable")


def check_readable_file(name: str, path: str) -> None:
    """An input file at ``path`` that must exist and be readable."""
    import os

    if not os.path.exists(path):
        raise ConfigError(f"{name} {path!r}: no such file")
    if os.path.isdir(path):
        raise ConfigError(f"{name} {path!r} is a folder, expected a file")
    if not os.access(path, os.R_OK):
        raise ConfigError(f"{name} {path!r} is not readable")
