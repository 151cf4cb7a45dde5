"""``./deltanav bench``: every performance figure of deltanav, each a ratio measured in the same run.

    ./deltanav bench                 # all benchmarks
    ./deltanav bench --only env      # one (repeatable): env, inference, train, sb3, graph, topics, floor
    ./deltanav bench --quick         # shorter measurements (noisier), for a smoke run

Results are merged into ``bench/results.json`` (machine, versions and command included) and rendered as
``bench/RESULTS.md``. The machines are shared and noisy: compare the ratios, not the absolute numbers.
The graph's latency is an absolute figure with a target, so it runs first, before the training benchmarks
load the 2 cores, and every benchmark records the load average it started under. Progress: a line as each
benchmark starts ([k/n], the ETA from the durations the results file holds) and as it ends.
"""

from __future__ import annotations

import cProfile
import json
import os
import platform
import pstats
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the graph and process helpers the end-to-end tests use

from reliability_helpers import group_stats  # noqa: E402

RESULTS = HERE / "results.json"
BENCHMARKS: dict[str, callable] = {}


def benchmark(name):
    def deco(fn):
        BENCHMARKS[name] = fn
        return fn

    return deco


def machine() -> dict:
    import torch

    info = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "torch": torch.__version__,
        "numpy": np.__version__,
    }
    try:
        info["cpu_model"] = next(
            l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    try:
        import pybullet  # noqa: F401
        from importlib.metadata import version

        info["pybullet"] = version("pybullet")
    except Exception:
        pass
    return info


def interleaved_rates(fns: dict, seconds: float, rounds: int = 3) -> dict:
    """Calls per second of each function, measured in ``rounds`` alternating windows of ``seconds / rounds``
    each: a change of the machine's load during the measurement falls on all of them alike."""
    counts, spent = dict.fromkeys(fns, 0), dict.fromkeys(fns, 0.0)
    for fn in fns.values():
        fn()
    for _ in range(rounds):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            while True:
                fn()
                counts[name] += 1
                dt = time.perf_counter() - t0
                if dt >= seconds / rounds:
                    spent[name] += dt
                    break
    return {name: counts[name] / spent[name] for name in fns}


# ---------------------------------------------------------------------------------------------------------
@benchmark("env")
def bench_env(quick: bool) -> dict:
    """Env steps/s (random actions, one env, one process) next to pybullet's bare 360-ray cast in the same scene."""
    from uav_sim.env import UavNavEnv

    from ppo_gru_agent.vec_env import batched_step_fn, make_env

    secs = 2.0 if quick else 6.0
    out = {}
    pb_env = UavNavEnv(seed=0, caster="pybullet")
    pb_env.reset()
    env = UavNavEnv(seed=0)
    env.reset()
    rng = np.random.default_rng(0)

    def stepper(e):
        def step():
            _, _, term, trunc, _ = e.step(rng.uniform(-1, 1, 4).astype(np.float32))
            if term or trunc:
                e.reset()

        return step

    # a vec-env worker's way: 8 envs stepped together, one LiDAR cast for all (UavNavEnv.step_many), next to the
    # same 8 envs stepped one by one
    envs = [make_env("deltanav/Corridor-v0") for _ in range(8)]
    for k, e in enumerate(envs):
        e.reset(seed=k)
    many, inner = batched_step_fn(envs), [e.unwrapped for e in envs]

    def step_batch(batched: bool = True):
        actions = rng.uniform(-1, 1, (8, 4)).astype(np.float32)
        results = many(actions) if batched else [e.step(a) for e, a in zip(inner, actions)]
        for e, (_, _, term, trunc, _) in zip(envs, results):
            if term or trunc:
                e.reset()

    sim = env.sim
    # everything in alternating windows (interleaved_rates), so that the ratios share the machine's load
    rates = interleaved_rates(
        {
            "env": stepper(env),
            "bare": lambda: sim.true_distances("pybullet"),
            "analytic": lambda: sim.true_distances("analytic"),
            "pybullet_env": stepper(pb_env),
            "batched": step_batch,
            "one_by_one": lambda: step_batch(False),
        },
        secs,
    )
    out["env_steps_per_s_analytic_lidar"] = rates["env"]
    out["bare_raytestbatch_scans_per_s"] = rates["bare"]
    out["analytic_scans_per_s"] = rates["analytic"]
    out["env_steps_per_s_pybullet_lidar"] = rates["pybullet_env"]
    out["env_steps_per_s_batched_8_envs"] = 8 * rates["batched"]
    out["env_steps_per_s_same_8_envs_one_by_one"] = 8 * rates["one_by_one"]
    # where one step's time goes
    prof = cProfile.Profile()
    prof.enable()
    step = stepper(env)
    for _ in range(1500 if not quick else 300):
        step()
    prof.disable()
    out["profile"] = profile_table(prof)
    for e in [env, pb_env] + envs:
        e.close()
    ceiling = out["bare_raytestbatch_scans_per_s"]
    out["ratio_env_analytic_vs_bare_raycast"] = out["env_steps_per_s_analytic_lidar"] / ceiling
    out["ratio_env_pybullet_vs_bare_raycast"] = out["env_steps_per_s_pybullet_lidar"] / ceiling
    out["ratio_analytic_vs_bare_raycast"] = out["analytic_scans_per_s"] / ceiling
    out["ratio_env_batched_vs_bare_raycast"] = out["env_steps_per_s_batched_8_envs"] / ceiling
    out["ratio_batched_vs_one_by_one"] = (
        out["env_steps_per_s_batched_8_envs"] / out["env_steps_per_s_same_8_envs_one_by_one"]
    )
    out["targets"] = {"ratio_env_analytic_vs_bare_raycast": ">= 4", "ratio_env_batched_vs_bare_raycast": ">= 4"}
    return out


ENV_STEP_FILES = (
    "env.py",
    "simulator.py",
    "lidar.py",
    "registration.py",
    "observation.py",
    "flight_controller.py",
    "reward.py",
    "vehicle.py",
    "world.py",
    "px4_commander.py",
    "~",
)
PPO_UPDATE_FILES = (
    "ppo.py",
    "model.py",
    "gru.py",
    "adam.py",
    "optimizer.py",
    "clip_grad.py",
    "rnn.py",
    "linear.py",
    "activation.py",
    "_tensor.py",
    "__init__.py",
    "~",
)


def profile_table(prof: cProfile.Profile, top: int = 12, files: tuple[str, ...] = ENV_STEP_FILES) -> list[dict]:
    """Cumulative time of the functions that matter (those defined in ``files``; "~" is C code), as shares of
    the profiled total."""
    st = pstats.Stats(prof)
    total = max(st.total_tt, 1e-12)
    rows = []
    for (file, line, func), (cc, nc, tt, ct, callers) in st.stats.items():
        rows.append({"function": f"{Path(file).name}:{func}", "calls": nc, "self_s": tt, "cum_s": ct})
    rows.sort(key=lambda r: -r["cum_s"])
    keep = [r for r in rows if r["function"].split(":")[0] in files and "disable" not in r["function"]][:top]
    for r in keep:
        r["share_of_total"] = round(r["cum_s"] / total, 3)
    return keep


@benchmark("inference")
def bench_inference(quick: bool) -> dict:
    """Batch-1 policy step latency on one thread, GRU vs LSTM, and the parameter counts."""
    import torch

    from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic, count_parameters

    torch.set_num_threads(1)
    out = {}
    for name, obs_dim, rnn in (("gru_delta", 729, "gru"), ("gru", 369, "gru"), ("lstm", 369, "lstm")):
        model = RecurrentActorCritic(ModelConfig(obs_dim=obs_dim, rnn_type=rnn)).eval()
        obs = torch.zeros(1, obs_dim)
        state = model.initial_state(1)
        times = []
        with torch.inference_mode():
            for i in range(300 if quick else 2000):
                t0 = time.perf_counter()
                model.step(obs, state)
                times.append(time.perf_counter() - t0)
        times = np.array(times[50:]) * 1e3
        out[name] = {
            "median_ms": float(np.median(times)),
            "p99_ms": float(np.percentile(times, 99)),
            "parameters": count_parameters(model),
        }
    out["ratio_gru_vs_lstm_median"] = out["gru"]["median_ms"] / out["lstm"]["median_ms"]
    out["targets"] = {"gru_delta.median_ms": "< 1 ms", "ratio_gru_vs_lstm_median": "<= 0.6"}
    return out


def _bare_env_rate(num_envs: int, seconds: float, **env_kwargs) -> float:
    """Steps/s of ``num_envs`` envs stepped round-robin with random actions in this one process (one core)."""
    from uav_sim.env import UavNavEnv

    envs = [UavNavEnv(seed=i, **env_kwargs) for i in range(num_envs)]
    for e in envs:
        e.reset()
    rng = np.random.default_rng(0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for e in envs:
            _, _, term, trunc, _ = e.step(rng.uniform(-1, 1, 4).astype(np.float32))
            if term or trunc:
                e.reset()
        n += num_envs
    rate = n / (time.perf_counter() - t0)
    for e in envs:
        e.close()
    return rate


def _train_rate(
    variant: str, steps: int, num_envs: int = 16, workers: int = 2, rollout: int = 512, extra: tuple[str, ...] = ()
) -> dict:
    """Run the in-process trainer for ``steps`` env steps and read its measured rate back from progress.csv."""
    import csv
    import tempfile

    out = Path(tempfile.mkdtemp(prefix="deltanav-bench-train-"))
    cmd = [
        sys.executable,
        "-m",
        "ppo_gru_agent.train",
        "--variant",
        variant,
        "--total-steps",
        str(steps),
        "--num-envs",
        str(num_envs),
        "--workers",
        str(workers),
        "--rollout-steps",
        str(rollout),
        "--out",
        str(out),
        "--eval-every",
        str(10**9),
        "--no-progress",
        *extra,
    ]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    rows = list(csv.DictReader(open(out / "progress.csv")))
    rows = rows[1:] if len(rows) > 1 else rows  # the first update pays for process start-up
    sps = [float(r["sps"]) for r in rows]
    upd = [float(r["update_time_s"]) for r in rows]
    rol = [float(r["rollout_time_s"]) for r in rows]
    return {
        "steps_per_s": float(np.median(sps)),
        "wall_s": wall,
        "out": out,
        "update_share": float(np.sum(upd) / (np.sum(upd) + np.sum(rol))),
    }


@benchmark("train")
def bench_train(quick: bool) -> dict:
    """In-process training throughput on both cores next to the bare env rate (one core), measured back to back."""
    steps = 49_152 if quick else 163_840
    bare = _bare_env_rate(16, 5.0 if quick else 15.0)
    train = _train_rate("gru_delta", steps)
    bare_after = _bare_env_rate(16, 5.0 if quick else 15.0)
    bare_mean = 0.5 * (bare + bare_after)
    update_s, update_profile = _profile_update(quick)
    gru_ms = _gru_recurrence_ms(quick)
    return {
        "bare_env_steps_per_s_one_core": bare_mean,
        "train_steps_per_s_two_workers": train["steps_per_s"],
        "ppo_update_share_of_time": train["update_share"],
        "ratio_train_vs_bare_env": train["steps_per_s"] / bare_mean,
        "ppo_update_seconds_profiled": update_s,
        "gru_sequence_fwd_bwd_ms_one_core": gru_ms,
        "ratio_gru_sequence_vs_aten": gru_ms["ours"] / gru_ms["aten"],
        "targets": {"ratio_train_vs_bare_env": ">= 0.85"},
        "profile_update": update_profile,
    }


def _gru_recurrence_ms(quick: bool) -> dict[str, float]:
    """Forward + backward of one minibatch's GRU (32 steps x 64 sequences, 128 -> 128, input projection
    included) on one thread: ATen's ``nn.GRU`` and the update's ``gru_sequence``, median of alternating calls."""
    import torch

    from ppo_gru_agent.gru import gru_sequence

    torch.set_num_threads(1)
    torch.manual_seed(0)
    gru = torch.nn.GRU(128, 128)
    x = torch.randn(32, 64, 128, requires_grad=True)
    h0, keep = torch.zeros(64, 128), torch.ones(32, 64)

    def aten():
        out, _ = gru(x, h0[None])
        out.sum().backward()

    def ours():
        gi = torch.nn.functional.linear(x, gru.weight_ih_l0, gru.bias_ih_l0)
        out, _ = gru_sequence(gi, h0, gru.weight_hh_l0, gru.bias_hh_l0, keep)
        out.sum().backward()

    times: dict[str, list[float]] = {"aten": [], "ours": []}
    for _ in range(30 if quick else 120):
        for name, fn in (("aten", aten), ("ours", ours)):
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {k: float(np.median(v[5:]) * 1e3) for k, v in times.items()}


def _profile_update(quick: bool) -> tuple[float, list[dict]]:
    """cProfile of one PPO update of the default run (gru_delta, 16 envs x 512 steps, 4 epochs of 4 minibatches),
    with the threads training gives it; the rollout is collected first, in this process."""
    import functools

    import torch

    from ppo_gru_agent.model import ModelConfig
    from ppo_gru_agent.ppo import PPOConfig, RecurrentPPO
    from ppo_gru_agent.vec_env import make_env

    n_envs, steps = (4, 128) if quick else (16, 512)
    cfg = PPOConfig(
        num_envs=n_envs,
        num_workers=0,
        rollout_steps=steps,
        total_steps=10**7,
        update_threads=len(os.sched_getaffinity(0)),
    )
    fns = [functools.partial(make_env, "deltanav/Corridor-v0") for _ in range(n_envs)]
    agent = RecurrentPPO(cfg, ModelConfig(), fns)
    agent.collect_rollout()
    agent.update()  # warm-up (first-call allocations)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    agent.update()
    prof.disable()
    seconds = time.perf_counter() - t0
    agent.close()
    torch.set_num_threads(1)
    return seconds, profile_table(prof, top=14, files=PPO_UPDATE_FILES)


@benchmark("sb3")
def bench_sb3(quick: bool) -> dict:
    """deltanav's recurrent PPO vs sb3-contrib RecurrentPPO (LSTM) on deltanav's env, matched settings:
    8 envs, 4 epochs, the same rollout size (8 x 256), minibatch of 64 sequences x 32 steps = 2048 samples."""
    import tempfile

    from ppo_gru_agent.evaluation import evaluate_policy

    steps = 16_384 if quick else 65_536
    eval_episodes = 3 if quick else 10
    ours = _train_rate("lstm", steps, num_envs=8, workers=2, rollout=256)
    from ppo_gru_agent.checkpoint import LearnedPolicy

    ours_eval = evaluate_policy(
        LearnedPolicy.from_checkpoint(ours["out"] / "last.safetensors"),
        episodes=eval_episodes,
        seed=1_000_000,
        keep_trajectories=False,
    )
    # sb3-contrib: SubprocVecEnv over the same 8 envs, RecurrentPPO with matched PPO settings
    code = f"""
import time, json, sys
import numpy as np
from stable_baselines3.common.vec_env import SubprocVecEnv
from sb3_contrib import RecurrentPPO
from uav_sim.env import UavNavEnv
def make(i):
    return lambda: UavNavEnv(seed=i, delta_lidar=False)
if __name__ == "__main__":
    venv = SubprocVecEnv([make(i) for i in range(8)], start_method="forkserver")
    model = RecurrentPPO("MlpLstmPolicy", venv, n_steps=256, batch_size=2048, n_epochs=4, gamma=0.99,
                         gae_lambda=0.95, clip_range=0.2, learning_rate=3e-4, ent_coef=0.01, vf_coef=0.5,
                         max_grad_norm=0.5, policy_kwargs=dict(net_arch=[256, 128], lstm_hidden_size=128),
                         seed=0, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn({steps})
    rate = {steps} / (time.perf_counter() - t0)
    venv.close()
    successes = 0
    for ep in range({eval_episodes}):
        env = UavNavEnv(seed=1_000_000 + ep, delta_lidar=False)
        obs, _ = env.reset()
        state, start, done = None, np.ones((1,), dtype=bool), False
        while not done:
            action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            start, done = np.zeros((1,), dtype=bool), term or trunc
        successes += int(info["goal_reached"])
    print(json.dumps({{"steps_per_s": rate, "success_rate": successes / {eval_episodes}}}))
"""
    tmp = Path(tempfile.mkdtemp(prefix="deltanav-bench-sb3-")) / "sb3_run.py"
    tmp.write_text(code)
    res = subprocess.run([sys.executable, str(tmp)], check=True, capture_output=True, text=True)
    sb3 = json.loads(res.stdout.strip().splitlines()[-1])
    return {
        "deltanav_lstm_steps_per_s": ours["steps_per_s"],
        "sb3_recurrent_ppo_steps_per_s": sb3["steps_per_s"],
        "ratio_deltanav_vs_sb3": ours["steps_per_s"] / sb3["steps_per_s"],
        "env_steps_each": steps,
        "deltanav_success_rate_at_equal_steps": ours_eval["success_rate"],
        "sb3_success_rate_at_equal_steps": sb3["success_rate"],
        "eval_episodes": eval_episodes,
        "targets": {"ratio_deltanav_vs_sb3": ">= 3.5"},
    }


def _group_cpu_seconds(pgid: int) -> float:
    """utime + stime of every process in a process group, from /proc (no psutil needed)."""
    tick = os.sysconf("SC_CLK_TCK")
    return sum((int(fields[11]) + int(fields[12])) / tick for fields in group_stats(pgid).values())


@benchmark("graph")
def bench_graph(quick: bool) -> dict:
    """Scan-to-setpoint latency through the graph (sim -> delta -> policy -> bridge -> MAVLink -> sim) at 20 Hz,
    and the CPU share of each node, all real processes; the same with bridge, delta and policy composed in one."""
    import signal
    import tempfile

    from graph_helpers import Graph, mavlink_args, ros_params

    policy = "gru_delta"
    try:
        from ppo_gru_agent.evaluate import shipped_checkpoint

        shipped_checkpoint(policy)
    except Exception:
        policy = "baseline"
    warmup, window = (6.0, 8.0) if quick else (8.0, 30.0)

    def run_graph(probe: bool, compose: bool = False):
        from uav_bringup.container import node_argument

        tmp = Path(tempfile.mkdtemp(prefix="deltanav-bench-graph-"))
        stats_file = tmp / "sim_stats.json"
        sim_port, bridge_port = mavlink_args(9)
        vehicle = [
            ("bridge", "offboard_bridge", "bridge_node", ["--ros-args", *bridge_port]),
            ("delta", "lidar_delta", "delta_node", []),
            ("policy", "ppo_gru_agent", "policy_node", ["--ros-args", "-p", f"policy:={policy}"]),
        ]
        with Graph(tmp) as g:
            g.start_sim(*ros_params(stats_file=stats_file, seed=11), *sim_port)
            if compose:  # the three in one process, as `up fly --compose` runs them
                g.start(
                    "vehicle",
                    "uav_bringup",
                    "container",
                    *[x for _, pkg, exe, args in vehicle for x in ("--node", node_argument(pkg, exe, args))],
                )
            else:
                for name, pkg, exe, args in vehicle:
                    g.start(name, pkg, exe, *args)
            time.sleep(warmup)
            cpu0 = {n: _group_cpu_seconds(p.pid) for n, p in g.procs.items()}
            t0 = time.perf_counter()
            hops = _graph_hops(window) if probe else time.sleep(window)
            dt = time.perf_counter() - t0
            cpu = {n: (_group_cpu_seconds(p.pid) - cpu0[n]) / dt for n, p in g.procs.items()}
            g.kill("sim", signal.SIGINT)
        return json.loads(stats_file.read_text()), cpu, hops

    # the end-to-end figure from a graph alone; where the time goes from a second run with a probe node, which
    # is one more process on the 2 cores (its own latency figures are reported beside, not instead)
    stats, cpu, _ = run_graph(probe=False)
    composed, composed_cpu, _ = run_graph(probe=False, compose=True)
    probe_stats, _, hops = run_graph(probe=True)
    return {
        "policy": policy,
        "latency_ms_p50": stats["latency_ms_p50"],
        "latency_ms_p99": stats["latency_ms_p99"],
        "latency_samples": stats["latency_samples"],
        "composed_latency_ms_p50": composed["latency_ms_p50"],
        "composed_latency_ms_p99": composed["latency_ms_p99"],
        "cpu_share_of_one_core": {k: round(v, 3) for k, v in cpu.items()},
        "composed_cpu_share_of_one_core": {k: round(v, 3) for k, v in composed_cpu.items()},
        "after_scan_ms": hops,
        "with_probe_latency_ms": {
            "p50": round(probe_stats["latency_ms_p50"], 2),
            "p99": round(probe_stats["latency_ms_p99"], 2),
        },
        "targets": {"latency_ms_p99": "< 10 ms", "composed_latency_ms_p99": "<= 5 ms"},
    }


def _graph_hops(window: float) -> dict:
    """Where the scan-to-setpoint time goes: a probe node (one more subscriber, so a little extra load) notes when
    each step's scan, odometry, scan_delta and cmd_vel reach it; per step, ms after the scan, p50 and p99.
    The last hop (bridge -> MAVLink -> sim) is the sim's figure minus ``cmd_vel``'s."""
    import bisect

    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from uav_interfaces.msg import ScanDelta

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_graph_probe", context=ctx)
    seen: dict[str, dict[float, float]] = {k: {} for k in ("scan", "odom", "scan_delta", "cmd_vel")}

    def note(kind):
        def cb(msg):
            seen[kind].setdefault(round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 4), time.time())

        return cb

    for kind, typ, topic in (
        ("scan", LaserScan, "scan"),
        ("odom", Odometry, "mavros/local_position/odom"),
        ("scan_delta", ScanDelta, "scan_delta"),
        ("cmd_vel", TwistStamped, "mavros/setpoint_velocity/cmd_vel"),
    ):
        node.create_subscription(typ, topic, note(kind), qos_profile_sensor_data)
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.monotonic() + window
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    node.destroy_node()
    rclpy.shutdown(context=ctx)

    scans = seen["scan"]
    odom_stamps = sorted(seen["odom"])
    after: dict[str, list[float]] = {"odom": [], "scan_delta": [], "cmd_vel": []}
    for stamp, t_scan in scans.items():
        i = bisect.bisect_left(odom_stamps, stamp)  # the step's odometry: the first stamped at or after its scan
        if i < len(odom_stamps) and odom_stamps[i] - stamp < 0.025:
            after["odom"].append(seen["odom"][odom_stamps[i]] - t_scan)
        for kind in ("scan_delta", "cmd_vel"):
            if stamp in seen[kind]:
                after[kind].append(seen[kind][stamp] - t_scan)
    return {
        k: {
            "p50": round(float(np.percentile(v, 50)) * 1e3, 2),
            "p99": round(float(np.percentile(v, 99)) * 1e3, 2),
            "samples": len(v),
        }
        for k, v in after.items()
        if v
    }


def _serialisation_costs(n: int = 2000) -> dict:
    """Microseconds to serialise + deserialise one message of each kind the training chain moves per step."""
    import array

    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import LaserScan
    from uav_interfaces.msg import AgentStep, EpisodeEvent, ScanDelta

    msgs = {
        "LaserScan": LaserScan(ranges=array.array("f", [1.0] * 360)),
        "ScanDelta": ScanDelta(ranges=array.array("f", [1.0] * 360), delta=array.array("f", [0.0] * 360)),
        "AgentStep": AgentStep(observation=array.array("f", [0.5] * 729), action=array.array("f", [0.1] * 4)),
        "EpisodeEvent": EpisodeEvent(),
        "Odometry": Odometry(),
        "TwistStamped": TwistStamped(),
    }
    out = {}
    for name, m in msgs.items():
        data = serialize_message(m)
        t0 = time.perf_counter()
        for _ in range(n):
            deserialize_message(serialize_message(m), type(m))
        out[name] = {"us_per_roundtrip": (time.perf_counter() - t0) / n * 1e6, "bytes": len(data)}
    return out


def _topic_rate(n_sims: int, window: float, tmp: Path, compose: bool = False) -> dict:
    """The ``train`` profile with ``n_sims`` sims (lockstep, easy world): env steps/s over topics, trained steps/s,
    the CPU each kind of node spends per env step (``vehicle``: the composed bridge + delta + policy), and where the
    trainer's time goes."""
    from uav_bringup.supervisor import Supervisor

    out = tmp / f"n{n_sims}{'_composed' if compose else ''}"
    sup = Supervisor(
        "train",
        options={"sims": n_sims, "seed": 7, "layout": 0, "compose": compose},
        log_dir=str(out / "logs"),
        echo=False,
        overrides=[
            "sim.num_dynamic_obstacles=0",
            "sim.max_episode_steps=200",
            f"trainer.out={out}",
            "trainer.total_steps=100000000",
            "trainer.rollout_steps=256",
            "trainer.seq_len=16",
            "trainer.minibatch_sequences=8",
        ],
    )
    sup.start()
    try:
        roll = out / "rollouts.jsonl"

        def recs():
            return [json.loads(l) for l in roll.read_text().splitlines()] if roll.exists() else []

        end = time.monotonic() + 120
        while len(recs()) < 1 and time.monotonic() < end and sup.running():
            time.sleep(0.5)
        groups = {c.label: c.pid for c in sup.children}
        cpu0 = {k: _group_cpu_seconds(p) for k, p in groups.items()}
        r0, t0 = recs(), time.perf_counter()
        time.sleep(window)
        dt = time.perf_counter() - t0
        cpu = {k: _group_cpu_seconds(p) - cpu0[k] for k, p in groups.items()}
        r1 = recs()
    finally:
        sup.stop()
    if not r0 or len(r1) <= len(r0):
        return {"error": "no update in the window", "updates": len(r1)}
    a, b = r0[-1], r1[-1]
    env_steps = b["counters"]["events_received"] - a["counters"]["events_received"]
    wall = b["wall"] - a["wall"]
    trained = b["steps"] - a["steps"]
    per_kind: dict[str, float] = {}
    for label, secs in cpu.items():
        kind = label.split("/")[-1]
        per_kind[kind] = per_kind.get(kind, 0.0) + secs
    upd = sum(r["update_time_s"] for r in r1[len(r0) :])
    return {
        "env_steps_per_s": env_steps / wall,
        "trained_steps_per_s": trained / wall,
        "stale_share": 1 - trained / max(env_steps, 1),
        "updates_in_window": len(r1) - len(r0),
        "cpu_ms_per_env_step": {k: round(v / max(env_steps * dt / wall, 1) * 1e3, 2) for k, v in per_kind.items()},
        "cpu_cores_used": round(sum(cpu.values()) / dt, 2),
        "trainer_update_share_of_wall": upd / wall,
    }


@benchmark("topics")
def bench_topics(quick: bool) -> dict:
    """Training over topics (``train`` profile, lockstep) for N = 1, 2, 4 sims, and N = 2 with each vehicle composed,
    next to the in-process trainer, same run; CPU per env step of each node kind and the serialisation cost of each
    message: where the time goes."""
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="deltanav-bench-topics-"))
    window = 20.0 if quick else 45.0
    inproc = _train_rate("gru_delta", 16_384 if quick else 49_152)
    out: dict = {"in_process_steps_per_s": inproc["steps_per_s"]}
    for n in (1, 2, 4):
        out[f"n{n}"] = _topic_rate(n, window, tmp)
    out["n2_composed"] = _topic_rate(2, window, tmp, compose=True)  # as `up train --sims 2 --compose` runs it
    for key in ("n1", "n2", "n4", "n2_composed"):
        r = out[key]
        if "env_steps_per_s" in r:
            out[f"ratio_topics_{key}_vs_in_process"] = r["trained_steps_per_s"] / inproc["steps_per_s"]
            out[f"ratio_topics_env_{key}_vs_in_process"] = r["env_steps_per_s"] / inproc["steps_per_s"]
    out["serialisation"] = _serialisation_costs(500 if quick else 2000)
    out["targets"] = {"ratio_topics_n2_vs_in_process": ">= 0.25, or an analysis why not"}
    return out


def _floor_rate(
    layout: list[list[str]], warmup: float, window: float, tmp: Path, port: int, executor: str = "rclpy"
) -> dict:
    """One lane's message pattern between stand-in nodes (bench/floor.py) in the given process layout: lockstep
    steps/s and the CPU per step of each process and in all."""
    import signal

    from uav_sim.observation import observation_layout

    obs_dim = sum(n for _, n in observation_layout(True))
    counter = tmp / f"counter_{port}"
    counter.write_bytes(bytes(8))
    procs = {}
    try:
        for names in layout:
            procs["+".join(names)] = subprocess.Popen(
                [
                    sys.executable,
                    str(HERE / "floor.py"),
                    "--nodes",
                    ",".join(names),
                    "--counter",
                    str(counter),
                    "--port",
                    str(port),
                    "--obs-dim",
                    str(obs_dim),
                    "--executor",
                    executor,
                ],
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )

        def steps():
            return int.from_bytes(counter.read_bytes()[:8], "little")

        end = time.monotonic() + 60
        while steps() == 0 and time.monotonic() < end and all(p.poll() is None for p in procs.values()):
            time.sleep(0.2)
        time.sleep(warmup)
        cpu0 = {k: _group_cpu_seconds(p.pid) for k, p in procs.items()}
        s0, t0 = steps(), time.perf_counter()
        time.sleep(window)
        s1, dt = steps(), time.perf_counter() - t0
        cpu = {k: _group_cpu_seconds(p.pid) - cpu0[k] for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
    n = s1 - s0
    if n <= 0:
        errs = {k: p.stderr.read().decode(errors="replace")[-500:] for k, p in procs.items()}
        return {"error": "no step in the window", "stderr": errs}
    return {
        "steps_per_s": round(n / dt, 1),
        "cpu_ms_per_step": round(sum(cpu.values()) / n * 1e3, 3),
        "cpu_ms_per_step_by_process": {k: round(v / n * 1e3, 3) for k, v in cpu.items()},
    }


@benchmark("floor")
def bench_floor(quick: bool) -> dict:
    """The floor rclpy and DDS impose on one lane: its per-step message pattern between nodes that do no work
    (bench/floor.py), separate processes, composed as ``up train --compose`` runs them, and all in one process, on
    rclpy's executor (``floor_*``) and on the nodes' own (``floor_*_cached``); beside it, the real lane (``train``
    profile, one sim) separate and composed, in the same run. The ratio is against rclpy's floor."""
    import tempfile

    from floor import EXECUTORS, LAYOUTS

    tmp = Path(tempfile.mkdtemp(prefix="deltanav-bench-floor-"))
    warmup, window = (3.0, 8.0) if quick else (5.0, 20.0)
    out: dict = {}
    for i, (name, layout) in enumerate(LAYOUTS.items()):
        for j, executor in enumerate(EXECUTORS):
            key = f"floor_{name}" if executor == "rclpy" else f"floor_{name}_{executor}"
            out[key] = _floor_rate(layout, warmup, window, tmp, 24600 + 20 * i + 10 * j, executor)
    lane_window = 20.0 if quick else 45.0
    for kind, compose in (("separate", False), ("composed", True)):
        lane = out[f"lane_{kind}"] = _topic_rate(1, lane_window, tmp, compose)
        floor = out[f"floor_{kind}"]
        if "cpu_ms_per_env_step" in lane and "cpu_ms_per_step" in floor:
            total = sum(lane["cpu_ms_per_env_step"].values())
            out[f"lane_cpu_ms_per_env_step_{kind}"] = round(total, 2)
            out[f"floor_cpu_ms_per_step_{kind}"] = floor["cpu_ms_per_step"]
            out[f"ratio_lane_vs_floor_{kind}"] = round(total / floor["cpu_ms_per_step"], 2)
            cached = out.get(f"floor_{kind}_cached", {})
            if "cpu_ms_per_step" in cached:
                out[f"ratio_lane_vs_cached_floor_{kind}"] = round(total / cached["cpu_ms_per_step"], 2)
    out["targets"] = {"lane_cpu_ms_per_env_step_composed": "<= 5 ms", "ratio_lane_vs_floor_composed": "<= 2"}
    return out


# ---------------------------------------------------------------------------------------------------------
def render_markdown(results: dict) -> str:
    lines = [
        "# deltanav benchmarks",
        "",
        f"Machine: {results.get('machine', {}).get('cpu_model', '?')}, {results.get('machine', {}).get('cpus')} "
        f"cores; Python {results.get('machine', {}).get('python')}, torch {results.get('machine', {}).get('torch')}. "
        "Shared, noisy machine: read the ratios (each measured within one run).",
        "",
    ]
    for name, r in results.get("benchmarks", {}).items():
        lines += [
            f"## {name}",
            "",
            f"Measured {r.get('when', '?')} with `{r.get('command', '')}`.",
            "",
            "| figure | value |",
            "| --- | --- |",
        ]
        for k, v in r["result"].items():
            if isinstance(v, (int, float)):
                lines.append(f"| {k} | {v:,.3f} |" if isinstance(v, float) else f"| {k} | {v:,} |")
            elif isinstance(v, dict) and k != "targets" and all(isinstance(x, (int, float, dict)) for x in v.values()):
                for kk, vv in v.items():
                    if isinstance(vv, (int, float)):
                        lines.append(f"| {k}.{kk} | {vv:,.3f} |" if isinstance(vv, float) else f"| {k}.{kk} | {vv:,} |")
                    elif isinstance(vv, dict):
                        lines.append(f"| {k}.{kk} | " + ", ".join(f"{a}={b:,}" for a, b in vv.items()) + " |")
        if "targets" in r["result"]:
            lines += ["", "Targets: " + "; ".join(f"`{k}` {v}" for k, v in r["result"]["targets"].items())]
        for key, title in (
            ("profile", "Where one env step's time goes (cProfile, cumulative share of the profiled loop):"),
            ("profile_update", "Where one PPO update's time goes (cProfile, cumulative share of one update):"),
        ):
            if key in r["result"]:
                lines += ["", title, "", "| function | calls | share |", "| --- | --- | --- |"]
                lines += [f"| {p['function']} | {p['calls']} | {p['share_of_total']:.1%} |" for p in r["result"][key]]
        lines.append("")
    return "\n".join(lines)


TARGET_FIGURES = (  # (benchmark, figure, target, "min" = at least / "max" = at most, label)
    ("env", "ratio_env_analytic_vs_bare_raycast", 4.0, "min", "env steps/s / bare pybullet cast (1 env)"),
    ("env", "ratio_env_batched_vs_bare_raycast", 4.0, "min", "env steps/s / bare pybullet cast (8 envs)"),
    ("train", "ratio_train_vs_bare_env", 0.85, "min", "training steps/s (2 cores) / bare env (1 core)"),
    ("sb3", "ratio_deltanav_vs_sb3", 3.5, "min", "deltanav / sb3-contrib RecurrentPPO steps/s"),
    ("inference", "ratio_gru_vs_lstm_median", 0.6, "max", "GRU / LSTM step latency (batch 1)"),
    ("inference", "gru_delta.median_ms", 1.0, "max", "gru_delta step latency (ms)"),
    ("graph", "latency_ms_p99", 10.0, "max", "graph scan-to-setpoint p99 (ms)"),
    ("topics", "ratio_topics_n2_vs_in_process", 0.25, "min", "topic training (2 sims) / in-process"),
    ("graph", "composed_latency_ms_p99", 5.0, "max", "graph scan-to-setpoint p99, composed (ms)"),
    ("floor", "lane_cpu_ms_per_env_step_composed", 5.0, "max", "lane CPU per env step, composed (ms)"),
    ("floor", "ratio_lane_vs_floor_composed", 2.0, "max", "lane / rclpy's floor, composed"),
)


def plot_targets(results: dict, path: Path) -> None:
    """Each target figure of the last runs against its target: one bar per figure, green when met."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = []
    for bench, key, target, kind, label in TARGET_FIGURES:
        r = results.get("benchmarks", {}).get(bench, {}).get("result", {})
        value = r
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        if isinstance(value, (int, float)):
            met = value >= target if kind == "min" else value <= target
            rows.append(
                (f"{label}\n({bench}, {results['benchmarks'][bench].get('when', '?')})", value, target, kind, met)
            )
    if not rows:
        return
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 1.15 * len(rows) + 0.6), squeeze=False)
    for ax, (label, value, target, kind, met) in zip(axes[:, 0], rows):
        ax.barh([0], [value], color="tab:green" if met else "tab:red", height=0.6)
        ax.axvline(target, color="black", lw=1.5, ls="--")
        ax.set_xlim(0, 1.25 * max(value, target))
        ax.set_yticks([])
        ax.set_title(label, fontsize=8, loc="left")
        ax.text(value, 0, f" {value:.2f}", va="center", fontsize=8)
        ax.text(target, 0.42, f" target {'>=' if kind == 'min' else '<='} {target:g}", fontsize=7)
        ax.tick_params(axis="x", labelsize=7)
    fig.suptitle("deltanav bench: each target figure (green: met)", fontsize=10)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def eta_text(names: list[str], last_seconds: dict[str, float]) -> str:
    """The time the benchmarks ``names`` still need, from their durations in the last results ("" when one has
    never run): the progress line's ETA."""
    known = [last_seconds.get(n) for n in names]
    if not names or any(not isinstance(s, (int, float)) for s in known):
        return ""
    left = int(sum(known))
    return f", ETA {left // 60} min {left % 60:02d} s (last run's durations)"


RUN_ORDER = ("graph", "topics", "floor", "env", "inference", "train", "sb3")
"""The graph first: its latency target is absolute, and the benchmarks before it would leave the cores busy."""


def main(argv=None) -> int:
    from uav_common.cli import ArgumentParser, output_file

    ap = ArgumentParser(prog="deltanav bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", action="append", choices=sorted(BENCHMARKS), help="run only these")
    ap.add_argument("--quick", action="store_true", help="short measurements (smoke run)")
    ap.add_argument("--out", default=str(RESULTS), type=output_file, help="results JSON (merged)")
    args = ap.parse_args(argv)
    out_path = Path(args.out)
    results = json.loads(out_path.read_text()) if out_path.exists() else {}
    results["machine"] = machine()
    results.setdefault("benchmarks", {})
    names = sorted(args.only or BENCHMARKS, key=lambda n: RUN_ORDER.index(n) if n in RUN_ORDER else len(RUN_ORDER))
    last_seconds = {n: b.get("seconds") for n, b in results["benchmarks"].items()}
    for i, name in enumerate(names):
        print(f"bench: [{i + 1}/{len(names)}] {name} ...{eta_text(names[i:], last_seconds)}", flush=True)
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        r = BENCHMARKS[name](args.quick)
        print(f"bench:   {name} done in {time.perf_counter() - t0:.0f} s, {len(names) - i - 1} to go", flush=True)
        results["benchmarks"][name] = {
            "result": r,
            "when": time.strftime("%Y-%m-%d %H:%M"),
            "seconds": round(time.perf_counter() - t0, 1),
            "load_average_1min_at_start": round(load, 2),
            "command": "./deltanav bench " + " ".join(argv if argv is not None else sys.argv[1:]),
        }
        for k, v in r.items():
            if isinstance(v, float):
                print(f"bench:   {k} = {v:,.3f}")
    tmp = out_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(results, indent=2))
    os.replace(tmp, out_path)
    md = out_path.with_name("RESULTS.md")
    md.write_text(render_markdown(results))
    plot_targets(results, out_path.with_name("targets.png"))
    print(f"bench: wrote {out_path}, {md} and {out_path.with_name('targets.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
