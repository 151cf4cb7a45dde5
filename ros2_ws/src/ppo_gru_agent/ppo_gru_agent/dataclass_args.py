"""argparse options generated from a dataclass whose fields carry attribute docstrings (CleanRL style)."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
import typing
from typing import Callable


def field_docs(cls) -> dict[str, str]:
    """``{field: docstring}`` from the string literal that follows each annotated field in the class body."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for a, b in zip(body, body[1:]):
        if (
            isinstance(a, ast.AnnAssign)
            and isinstance(a.target, ast.Name)
            and isinstance(b, ast.Expr)
            and isinstance(b.value, ast.Constant)
            and isinstance(b.value.value, str)
        ):
            docs[a.target.id] = " ".join(b.value.value.split())
    return docs


def _base_type(tp):
    if isinstance(tp, str):
        tp = eval(tp, vars(typing))  # annotations are strings under `from __future__ import annotations`
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) in (typing.Union, getattr(__import__("types"), "UnionType", None)) and args:
        return args[0], True
    return tp, False


def add_dataclass_args(
    parser: argparse.ArgumentParser,
    cls,
    skip: set[str] = frozenset(),
    aliases: dict[str, list[str]] | None = None,
    choices: dict[str, list] | None = None,
    types: dict[str, Callable] | None = None,
) -> None:
    """Add ``--field-name`` for every field of ``cls`` with ``default=SUPPRESS`` (so only the options the
    user gave appear in the namespace; see :func:`given_fields`). ``types``: a field's argparse ``type=`` (a
    range check, say) instead of its annotation's."""
    docs = field_docs(cls)
    group = parser.add_argument_group(cls.__name__, (cls.__doc__ or "").strip().splitlines()[0])
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        names = [f"--{f.name.replace('_', '-')}"] + list((aliases or {}).get(f.name, []))
        tp, optional = _base_type(f.type)
        help_ = f"{docs.get(f.name, '')} (default: {f.default})"
        if tp is bool:
            group.add_argument(
                *names, dest=f.name, action=argparse.BooleanOptionalAction, default=argparse.SUPPRESS, help=help_
            )
        else:
            conv = (types or {}).get(f.name) or (tp if tp in (int, float, str) else str)
            if optional:

                def conv(x, _t=conv):  # noqa: E306
                    return None if x.lower() == "none" else _t(x)

            group.add_argument(
                *names,
                dest=f.name,
                type=conv,
                default=argparse.SUPPRESS,
                help=help_,
                choices=(choices or {}).get(f.name),
            )


def given_fields(ns: argparse.Namespace, cls) -> dict:
    """The dataclass fields the user set on the command line."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in vars(ns).items() if k in names}
