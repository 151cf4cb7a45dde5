"""``compare``: the paper's comparison of PPO-LSTM, PPO-GRU and PPO-GRU-Delta, two ablations and the baseline.

    compare                      # the whole plan of results/paper_comparison/PROTOCOL.md
    compare --resume             # go on after a kill: finished runs are kept, an interrupted one resumes
    compare --resume --stages test report figures     # (re)test and report what has finished

The plan is a list of training runs (run sets x seeds) trained one at a time with one recipe. After each run it
tests the run's validation-selected checkpoint (``best``) and its last one on the same held-out episodes of the
corridor and the unseen tunnel, copies the run's record into ``--out``, and rewrites the report
(``summary.json``, ``comparison.md``). Every finished piece is a file, so a killed comparison loses at most the
update and the episode in progress. Stages: ``train`` (with the per-run tests and report), ``test``, ``report``,
``figures``, ``sweep`` (robustness), ``ship`` (copy the selected checkpoints into the package).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .cli_args import float_range, int_range

WORLDS = ("corridor", "tunnel")
CHECKPOINTS = ("best", "last")
"""``best``: the validation-selected checkpoint; ``last``: the run's final one."""

ROLLOUT = ("--num-envs", "16", "--workers", "2")
"""The rollout layout of every run."""
ENV_AND_VALIDATION = (
    "--env-arg",
    "lidar_noise_std=0.01",
    "--env-arg",
    "corridor_narrowing=1.0",
    "--eval-every",
    "1000000",
    "--eval-episodes",
    "100",
    "--eval-seed",
    "6000000",
)
"""The training env and the validation that picks each run's best checkpoint, the same in every run."""
RECIPE = (
    *ROLLOUT,
    "--guide",
    "baseline",
    "--guide-coef",
    "10",
    "--guide-steps",
    "1250000",
    "--log-std-init",
    "-1.6",
    "--ent-coef",
    "0",
    *ENV_AND_VALIDATION,
)
"""The one training recipe of every run (PROTOCOL.md); the budget comes from --total-steps."""
NO_GUIDE = (*ROLLOUT, "--ent-coef", "0.01", *ENV_AND_VALIDATION)
"""The guide ablation: pure PPO with the paper's Table 1 entropy and the default initial std."""


@dataclasses.dataclass(frozen=True)
class RunSet:
    name: str
    """Name of the set (results, rows, run folders ``<name>_s<seed>``)."""
    variant: str
    """``train --variant``."""
    label: str
    """Column label in the tables and plots."""
    train_args: tuple[str, ...]
    """Every run's train arguments besides variant, seed, budget and output folder."""
    ablation: bool = False


RUN_SETS = (
    RunSet("gru_delta", "gru_delta", "PPO-GRU-Delta", RECIPE),
    RunSet("gru", "gru", "PPO-GRU", RECIPE),
    RunSet("lstm", "lstm", "PPO-LSTM", RECIPE),
    RunSet("gru_delta_noguide", "gru_delta", "GRU-Delta, no guide", NO_GUIDE, ablation=True),
    RunSet(
        "gru_delta_raw",
        "gru_delta",
        "GRU-Delta, raw delta",
        RECIPE + ("--env-arg", "delta_registration=False"),
        ablation=True,
    ),
)
SETS_BY_NAME = {s.name: s for s in RUN_SETS}
BASELINE = "baseline"
PAIRS = (
    ("gru_delta", "gru"),
    ("gru_delta", "lstm"),
    ("gru", "lstm"),
    ("gru_delta", "gru_delta_noguide"),
    ("gru_delta", "gru_delta_raw"),
    ("gru_delta", BASELINE),
    ("gru", BASELINE),
    ("lstm", BASELINE),
)
"""The paired differences the report gives (A - B on the same test episodes)."""
METRICS = (  # (summary key, per-episode key, label, scale, format)
    ("success_rate", "success", "success %", 100.0, "{:.1f}"),
    ("avg_collisions", "collisions", "collisions / episode", 1.0, "{:.2f}"),
    ("avg_distance_to_goal_m", "distance_to_goal_m", "final distance to goal (m)", 1.0, "{:.2f}"),
    ("trajectory_length_m", "trajectory_length_m", "path length (m)", 1.0, "{:.1f}"),
    ("smoothness", "smoothness", "smoothness (rad)", 1.0, "{:.2f}"),
)
KEEP_TRAJECTORIES = 8
"""Test episodes per world whose paths are kept (the trajectory figure)."""


@dataclasses.dataclass(frozen=True)
class Run:
    run_set: RunSet
    seed: int

    @property
    def name(self) -> str:
        return f"{self.run_set.name}_s{self.seed}"


def plan(sets: list[RunSet], variant_seeds: int, ablation_seeds: int) -> list[Run]:
    """Runs in training order: seed 0 of every variant, then seed 1, ...; the ablations after, seed by seed."""
    runs = []
    for ablation, n in ((False, variant_seeds), (True, ablation_seeds)):
        for seed in range(n):
            runs += [Run(s, seed) for s in sets if s.ablation == ablation]
    return runs


# ------------------------------------------------------------------------------------------- train
def run_summary(run_dir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def run_finished(run_dir: Path, total_steps: int) -> bool:
    s = run_summary(run_dir)
    return bool(s) and not s.get("interrupted") and int(s.get("env_steps", 0)) >= total_steps


def train_command(run: Run, total_steps: int, run_dir: Path, extra: list[str]) -> list[str]:
    return [
        sys.executable,
        "-m",
        "ppo_gru_agent.train",
        "--variant",
        run.run_set.variant,
        "--seed",
        str(run.seed),
        "--total-steps",
        str(total_steps),
        *run.run_set.train_args,
        *extra,
        "--out",
        str(run_dir),
        "--resume",
        "--no-progress",
    ]


def _die_with_parent() -> None:
    """In the child: SIGTERM when compare dies (even by SIGKILL), so no orphan trains on; and SIGINT back to its
    default, which a compare started in the background (``&``) would otherwise pass on as ignored, so that the
    child can stop at an update when compare is interrupted."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def last_progress(run_dir: Path) -> tuple[int, float]:
    """(steps, wall seconds) of a run's last progress.csv row; (0, 0) before its first update."""
    try:
        with open(run_dir / "progress.csv") as f:
            rows = list(csv.DictReader(f))
        return (int(float(rows[-1]["steps"])), float(rows[-1]["time_s"])) if rows else (0, 0.0)
    except (OSError, KeyError, ValueError, IndexError):
        return (0, 0.0)


def fmt_duration(seconds: float) -> str:
    seconds = max(0, int(seconds))
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min" if seconds >= 3600 else f"{seconds // 60} min"


def train_run(
    run: Run, index: int, runs: list[Run], total_steps: int, run_dir: Path, extra: list[str], report_every: float
) -> None:
    """Train one run to its budget in a child process, printing progress with an ETA for the whole plan."""
    run_dir.mkdir(parents=True, exist_ok=True)
    cmd = train_command(run, total_steps, run_dir, extra)
    print(f"compare: [{index + 1}/{len(runs)}] training {run.name}: {' '.join(cmd[3:])}", flush=True)
    t0 = time.time()
    samples = [(t0, last_progress(run_dir)[0])]  # (time, steps): the rate is taken over the last few reports
    with open(run_dir / "train.log", "a") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent)
        try:
            next_report = t0 + report_every
            while proc.poll() is None:
                time.sleep(0.2)
                if time.time() >= next_report:
                    next_report += report_every
                    steps, wall = last_progress(run_dir)
                    samples = (samples + [(time.time(), steps)])[-6:]
                    rate = (steps - samples[0][1]) / max(samples[-1][0] - samples[0][0], 1e-9)
                    left = (total_steps - steps) / rate if rate > 0 else float("nan")
                    later = len(runs) - index - 1
                    plan_left = left + later * total_steps / rate if rate > 0 else float("nan")
                    eta = "?" if np.isnan(plan_left) else fmt_duration(plan_left)
                    print(
                        f"compare: [{index + 1}/{len(runs)}] {run.name}: {steps:,}/{total_steps:,} steps, "
                        f"{rate:,.0f} steps/s, {fmt_duration(wall)} trained; plan ETA {eta}",
                        flush=True,
                    )
        except BaseException:  # Ctrl-C or SIGTERM of compare: the child saves its last update and stops
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
    if proc.returncode != 0:
        tail = (run_dir / "train.log").read_text().splitlines()[-15:]
        raise SystemExit(
            f"compare: training {run.name} failed (exit {proc.returncode}); "
            f"{run_dir / 'train.log'} ends:\n" + "\n".join(tail)
        )
    print(f"compare: [{index + 1}/{len(runs)}] {run.name} trained in {fmt_duration(time.time() - t0)}", flush=True)


def copy_run_record(run_dir: Path, out: Path, name: str) -> None:
    """The run's curves, summary and selected checkpoint, into the results (the optimiser state stays behind)."""
    dst = out / "runs" / name
    dst.mkdir(parents=True, exist_ok=True)
    for f in ("progress.csv", "eval.csv", "summary.json", "best.safetensors", "best.json"):
        if (run_dir / f).exists():
            shutil.copyfile(run_dir / f, dst / f".{f}.tmp")
            os.replace(dst / f".{f}.tmp", dst / f)


# -------------------------------------------------------------------------------------------- test
@dataclasses.dataclass(frozen=True)
class TestSpec:
    episodes: int
    seed: int
    lidar_noise_std: float


def test_file(out: Path, name: str, ckpt: str | None, world: str) -> Path:
    return out / "test" / (f"{name}.{ckpt}.{world}.json" if ckpt else f"{name}.{world}.json")


def checkpoint_digest(path: Path) -> str:
    from .checkpoint import load_checkpoint

    return load_checkpoint(path)[1]["sha256"]


def fly_test(
    policy,
    world: str,
    spec: TestSpec,
    env_kwargs: dict[str, Any] | None = None,
    keep_trajectories: int = KEEP_TRAJECTORIES,
    label: str = "",
) -> dict[str, Any]:
    """``spec.episodes`` test episodes, with progress; the paths of the first ``keep_trajectories`` kept."""
    from .evaluation import evaluate_policy

    t0 = time.perf_counter()
    step = max(1, spec.episodes // 4)

    def progress(i: int, m: dict) -> None:
        if (i + 1) % step == 0 and i + 1 < spec.episodes:
            dt = time.perf_counter() - t0
            print(
                f"compare:     {label} {world}: {i + 1}/{spec.episodes} episodes, "
                f"ETA {dt / (i + 1) * (spec.episodes - i - 1):.0f} s",
                flush=True,
            )

    kwargs = {"lidar_noise_std": spec.lidar_noise_std, **(env_kwargs or {})}
    r = evaluate_policy(
        policy,
        world=world,
        episodes=spec.episodes,
        seed=spec.seed,
        env_kwargs=kwargs,
        keep_trajectories=True,
        progress=progress,
    )
    r["trajectories"] = r["trajectories"][:keep_trajectories]
    print(
        f"compare:     {label} {world}: success {r['success_rate']:.1%}, "
        f"{r['avg_collisions']:.2f} collisions/episode ({time.perf_counter() - t0:.0f} s)",
        flush=True,
    )
    return r


def write_json(path: Path, obj: Any) -> None:
    from .checkpoint import atomic_write

    atomic_write(path, json.dumps(obj, indent=1, default=str).encode())


def test_policy(out: Path, name: str, ckpt_name: str | None, ckpt_path: Path | None, spec: TestSpec) -> None:
    """Fly the test episodes of both worlds, skipping a world whose result is on file for this checkpoint."""
    from .baseline import FollowTheGapPolicy
    from .checkpoint import LearnedPolicy

    digest = checkpoint_digest(ckpt_path) if ckpt_path else BASELINE
    want = {**dataclasses.asdict(spec), "checkpoint_sha256": digest}
    policy = None
    for world in WORLDS:
        path = test_file(out, name, ckpt_name, world)
        try:
            if json.loads(path.read_text()).get("protocol") == want:
                continue
        except (OSError, ValueError):
            pass
        if policy is None:
            policy = LearnedPolicy.from_checkpoint(ckpt_path) if ckpt_path else FollowTheGapPolicy()
        r = fly_test(policy, world, spec, label=f"{name}{'.' + ckpt_name if ckpt_name else ''}")
        r["protocol"] = want
        if ckpt_path:
            from .checkpoint import load_checkpoint

            meta = load_checkpoint(ckpt_path)[1]
            r["checkpoint"] = {
                "kind": ckpt_name,
                "steps": meta.get("steps"),
                "wall_time_s": meta.get("wall_time_s"),
                "validation": meta.get("eval"),
            }
        write_json(path, r)


def test_run(run_dir: Path, out: Path, name: str, spec: TestSpec) -> None:
    """Test a run's checkpoints; a run known only from its record in ``out`` (a fresh clone has no runs folder)
    is tested from the record's selected checkpoint, and its last one's tests on file are kept."""
    for ckpt in CHECKPOINTS:
        path = run_dir / f"{ckpt}.safetensors"
        if not path.exists() and ckpt == "best":
            path = out / "runs" / name / "best.safetensors"
        if path.exists():
            test_policy(out, name, ckpt, path, spec)
        elif not all(test_file(out, name, ckpt, w).exists() for w in WORLDS):
            print(f"compare: {name}: no {ckpt} checkpoint and no test of it on file; not tested", file=sys.stderr)


# ------------------------------------------------------------------------------------------ report
def load_tests(out: Path, name: str, seeds: list[int], ckpt: str, world: str) -> list[dict]:
    recs = []
    for seed in seeds:
        p = test_file(out, f"{name}_s{seed}", ckpt, world)
        if p.exists():
            recs.append(json.loads(p.read_text()))
    return recs


def world_statistics(recs: list[dict], seeds: list[int]) -> dict[str, Any]:
    """Pooled and per-seed figures of one set in one world; ``recs`` holds one test result per seed."""
    from .statistics import bootstrap_mean, wilson_interval

    per_ep = [r["per_episode"] for r in recs]
    n = min(len(e) for e in per_ep)
    res: dict[str, Any] = {
        "episodes": n * len(recs),
        "episodes_per_seed": n,
        "test_seed_start": recs[0]["protocol"]["seed"],
    }
    for key, field, *_ in METRICS:
        vals = [[float(e[field]) for e in eps[:n]] for eps in per_ep]
        mean, lo, hi = bootstrap_mean(vals)
        res[key], res[f"{key}_ci95_bootstrap"] = mean, [lo, hi]
        if key == "success_rate":
            k = int(round(sum(sum(v) for v in vals)))
            res["success_ci95"] = list(wilson_interval(k, n * len(recs)))
        else:
            res[f"{key}_ci95"] = [lo, hi]
    res["per_seed"] = []
    for seed, eps in zip(seeds, per_ep):
        k = sum(bool(e["success"]) for e in eps[:n])
        res["per_seed"].append(
            {
                "seed": seed,
                "success_rate": k / n,
                "success_ci95": list(wilson_interval(k, n)),
                "avg_collisions": float(np.mean([e["collisions"] for e in eps[:n]])),
            }
        )
    return res


def episode_matrix(
    out: Path, name: str, seeds: list[int] | None, ckpt: str, world: str, field: str
) -> list[list[float]] | None:
    if name == BASELINE:
        p = test_file(out, BASELINE, None, world)
        recs = [json.loads(p.read_text())] if p.exists() else []
    else:
        recs = load_tests(out, name, seeds or [], ckpt, world)
    if not recs:
        return None
    return [[float(e[field]) for e in r["per_episode"]] for r in recs]


def build_report(out: Path, runs: list[Run], total_steps: int, planned: dict[str, int], command: str) -> dict[str, Any]:
    from .statistics import paired_bootstrap_difference

    report: dict[str, Any] = {
        "protocol": "PROTOCOL.md",
        "command": command,
        "budget_env_steps": total_steps,
        "sets": {},
        "paired": {},
    }
    seeds_of: dict[str, list[int]] = {}
    for s in [r.run_set for r in runs]:
        if s.name in report["sets"]:
            continue
        done = [
            r
            for r in runs
            if r.run_set == s
            and test_file(out, r.name, "best", WORLDS[-1]).exists()
            and test_file(out, r.name, "last", WORLDS[-1]).exists()
        ]
        if not done:
            continue
        seeds = [r.seed for r in done]
        seeds_of[s.name] = seeds
        entry: dict[str, Any] = {
            "label": s.label,
            "variant": s.variant,
            "ablation": s.ablation,
            "seeds": seeds,
            "seeds_planned": planned[s.name],
            "complete": len(seeds) >= planned[s.name],
            "train_args": list(s.train_args),
            "runs": [],
        }
        for r in done:
            summ = json.loads((out / "runs" / r.name / "summary.json").read_text())
            sel = json.loads(test_file(out, r.name, "best", WORLDS[0]).read_text())["checkpoint"]
            entry["runs"].append(
                {
                    "seed": r.seed,
                    "env_steps": summ["env_steps"],
                    "training_time_min": summ["training_time_min"],
                    "selected_steps": sel["steps"],
                    "wall_time_to_selected_min": round(sel["wall_time_s"] / 60.0, 2),
                    "validation": sel["validation"],
                    "machine": summ.get("machine"),
                }
            )
        entry["env_steps"] = [x["env_steps"] for x in entry["runs"]]
        for world in WORLDS:
            w = world_statistics(load_tests(out, s.name, seeds, "best", world), seeds)
            w["last"] = world_statistics(load_tests(out, s.name, seeds, "last", world), seeds)
            entry[world] = w
        report["sets"][s.name] = entry
    for world in WORLDS:
        p = test_file(out, BASELINE, None, world)
        if p.exists():
            b = report["sets"].setdefault(
                BASELINE,
                {"label": "follow-the-gap", "variant": BASELINE, "seeds": [], "env_steps": [0], "complete": True},
            )
            b[world] = world_statistics([json.loads(p.read_text())], [0])
            b[world].pop("per_seed")
    for kind in CHECKPOINTS:
        for world in WORLDS:
            for a, b in PAIRS:
                if a not in report["sets"] or b not in report["sets"]:
                    continue
                pair: dict[str, Any] = {}
                for key, field in (("success", "success"), ("collisions", "collisions")):
                    ma = episode_matrix(out, a, seeds_of.get(a), kind, world, field)
                    mb = episode_matrix(out, b, seeds_of.get(b), kind, world, field)
                    n = min(len(ma[0]), len(mb[0]))
                    d, lo, hi = paired_bootstrap_difference([v[:n] for v in ma], [v[:n] for v in mb])
                    pair[f"{key}_difference"] = d
                    pair[f"{key}_difference_ci95"] = [lo, hi]
                    pair[f"{key}_difference_real"] = bool(lo > 0 or hi < 0)
                report["paired"].setdefault(kind, {}).setdefault(world, {})[f"{a} - {b}"] = pair
    write_json(out / "summary.json", report)
    (out / "comparison.md").write_text(report_markdown(report))
    return report


def _cell(w: dict, key: str, scale: float, fmt: str) -> str:
    ci = w.get("success_ci95" if key == "success_rate" else f"{key}_ci95")
    return f"{fmt.format(w[key] * scale)} [{fmt.format(ci[0] * scale)}, {fmt.format(ci[1] * scale)}]"


def table2(report: dict, kind: str) -> list[str]:
    """The paper's Table 2: one column per set, both worlds, with 95 % intervals."""
    sets = [k for k in list(SETS_BY_NAME) + [BASELINE] if k in report["sets"]]
    head = [
        "| world | metric | " + " | ".join(report["sets"][k]["label"] for k in sets) + " |",
        "| --- | --- |" + " --- |" * len(sets),
    ]
    lines = head
    for world in WORLDS:
        for key, _, label, scale, fmt in METRICS:
            cells = []
            for k in sets:
                w = report["sets"][k].get(world)
                if w and kind == "last" and k != BASELINE:
                    w = w["last"]
                cells.append(_cell(w, key, scale, fmt) if w else "-")
            lines.append(f"| {world} | {label} | " + " | ".join(cells) + " |")
    lines.append(
        "| | seeds x test episodes per world | "
        + " | ".join(
            f"{max(1, len(report['sets'][k]['seeds']))} x {report['sets'][k]['corridor']['episodes_per_seed']}"
            + ("" if report["sets"][k].get("complete", True) else " (incomplete)")
            for k in sets
        )
        + " |"
    )
    lines.append(
        "| | env steps per run | "
        + " | ".join(f"{int(np.mean(report['sets'][k]['env_steps'])):,}" for k in sets)
        + " |"
    )
    return lines


def report_markdown(report: dict) -> str:
    lines = [
        "# Paper comparison: results",
        "",
        f"Protocol: [PROTOCOL.md](PROTOCOL.md). Budget {report['budget_env_steps']:,} env steps per run. "
        "Cells: pooled over seeds and test episodes, with the 95 % interval (success: Wilson; the rest: "
        "bootstrap over seeds, then episodes). Generated by `" + report["command"] + "`.",
        "",
        "## Validation-selected checkpoints",
        "",
    ] + table2(report, "best")
    lines += ["", f"## Last checkpoints ({report['budget_env_steps']:,} steps)", ""] + table2(report, "last")
    lines += [
        "",
        "## Paired differences (A - B on the same test episodes, selected checkpoints)",
        "",
        "| world | A - B | success (points) | collisions / episode | real? |",
        "| --- | --- | --- | --- | --- |",
    ]
    for world, pairs in report["paired"].get("best", {}).items():
        for name, p in pairs.items():
            s, sc = p["success_difference"] * 100, [v * 100 for v in p["success_difference_ci95"]]
            c, cc = p["collisions_difference"], p["collisions_difference_ci95"]
            real = (
                ", ".join(
                    k
                    for k, f in (("success", "success_difference_real"), ("collisions", "collisions_difference_real"))
                    if p[f]
                )
                or "no"
            )
            lines.append(
                f"| {world} | {name} | {s:+.1f} [{sc[0]:+.1f}, {sc[1]:+.1f}] | "
                f"{c:+.2f} [{cc[0]:+.2f}, {cc[1]:+.2f}] | {real} |"
            )
    lines += [
        "",
        "## Runs",
        "",
        "| run | env steps | training (min) | selected at | wall time to selected (min) | validation success |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k, s in report["sets"].items():
        for r in s.get("runs", []):
            v = (r.get("validation") or {}).get("success_rate")
            lines.append(
                f"| {k}_s{r['seed']} | {r['env_steps']:,} | {r['training_time_min']:.1f} | "
                f"{r['selected_steps']:,} | {r['wall_time_to_selected_min']:.1f} | "
                f"{'-' if v is None else f'{v:.0%}'} |"
            )
    return "\n".join(lines) + "\n"


README_BEGIN, README_END = "<!-- paper-comparison-table -->", "<!-- /paper-comparison-table -->"


def readme_table(report: dict) -> list[str]:
    """The short form of Table 2 for the README: success and collisions per world, and the key paired differences
    (success points, then collisions per episode)."""
    lines = [
        "| policy | seeds x episodes | corridor success % | collisions | tunnel success % | collisions |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k in [k for k in list(SETS_BY_NAME) + [BASELINE] if k in report["sets"]]:
        e = report["sets"][k]
        cells = []
        for world in WORLDS:
            cells += [
                _cell(e[world], "success_rate", 100.0, "{:.1f}"),
                _cell(e[world], "avg_collisions", 1.0, "{:.2f}"),
            ]
        seeds = f"{max(1, len(e['seeds']))} x {e['corridor']['episodes_per_seed']}"
        if not e.get("complete", True):
            seeds += f" (of {e['seeds_planned']})"
        lines.append(f"| {e['label']} | {seeds} | " + " | ".join(cells) + " |")
    diffs = []
    for name in ("gru_delta - gru", "gru_delta - lstm"):
        for world in WORLDS:
            p = report["paired"].get("best", {}).get(world, {}).get(name)
            if p:
                s, (slo, shi) = p["success_difference"] * 100, (v * 100 for v in p["success_difference_ci95"])
                c, (clo, chi) = p["collisions_difference"], p["collisions_difference_ci95"]
                diffs.append(f"{name}, {world}: {s:+.1f} [{slo:+.1f}, {shi:+.1f}] / {c:+.2f} [{clo:+.2f}, {chi:+.2f}]")
    if diffs:
        lines += [
            "",
            "Paired differences on the same episodes, success points / collisions (95 %): " + "; ".join(diffs) + ".",
        ]
    return lines


def update_readme(path: Path, report: dict) -> None:
    """Rewrite the block between the README's comparison markers with the current table."""
    text = path.read_text()
    if README_BEGIN not in text or README_END not in text:
        print(f"compare: {path} has no {README_BEGIN} ... {README_END} block; not updated", file=sys.stderr)
        return
    head, rest = text.split(README_BEGIN, 1)
    tail = rest.split(README_END, 1)[1]
    path.write_text(head + README_BEGIN + "\n" + "\n".join(readme_table(report)) + "\n" + README_END + tail)


# ------------------------------------------------------------------------------------------- sweep
SWEEP = {
    "lidar_noise_std": (0.0, 0.01, 0.03, 0.05, 0.1),
    "obstacle_speed_scale": (0.5, 1.0, 1.5, 2.0),
    "num_dynamic_obstacles": (0, 3, 5, 7, 10),
}
"""One factor at a time, the others at the test conditions (PROTOCOL.md)."""


def selected_checkpoint(report: dict, set_name: str, out: Path) -> tuple[int, Path] | None:
    """(seed, path) of a set's run whose selected checkpoint has the best validation score."""
    runs = report["sets"].get(set_name, {}).get("runs", [])
    if not runs:
        return None
    best = max(
        runs,
        key=lambda r: (
            (r["validation"] or {}).get("success_rate", -1.0),
            (r["validation"] or {}).get("ep_reward_mean", -1e9),
            -r["seed"],
        ),
    )
    return best["seed"], out / "runs" / f"{set_name}_s{best['seed']}" / "best.safetensors"


def run_sweep(out: Path, report: dict, sets: list[str], episodes: int, seed: int, noise: float) -> dict:
    from .baseline import FollowTheGapPolicy
    from .checkpoint import LearnedPolicy
    from .statistics import wilson_interval

    policies: dict[str, Any] = {}
    for name in sets:  # seed 0 of each set (PROTOCOL.md), so the sweep need not wait for the later seeds
        path = out / "runs" / f"{name}_s0" / "best.safetensors"
        if path.exists() and 0 in report["sets"].get(name, {}).get("seeds", []):
            policies[name] = path
    policies[BASELINE] = None
    results: dict[str, Any] = {}
    points = [(f, v) for f, vals in SWEEP.items() for v in vals]
    total, done, t0 = len(policies) * len(WORLDS) * len(points), 0, time.time()
    for name, path in policies.items():
        policy = LearnedPolicy.from_checkpoint(path) if path else FollowTheGapPolicy()
        for world in WORLDS:
            for factor, value in points:
                f = out / "sweep" / f"{name}.{world}.{factor}={value}.json"
                want = {"episodes": episodes, "seed": seed, "checkpoint": str(path) if path else BASELINE}
                rec = None
                try:
                    rec = json.loads(f.read_text())
                    rec = rec if rec.get("protocol") == want else None
                except (OSError, ValueError):
                    pass
                if rec is None:
                    spec = TestSpec(episodes, seed, noise if factor != "lidar_noise_std" else float(value))
                    r = fly_test(
                        policy,
                        world,
                        spec,
                        {factor: value},
                        keep_trajectories=0,
                        label=f"sweep {name} {factor}={value}",
                    )
                    k = sum(bool(e["success"]) for e in r["per_episode"])
                    rec = {
                        "protocol": want,
                        "success_rate": k / episodes,
                        "success_ci95": list(wilson_interval(k, episodes)),
                        "avg_collisions": r["avg_collisions"],
                    }
                    write_json(f, rec)
                done += 1
                results.setdefault(name, {}).setdefault(world, {}).setdefault(factor, []).append(
                    {"value": value, **{k: rec[k] for k in ("success_rate", "success_ci95", "avg_collisions")}}
                )
                print(f"compare: sweep {done}/{total} ({fmt_duration(time.time() - t0)})", flush=True)
    write_json(
        out / "robustness.json",
        {
            "episodes": episodes,
            "seed": seed,
            "base_lidar_noise_std": noise,
            "policies": {k: str(v) if v else BASELINE for k, v in policies.items()},
            "results": results,
        },
    )
    from .plots import plot_robustness

    plot_robustness(results, out / "figures" / "robustness.png", {k: label_of(k) for k in results})
    return results


def label_of(name: str) -> str:
    return SETS_BY_NAME[name].label if name in SETS_BY_NAME else "follow-the-gap"


# -------------------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="compare", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sets", nargs="+", default=[s.name for s in RUN_SETS], choices=list(SETS_BY_NAME), help="run sets of the plan"
    )
    ap.add_argument("--variant-seeds", type=int_range(1, 1000), default=3, help="seeds per variant set (0, 1, ...)")
    ap.add_argument("--ablation-seeds", type=int_range(0, 1000), default=2, help="seeds per ablation set")
    ap.add_argument("--total-steps", type=int_range(1), default=6_000_000, help="env-step budget of every run")
    ap.add_argument(
        "--train-arg",
        action="append",
        default=[],
        help="extra argument appended to every run's train command (repeatable; tests use it)",
    )
    ap.add_argument("--test-episodes", type=int_range(1), default=200, help="test episodes per world and checkpoint")
    ap.add_argument("--test-seed", type=int_range(0), default=7_000_000, help="first test episode seed")
    ap.add_argument(
        "--test-noise", type=float_range(0.0), default=0.03, help="LiDAR noise sigma (m) of the test worlds"
    )
    ap.add_argument("--sweep-episodes", type=int_range(1), default=100)
    ap.add_argument("--sweep-seed", type=int_range(0), default=8_000_000)
    ap.add_argument(
        "--stages",
        nargs="+",
        default=["train", "test", "report", "figures", "sweep"],
        choices=["train", "test", "report", "figures", "sweep", "ship"],
    )
    ap.add_argument("--runs-dir", default="runs/paper_comparison", help="training runs (checkpoints, logs)")
    ap.add_argument("--out", default="results/paper_comparison", help="results (tests, report, figures)")
    ap.add_argument("--resume", action="store_true", help="continue a comparison whose runs folder exists")
    ap.add_argument(
        "--report-every", type=float_range(0.0, lo_open=True), default=60.0, help="seconds between progress lines"
    )
    ap.add_argument("--readme", default="", help="also rewrite this README's paper-comparison table block")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _sigterm_to_interrupt)  # a kill stops the run in progress at an update
    try:
        return run_plan(args, sys.argv[1:] if argv is None else argv)
    finally:
        signal.signal(signal.SIGTERM, previous)  # an in-process caller (a test) keeps its own handler


def run_plan(args: argparse.Namespace, argv: list[str]) -> int:
    runs_dir, out = Path(args.runs_dir), Path(args.out)
    sets = [SETS_BY_NAME[n] for n in args.sets]
    runs = plan(sets, args.variant_seeds, args.ablation_seeds)
    planned = {s.name: args.ablation_seeds if s.ablation else args.variant_seeds for s in sets}
    if not args.resume and "train" in args.stages and runs_dir.exists() and any(runs_dir.iterdir()):
        print(f"compare: {runs_dir} holds runs already; --resume continues them", file=sys.stderr)
        return 2
    spec = TestSpec(args.test_episodes, args.test_seed, args.test_noise)
    command = "compare " + " ".join(argv)

    def done(run: Run) -> bool:  # trained here, or recorded in the results (what a fresh clone has of it)
        return any(run_finished(d / run.name, args.total_steps) for d in (runs_dir, out / "runs"))

    finished = [r for r in runs if done(r)]
    print(
        f"compare: plan of {len(runs)} runs x {args.total_steps:,} steps, {len(finished)} finished; "
        f"runs in {runs_dir}, results in {out}",
        flush=True,
    )
    out.mkdir(parents=True, exist_ok=True)

    def after_run(run: Run) -> None:
        rd = runs_dir / run.name
        if not done(run):
            return
        if run_finished(rd, args.total_steps):
            copy_run_record(rd, out, run.name)
        if "test" in args.stages:
            test_run(rd, out, run.name, spec)
        if "report" in args.stages:
            build_report(out, runs, args.total_steps, planned, command)

    try:
        if "test" in args.stages:
            test_policy(out, BASELINE, None, None, spec)
        for i, run in enumerate(runs):
            if "train" in args.stages and not done(run):
                train_run(run, i, runs, args.total_steps, runs_dir / run.name, args.train_arg, args.report_every)
            after_run(run)
        report = build_report(out, runs, args.total_steps, planned, command)
        if args.readme:
            update_readme(Path(args.readme), report)
        if "figures" in args.stages:
            from .plots import plot_comparison_figures

            plot_comparison_figures(out, report, runs, {s.name: s.label for s in sets})
        if "sweep" in args.stages:
            run_sweep(
                out,
                report,
                [s.name for s in sets if not s.ablation],
                args.sweep_episodes,
                args.sweep_seed,
                args.test_noise,
            )
        if "ship" in args.stages:
            ship(out, report)
    except KeyboardInterrupt:
        print("compare: interrupted; `compare --resume` goes on from here", file=sys.stderr)
        return 130
    print(f"compare: done; report in {out / 'comparison.md'}", flush=True)
    return 0


def ship(out: Path, report: dict) -> None:
    """The selected checkpoint of each variant set becomes the package's shipped policy of that name."""
    dst = Path(__file__).resolve().parent / "checkpoints"
    for name in ("gru_delta", "gru", "lstm"):
        sel = selected_checkpoint(report, name, out)
        if not sel:
            continue
        seed, path = sel
        for ext in (".safetensors", ".json"):
            src = path.with_suffix(ext)
            if src.exists():
                shutil.copyfile(src, dst / f".{name}{ext}.tmp")
                os.replace(dst / f".{name}{ext}.tmp", dst / f"{name}{ext}")
        print(f"compare: shipped {name} = {path} (seed {seed})", flush=True)


def _sigterm_to_interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
