"""argparse ``type=`` checks of the agent's CLIs (train, evaluate, compare, export_onnx): env kwargs and policies.

The numeric and path checks are :mod:`uav_common.cli`'s; these know the env and the checkpoints.
"""

from __future__ import annotations

import argparse
import ast
import inspect

from uav_common.cli import existing_file, float_range, int_range, output_dir, output_file  # noqa: F401 (re-exported)

from . import VARIANTS


def _env_keywords() -> set[str]:
    from uav_sim.env import UavNavEnv

    return set(inspect.signature(UavNavEnv.__init__).parameters) - {"self", "render_mode"}


def env_arg(text: str) -> str:
    """``KEY=VALUE`` for the env: a known UavNavEnv keyword gets its value checked by the env itself (as it would
    be at the first reset, but now); another keyword is left to the env the command builds."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        value = ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        value = raw
    if key in _env_keywords():
        from uav_sim.env import UavNavEnv

        try:
            UavNavEnv(**{key: value}).close()
        except (TypeError, ValueError) as e:
            raise argparse.ArgumentTypeError(f"{key}={value!r}: {e}") from None
    return text


def add_env_arg(parser: argparse.ArgumentParser, help: str) -> None:
    """The repeatable ``--env-arg KEY=VALUE`` option of the commands that build the env (train, evaluate)."""
    parser.add_argument("--env-arg", action="append", default=[], metavar="KEY=VALUE", type=env_arg, help=help)


def policy_spec(text: str) -> str:
    """``baseline``, a shipped name or a checkpoint file that exists (its contents are checked when loaded)."""
    if text == "baseline" or text in VARIANTS:
        return text
    if not text:
        raise argparse.ArgumentTypeError("empty policy")
    try:
        return existing_file(text)
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(
            f"{e} (expected a checkpoint path, baseline or one of {', '.join(VARIANTS)})"
        ) from None


def _range_types(ranges: dict[str, tuple], defaults: dict) -> dict:
    out = {}
    for name, (lo, hi) in ranges.items():
        integer = isinstance(defaults.get(name), int) and not isinstance(defaults.get(name), bool)
        out[name] = int_range(int(lo), int(hi)) if integer else float_range(lo, hi)
    return out


def ppo_types() -> dict:
    """``train``'s PPOConfig options, with the bounds PPOConfig.validate checks."""
    import dataclasses

    from .ppo_config import PPO_RANGES, PPOConfig

    return _range_types(PPO_RANGES, {f.name: f.default for f in dataclasses.fields(PPOConfig)})


MODEL_TYPES = {
    "rnn_hidden": int_range(1, 4096),
    "log_std_init": float_range(-20.0, 5.0),
    "log_std_min": float_range(-20.0, 5.0),
    "log_std_max": float_range(-20.0, 5.0),
}
"""``train``'s ModelConfig options."""

TRAIN_TYPES = {
    "seed": int_range(0),
    "out": output_dir,
    "init_from": existing_file,
    "eval_every": int_range(0),
    "eval_episodes": int_range(1, 100_000),
    "eval_seed": int_range(1_000_000),
}
"""``train``'s run options (eval_seed: the held-out seeds start at 1_000_000, train.EVAL_SEED_BASE)."""
