"""``export_onnx``: a recurrent policy as ONNX with its recurrent state as explicit inputs / outputs.

    export_onnx --policy runs/train/gru_delta_s0/best.safetensors --out gru_delta.onnx [--check]

Graph (batch axis dynamic):
  GRU:   ``obs [B, D], h_in [B, H]``             -> ``action_mean [B, A], value [B], h_out [B, H]``
  LSTM:  ``obs [B, D], h_in [B, H], c_in [B, H]`` -> ``action_mean [B, A], value [B], h_out [B, H], c_out [B, H]``
The observation normaliser is folded into the graph (feed raw env observations), ``action_mean`` is the
deterministic action already clipped to [-1, 1], and the zero state starts an episode. The checkpoint's
metadata (variant, observation layout, ...) is copied into the model's ``metadata_props``.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from uav_common.cli import ArgumentParser, int_range, output_file

from .checkpoint import CheckpointError, LearnedPolicy
from .cli_args import policy_spec
from .model import RecurrentActorCritic
from .normalizer import RunningNormalizer


MIN_OPSET, MAX_OPSET = 14, 20


class OnnxPolicy(nn.Module):
    """Deployment wrapper: normaliser + encoder + one RNN step + heads."""

    def __init__(self, model: RecurrentActorCritic, norm: RunningNormalizer):
        super().__init__()
        self.model = model.eval()
        self.lstm = model.cfg.rnn_type == "lstm"
        self.norm_enabled = norm.enabled
        self.register_buffer("obs_mean", torch.as_tensor(norm.mean.astype(np.float32)))
        self.register_buffer("obs_scale", torch.as_tensor(norm.scale().astype(np.float32)))
        self.obs_clip = float(norm.clip)

    def forward(self, obs: torch.Tensor, h_in: torch.Tensor, c_in: torch.Tensor | None = None):
        x = obs
        if self.norm_enabled:
            x = ((x - self.obs_mean) / self.obs_scale).clamp(-self.obs_clip, self.obs_clip)
        z = self.model.encoder(x).unsqueeze(0)
        if self.lstm:
            out, (h, c) = self.model.rnn(z, (h_in.unsqueeze(0), c_in.unsqueeze(0)))
        else:
            out, h = self.model.rnn(z, h_in.unsqueeze(0))
        core = out[0]
        action = self.model.actor_mean(core).clamp(-1.0, 1.0)
        value = self.model.critic(core).squeeze(-1)
        if self.lstm:
            return action, value, h[0], c[0]
        return action, value, h[0]


def export(policy: LearnedPolicy, path: str | Path, opset: int = 17) -> Path:
    """Write ``policy`` as ONNX to ``path`` (legacy TorchScript exporter: no extra dependencies)."""
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    wrapper = OnnxPolicy(policy.model, policy.obs_norm)
    H = policy.model.cfg.rnn_hidden
    obs = torch.zeros(1, policy.obs_dim)
    h = torch.zeros(1, H)
    inputs = (obs, h, torch.zeros(1, H)) if wrapper.lstm else (obs, h)
    in_names = ["obs", "h_in"] + (["c_in"] if wrapper.lstm else [])
    out_names = ["action_mean", "value", "h_out"] + (["c_out"] if wrapper.lstm else [])
    dyn = {n: {0: "batch"} for n in in_names + out_names}
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # legacy-exporter deprecation and the GRU batch-size note
        torch.onnx.export(
            wrapper,
            inputs,
            str(path),
            input_names=in_names,
            output_names=out_names,
            dynamic_axes=dyn,
            opset_version=opset,
            dynamo=False,
        )
    m = onnx.load(str(path))
    props = {
        "deltanav_meta": json.dumps(
            {
                k: policy.meta.get(k)
                for k in (
                    "variant",
                    "rnn_type",
                    "obs_dim",
                    "observation_layout",
                    "action_layout",
                    "policy_env_kwargs",
                    "steps",
                    "seed",
                    "policy_version",
                )
            },
            default=str,
        ),
        "rnn_type": policy.rnn_type,
        "rnn_hidden": str(H),
    }
    for k, v in props.items():
        e = m.metadata_props.add()
        e.key, e.value = k, v
    onnx.checker.check_model(m)
    onnx.save(m, str(path))
    return path


def check_parity(
    policy: LearnedPolicy, onnx_path: str | Path, steps: int = 50, seed: int = 0, observations: np.ndarray | None = None
) -> float:
    """Roll ``steps`` steps through PyTorch (LearnedPolicy) and onnxruntime side by side, feeding each its own
    recurrent state back; returns the largest absolute difference of action / value / state."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(seed)
    if observations is None:
        observations = rng.uniform(-1, 1, (steps, policy.obs_dim)).astype(np.float32)
    H = policy.model.cfg.rnn_hidden
    lstm = policy.rnn_type == "lstm"
    h, c = np.zeros((1, H), np.float32), np.zeros((1, H), np.float32)
    policy.reset()
    worst = 0.0
    for o in observations[:steps]:
        a_pt, v_pt, _ = policy.step(o)
        feeds = {"obs": o[None].astype(np.float32), "h_in": h}
        if lstm:
            feeds["c_in"] = c
        outs = sess.run(None, feeds)
        a_onnx, v_onnx, h = outs[0], outs[1], outs[2]
        if lstm:
            c = outs[3]
        state_pt = policy._state.numpy()
        state_onnx = np.concatenate([h, c], -1) if lstm else h
        worst = max(
            worst,
            float(np.abs(a_onnx[0] - a_pt).max()),
            abs(float(v_onnx[0]) - v_pt),
            float(np.abs(state_onnx - state_pt).max()),
        )
    return worst


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="export_onnx", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--policy", required=True, type=policy_spec, help="checkpoint path or shipped name (gru_delta, gru, lstm)"
    )
    p.add_argument("--out", required=True, type=output_file, help="output .onnx path")
    p.add_argument(
        "--opset",
        type=int_range(MIN_OPSET, MAX_OPSET),
        default=17,
        help=f"ONNX opset ({MIN_OPSET}-{MAX_OPSET}: what the exporter writes and onnxruntime runs)",
    )
    p.add_argument("--check", action="store_true", help="verify parity with PyTorch over a 50-step rollout")
    args = p.parse_args(argv)
    from .evaluate import load_policy

    try:
        policy = load_policy(args.policy)
    except (CheckpointError, OSError) as e:
        print(f"export_onnx: --policy {args.policy}: {e}", file=sys.stderr)
        return 2
    if not isinstance(policy, LearnedPolicy):
        print(f"export_onnx: --policy {args.policy}: only learned policies can be exported", file=sys.stderr)
        return 2
    out = export(policy, args.out, args.opset)
    print(f"export_onnx: wrote {out} ({out.stat().st_size / 1024:.0f} KiB, {policy.rnn_type}, obs {policy.obs_dim})")
    if args.check:
        err = check_parity(policy, out)
        print(f"export_onnx: parity over 50 steps: max abs diff {err:.2e}")
        if err > 1e-4:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
