"""Intervals for the comparison: Wilson for success rates, bootstrap over seeds and episodes for means, and a
paired bootstrap for the difference of two policies flown on the same episodes.

Values come as ``per_seed``: one array per training seed, each holding one value per test episode, with episode
``i`` of every array flown on the same episode seed. Resampling seeds, then episodes, keeps both sources of
variation in the interval: a lucky training seed and a lucky set of test episodes.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion; (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes <= 0 else max(0.0, centre - half)  # exact ends where rounding would leave 1e-18
    hi = 1.0 if successes >= n else min(1.0, centre + half)
    return (lo, hi)


def _as_matrix(per_seed: Sequence[Sequence[float]]) -> np.ndarray:
    rows = [np.asarray(v, dtype=np.float64) for v in per_seed]
    if not rows or any(len(r) != len(rows[0]) or len(r) == 0 for r in rows):
        raise ValueError("per_seed wants one or more arrays of equal, non-zero length")
    return np.stack(rows)


def bootstrap_mean(
    per_seed: Sequence[Sequence[float]], resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float, float]:
    """(mean, lo, hi): the pooled mean and its bootstrap interval, seeds resampled, then episodes."""
    x = _as_matrix(per_seed)
    rng = np.random.default_rng(seed)
    s, n = x.shape
    seeds = rng.integers(0, s, size=(resamples, s))
    episodes = rng.integers(0, n, size=(resamples, s, n))
    means = x[seeds[:, :, None], episodes].mean(axis=(1, 2))
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(x.mean()), float(lo), float(hi)


def paired_bootstrap_difference(
    a: Sequence[Sequence[float]],
    b: Sequence[Sequence[float]],
    resamples: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """(mean(a) - mean(b), lo, hi) for two policies flown on the same test episodes.

    Each resample draws one set of episode indices for both (the pairing: a hard episode is hard for both) and
    the training seeds of each policy independently (they are different runs).
    """
    xa, xb = _as_matrix(a), _as_matrix(b)
    if xa.shape[1] != xb.shape[1]:
        raise ValueError(f"paired values need the same episodes: {xa.shape[1]} vs {xb.shape[1]}")
    rng = np.random.default_rng(seed)
    n = xa.shape[1]
    episodes = rng.integers(0, n, size=(resamples, n))
    seeds_a = rng.integers(0, xa.shape[0], size=(resamples, xa.shape[0]))
    seeds_b = rng.integers(0, xb.shape[0], size=(resamples, xb.shape[0]))
    mean_a = xa[seeds_a[:, :, None], episodes[:, None, :]].mean(axis=(1, 2))
    mean_b = xb[seeds_b[:, :, None], episodes[:, None, :]].mean(axis=(1, 2))
    diff = mean_a - mean_b
    lo, hi = np.quantile(diff, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(xa.mean() - xb.mean()), float(lo), float(hi)
