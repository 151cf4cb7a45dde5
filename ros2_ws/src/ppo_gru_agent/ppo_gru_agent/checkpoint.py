"""Checkpoints: one safetensors file = weights + normaliser (+ optimiser state) + JSON metadata.

* Format: safetensors (tensors only, never a pickle). The JSON metadata lives in the safetensors header
  under the key ``deltanav`` (so one file, one atomic ``os.replace``); a readable copy is written next to
  it as ``<name>.json`` for humans (it is never read back).
* Tensor keys: ``model.<param>`` (RecurrentActorCritic state dict), ``obs_norm.mean`` / ``obs_norm.var``
  (float64), and in training checkpoints ``optim.<param index>.<exp_avg|exp_avg_sq|step>``.
* Integrity: the metadata holds a SHA-256 over every tensor's name, dtype, shape and bytes; loading
  refuses a file whose header or data is truncated or corrupt, whose tensors do not match the model the
  metadata describes, or whose values are not finite, with a :class:`CheckpointError`.
* Atomic save: write ``<path>.tmp-<pid>``, flush + fsync, ``os.replace`` onto the target, fsync the directory; the
  next save deletes the temporary file of a writer that was killed (SIGKILL) before its rename.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save
from uav_common.cli import check_free_space

from .model import ModelConfig, RecurrentActorCritic, RolloutSampler
from .normalizer import RunningNormalizer

FORMAT = "deltanav-ppo-gru/1"
META_KEY = "deltanav"


class CheckpointError(RuntimeError):
    """A checkpoint could not be read or does not describe a valid policy."""


def _digest(tensors: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for k in sorted(tensors):
        t = tensors[k].detach().contiguous().cpu()
        h.update(f"{k}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def to_bytes(tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> bytes:
    """Serialise tensors + metadata (adds ``format`` and ``sha256``) to safetensors bytes."""
    tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
    meta = dict(meta, format=FORMAT, sha256=_digest(tensors))
    return st_save(tensors, metadata={META_KEY: json.dumps(meta, sort_keys=True, default=_json_default)})


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.ndarray,)):
        return o.tolist()
    if isinstance(o, (tuple, set)):
        return list(o)
    if isinstance(o, Path):
        return str(o)
    return repr(o)


def remove_stale_temporaries(path: str | os.PathLike) -> None:
    """Delete ``<path>.tmp-<pid>`` files of writers that no longer run: a writer killed by SIGKILL between its
    write and its rename cannot clean up after itself. A file whose pid is alive (perhaps another writer) stays."""
    path = Path(path)
    for tmp in path.parent.glob(f"{path.name}.tmp-*"):
        pid = tmp.name.rsplit("-", 1)[-1]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            try:
                tmp.unlink()
            except OSError:
                pass
        except OSError:  # alive, but not ours to signal
            pass


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old file or the new one, never a mix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # disk full, read-only, killed mid-write: no partial file is left behind
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


def check_output_dir(path: str | os.PathLike, need_bytes: int = 16 << 20) -> None:
    """Fail early, with a clear message, when ``path`` cannot take the files a run will write (``OSError``)."""
    check_free_space(path, need_bytes, label="output folder", refusal="nothing was started")


def save_checkpoint(
    path: str | os.PathLike,
    model: RecurrentActorCritic,
    obs_norm: RunningNormalizer,
    meta: dict[str, Any],
    optimizer: torch.optim.Optimizer | None = None,
) -> None:
    """Atomically save a policy (and optionally the optimiser state for ``--resume``)."""
    tensors: dict[str, torch.Tensor] = {f"model.{k}": v for k, v in model.state_dict().items()}
    arr = obs_norm.arrays()
    tensors["obs_norm.mean"] = torch.as_tensor(arr["mean"])
    tensors["obs_norm.var"] = torch.as_tensor(arr["var"])
    meta = dict(meta)
    meta["model"] = model.cfg.to_dict()
    meta["obs_norm"] = obs_norm.state_dict()
    meta["param_count"] = sum(p.numel() for p in model.parameters())
    if optimizer is not None:
        sd = optimizer.state_dict()
        for pid, st in sd["state"].items():
            for k, v in st.items():
                tensors[f"optim.{pid}.{k}"] = torch.as_tensor(v).reshape(-1) if k == "step" else v
        meta["optim_param_groups"] = sd["param_groups"]
    data = to_bytes(tensors, meta)
    atomic_write(path, data)
    side = Path(path).with_suffix(".json")
    atomic_write(side, json.dumps(json.loads(st_meta_of(data)), indent=2, sort_keys=True).encode())


def st_meta_of(data: bytes) -> str:
    n = int.from_bytes(data[:8], "little")
    return json.loads(data[8 : 8 + n])["__metadata__"][META_KEY]


def from_bytes(data: bytes, source: str = "<bytes>") -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Parse and verify checkpoint bytes. Returns ``(tensors, meta)``; raises :class:`CheckpointError`."""
    if len(data) < 8:
        raise CheckpointError(f"{source}: truncated checkpoint ({len(data)} bytes)")
    n = int.from_bytes(data[:8], "little")
    if n <= 0 or 8 + n > len(data):
        raise CheckpointError(f"{source}: truncated or corrupt checkpoint header (header {n} B, file {len(data)} B)")
    try:
        header = json.loads(data[8 : 8 + n])
        meta = json.loads(header["__metadata__"][META_KEY])
    except Exception as e:
        raise CheckpointError(f"{source}: not a deltanav checkpoint (bad header: {e})") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{source}: unknown checkpoint format {meta.get('format')!r} (want {FORMAT})")
    ends = [v["data_offsets"][1] for k, v in header.items() if k != "__metadata__"]
    if 8 + n + (max(ends) if ends else 0) != len(data):
        raise CheckpointError(
            f"{source}: truncated checkpoint: expected {8 + n + max(ends or [0])} bytes, found {len(data)}"
        )
    try:
        tensors = st_load(data)
    except Exception as e:
        raise CheckpointError(f"{source}: corrupt checkpoint data: {e}") from None
    if _digest(tensors) != meta.get("sha256"):
        raise CheckpointError(f"{source}: checksum mismatch (corrupt checkpoint)")
    return tensors, meta


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read and verify a checkpoint file (see :func:`from_bytes`)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise CheckpointError(f"{path}: cannot read checkpoint: {e}") from None
    return from_bytes(data, str(path))


def build_model(
    tensors: dict[str, torch.Tensor], meta: dict[str, Any], source: str = "checkpoint"
) -> tuple[RecurrentActorCritic, RunningNormalizer]:
    """Instantiate the model and normaliser a verified checkpoint describes; refuse any shape mismatch."""
    try:
        cfg = ModelConfig.from_dict(meta["model"])
        with torch.device("meta"):  # shapes only: the weights come from the checkpoint, the random init is skipped
            model = RecurrentActorCritic(cfg)
    except Exception as e:
        raise CheckpointError(f"{source}: bad model description: {e}") from None
    want = model.state_dict()
    got = {k[len("model.") :]: v for k, v in tensors.items() if k.startswith("model.")}
    missing, extra = sorted(set(want) - set(got)), sorted(set(got) - set(want))
    if missing or extra:
        raise CheckpointError(f"{source}: tensors do not match the model (missing {missing}, unexpected {extra})")
    for k, v in want.items():
        if tuple(got[k].shape) != tuple(v.shape):
            raise CheckpointError(f"{source}: wrong shape for {k}: {tuple(got[k].shape)} != expected {tuple(v.shape)}")
        if not torch.isfinite(got[k]).all():
            raise CheckpointError(f"{source}: non-finite values in {k}")
    model.load_state_dict({k: got[k].to(v.dtype) for k, v in want.items()}, assign=True)
    model.eval()
    try:
        nm = meta["obs_norm"]
        mean, var = tensors["obs_norm.mean"].numpy(), tensors["obs_norm.var"].numpy()
        if mean.shape != (cfg.obs_dim,) or var.shape != (cfg.obs_dim,) or int(nm["dim"]) != cfg.obs_dim:
            raise ValueError(f"normaliser shape {mean.shape}/{var.shape} != ({cfg.obs_dim},)")
        if not (np.isfinite(mean).all() and np.isfinite(var).all() and (var >= 0).all()):
            raise ValueError("non-finite or negative normaliser statistics")
        norm = RunningNormalizer.from_state(nm, mean, var)
    except Exception as e:
        raise CheckpointError(f"{source}: bad normaliser: {e}") from None
    return model, norm


def load_optimizer_state(
    optimizer: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], meta: dict[str, Any]
) -> None:
    """Restore Adam state saved by :func:`save_checkpoint` (raises CheckpointError if absent/mismatched)."""
    if "optim_param_groups" not in meta:
        raise CheckpointError("checkpoint has no optimiser state (not a training checkpoint)")
    state: dict[int, dict[str, torch.Tensor]] = {}
    for k, v in tensors.items():
        if k.startswith("optim."):
            _, pid, name = k.split(".", 2)
            state.setdefault(int(pid), {})[name] = v.reshape(()) if name == "step" else v.clone()
    # hyper-parameters and state from the checkpoint; how the step runs (fused, foreach) stays this optimiser's
    groups = [
        {**saved, **{k: own[k] for k in ("fused", "foreach") if k in own}}
        for saved, own in zip(meta["optim_param_groups"], optimizer.param_groups)
    ]
    try:
        optimizer.load_state_dict({"state": state, "param_groups": groups})
    except Exception as e:
        raise CheckpointError(f"optimiser state does not match: {e}") from None


class LearnedPolicy:
    """A trained policy behind the shared Policy protocol (``reset()``, ``act(obs)``).

    Step-by-step use: keeps the recurrent state between ``act`` calls; ``reset()`` clears it at an episode
    start. ``act`` returns the deterministic action ``clip(mean, -1, 1)`` unless ``deterministic=False``
    (then a Gaussian sample, clipped). ``step`` also returns value and log-prob (for the ROS policy node)."""

    def __init__(
        self,
        model: RecurrentActorCritic,
        obs_norm: RunningNormalizer,
        meta: dict[str, Any],
        deterministic: bool = True,
        source: str = "",
    ):
        self.model, self.obs_norm, self.meta = model.eval(), obs_norm, meta
        self.deterministic = deterministic
        self.variant: str = meta.get("variant", "unknown")
        self.name: str = meta.get("name") or self.variant
        self.rnn_type: str = model.cfg.rnn_type
        self.obs_dim: int = model.cfg.obs_dim
        self.action_dim: int = model.cfg.action_dim
        self.policy_version: int = int(meta.get("policy_version", 0))
        self.observation_layout = meta.get("observation_layout")
        self.action_layout = meta.get("action_layout")
        #: env kwargs that define the observation / action spaces this policy was trained on
        self.env_kwargs: dict[str, Any] = dict(meta.get("policy_env_kwargs", {}))
        self.source = source
        self._gen = torch.Generator().manual_seed(int(meta.get("seed", 0)))
        self._sampler: tuple | None = None  # (log-std tensor, its version, RolloutSampler)
        self.reset()

    @classmethod
    def from_checkpoint(cls, path: str | os.PathLike, deterministic: bool = True) -> "LearnedPolicy":
        tensors, meta = load_checkpoint(path)
        model, norm = build_model(tensors, meta, str(path))
        return cls(model, norm, meta, deterministic, source=str(path))

    @classmethod
    def from_bytes(cls, data: bytes, deterministic: bool = True) -> "LearnedPolicy":
        """From ``PolicyWeights.data`` (format ``safetensors``)."""
        tensors, meta = from_bytes(bytes(data), "<policy weights>")
        model, norm = build_model(tensors, meta, "<policy weights>")
        return cls(model, norm, meta, deterministic, source="<bytes>")

    def reset(self) -> None:
        self._state = self.model.initial_state(1)

    def sampler(self) -> RolloutSampler:
        """The action distribution's sampler (numpy, bit for bit ``DiagGaussian``'s numbers), built again only when
        the model's log-std changed: a training model's optimiser step or a weight load changes it in place, and
        that bumps the tensor's version."""
        p = self.model.actor_logstd
        if self._sampler is None or self._sampler[0] is not p or self._sampler[1] != p._version:
            self._sampler = (p, p._version, RolloutSampler(self.model, self._gen))
        return self._sampler[2]

    def step(self, obs: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Advance one step. Returns ``(action in [-1,1]^A, value, log_prob of the unclipped action)``."""
        return self.step_sample(obs)[:3]

    @torch.no_grad()
    def step_sample(self, obs: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray]:
        """Advance one step. Returns ``(action in [-1,1]^A, value, log_prob, sample)``: ``sample`` is the
        UNCLIPPED Gaussian sample (the mean when deterministic) whose log-probability ``log_prob`` is; the
        env / vehicle gets the clipped action, PPO's ratio needs the sample (what the policy node puts in
        ``AgentStep.action``; the in-process PPO stores the same)."""
        obs = np.asarray(obs, np.float32).reshape(-1)
        if obs.shape[0] != self.obs_dim:
            raise ValueError(
                f"observation has {obs.shape[0]} values, policy {self.name!r} expects {self.obs_dim}"
                f" (env kwargs {self.env_kwargs})"
            )
        x = torch.as_tensor(self.obs_norm(obs)).unsqueeze(0)
        mean, value, self._state = self.model.step(x, self._state)
        sampler, mean = self.sampler(), mean.numpy()
        if self.deterministic:
            a, logp = mean, sampler.log_prob(mean, mean)
        else:
            a, logp = sampler.sample(mean)
        return (np.clip(a, -1.0, 1.0)[0].astype(np.float32), float(value[0]), float(logp[0]), a[0].astype(np.float32))

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.step(obs)[0]


class AwaitingWeights:
    """Placeholder policy of a node that waits for a trainer's weights on ``agent/policy`` (policy spec
    ``topic:<variant>``): zero action (hold), version 0 (no trainer publishes it, so its steps are never
    trained on), the variant's observation layout. It has no recurrent state, so the first weights start from
    zeros."""

    def __init__(self, variant: str, deterministic: bool = True):
        from . import VARIANTS

        if variant not in VARIANTS:
            raise CheckpointError(f"policy 'topic:{variant}': unknown variant (one of {sorted(VARIANTS)})")
        from uav_sim.observation import observation_layout

        self.variant = self.name = variant
        self.env_kwargs = dict(VARIANTS[variant][1])
        self.obs_dim = sum(n for _, n in observation_layout(bool(self.env_kwargs.get("delta_lidar"))))
        self.action_dim = 4
        self.policy_version = 0
        self.deterministic = deterministic

    def reset(self) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(self.action_dim, np.float32)
