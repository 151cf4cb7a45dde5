"""Running mean / variance observation normaliser (numpy, float64 statistics).

Stored with every checkpoint and folded into the ONNX graph. The env already scales its observation to
about [-1, 1]; some channels have almost no variance (out-of-range beams are a constant 1, static Delta-LiDAR
beams are sensor noise only), so the divisor is floored at ``std_floor``: a channel is amplified at most
``1 / std_floor`` times and sensor noise is not blown up to unit variance.
"""

from __future__ import annotations

import numpy as np


class RunningNormalizer:
    """``y = clip((x - mean) / max(std, std_floor), -clip, clip)`` with parallel-variance updates."""

    def __init__(self, dim: int, clip: float = 10.0, std_floor: float = 0.1, enabled: bool = True):
        self.dim = int(dim)
        self.clip = float(clip)
        self.std_floor = float(std_floor)
        self.enabled = bool(enabled)
        self.mean = np.zeros(self.dim, np.float64)
        self.var = np.ones(self.dim, np.float64)
        self.count = 1e-4
        self._f32_of: tuple | None = None

    def update(self, x: np.ndarray) -> None:
        """Fold a batch ``[N, dim]`` into the statistics (no-op when disabled)."""
        if not self.enabled:
            return
        x = np.asarray(x, np.float64).reshape(-1, self.dim)
        self.merge(x.mean(0), x.var(0), x.shape[0])

    def merge(self, b_mean: np.ndarray, b_var: np.ndarray, b_n: int) -> None:
        """Fold in a batch given by its moments (the rollout actors send these, not their observations)."""
        if not self.enabled or b_n <= 0:
            return
        delta = b_mean - self.mean
        tot = self.count + b_n
        self.mean = self.mean + delta * b_n / tot
        m2 = self.var * self.count + b_var * b_n + delta**2 * self.count * b_n / tot
        self.var = m2 / tot
        self.count = tot

    def scale(self) -> np.ndarray:
        """Per-channel divisor (float64)."""
        return np.maximum(np.sqrt(self.var + 1e-8), self.std_floor)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float32)
        if not self.enabled:
            return x
        if self._f32_of is None or self._f32_of[0] is not self.mean or self._f32_of[1] is not self.var:
            self._f32_of = (self.mean, self.var, self.mean.astype(np.float32), self.scale().astype(np.float32))
        y = (x - self._f32_of[2]) / self._f32_of[3]  # float32 statistics, cached until mean or var is replaced
        return np.clip(y, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict:
        return {
            "dim": self.dim,
            "clip": self.clip,
            "std_floor": self.std_floor,
            "enabled": self.enabled,
            "count": float(self.count),
        }

    def arrays(self) -> dict[str, np.ndarray]:
        return {"mean": self.mean.copy(), "var": self.var.copy()}

    @classmethod
    def from_state(cls, meta: dict, mean: np.ndarray, var: np.ndarray) -> "RunningNormalizer":
        n = cls(int(meta["dim"]), float(meta["clip"]), float(meta["std_floor"]), bool(meta["enabled"]))
        n.mean = np.asarray(mean, np.float64).reshape(n.dim)
        n.var = np.asarray(var, np.float64).reshape(n.dim)
        n.count = float(meta["count"])
        return n
