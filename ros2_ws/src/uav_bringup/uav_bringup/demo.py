"""``./deltanav demo``: the full node graph flies the shipped PPO-GRU-Delta policy through one corridor episode.

It starts the ``fly`` profile (sim_node as PX4 SITL + Gazebo, the MAVROS-like bridge, delta_node, policy_node
and the rosbag2 recorder) as supervised processes, watches ``sim/episode`` and ``sim/ground_truth/odom`` until
the episode ends, and writes ``runs/<name>/``: ``metrics.json`` (docs/design.md section 6 keys), ``trajectory.png``,
``bag/`` (a rosbag2 mcap bag of the flight) and ``logs/`` (one log per node). ``--mode inprocess`` flies the same
policy through the gymnasium env instead, without ROS. When no trained checkpoint is shipped, the demo says so and
flies the follow-the-gap baseline.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def resolve_policy(spec: str) -> str:
    from ppo_gru_agent.checkpoint import CheckpointError
    from ppo_gru_agent.evaluate import load_policy

    try:
        load_policy(spec)
        return spec
    except CheckpointError as e:
        print(f"demo: {e}\ndemo: flying the follow-the-gap baseline instead", file=sys.stderr)
        return "baseline"


def fly_inprocess(policy_spec: str, world: str, seed: int) -> dict:
    from ppo_gru_agent.evaluate import load_policy
    from ppo_gru_agent.evaluation import evaluate_policy

    result = evaluate_policy(load_policy(policy_spec), world=world, episodes=1, seed=seed)
    result["mode"] = "in-process"
    return result


def fly_graph(policy_spec: str, world: str, seed: int, clock: str, out: Path, timeout: float) -> dict:
    """Run the fly profile until one episode ends; return the evaluation-shaped result."""
    import rclpy
    from nav_msgs.msg import Odometry
    from ppo_gru_agent.evaluation import episode_metrics, summarize
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from uav_interfaces.msg import EpisodeEvent

    from .supervisor import Supervisor

    options = {
        "policy": policy_spec,
        "world": world,
        "seed": seed,
        "clock": clock,
        "record": True,
        "record_output": str(out / "bag"),
    }
    rclpy.init()
    probe = Node("demo_probe")
    events: list = []
    path: list = []
    probe.create_subscription(EpisodeEvent, "sim/episode", events.append, QoSProfile(depth=1000))
    probe.create_subscription(
        Odometry,
        "sim/ground_truth/odom",
        lambda m: path.append((m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z)),
        qos_profile_sensor_data,
    )
    sup = Supervisor(
        "fly",
        options=options,
        overrides=["sim.max_episodes=1"],
        log_dir=str(out / "logs"),
        echo_nodes=False,
        stop_on_exit=True,
    )
    t0 = time.monotonic()
    sup.start()
    try:
        last_report = 0.0
        while time.monotonic() - t0 < timeout:
            rclpy.spin_once(probe, timeout_sec=0.05)
            if not sup.running():
                raise RuntimeError(f"the graph stopped: {sup.reason} (logs in {out / 'logs'})")
            if events and time.monotonic() - last_report > 2.0:
                e = events[-1]
                print(
                    f"demo: step {e.step}, {e.distance_to_goal:5.1f} m to the goal, {e.collisions} collisions",
                    flush=True,
                )
                last_report = time.monotonic()
            if events and (events[-1].terminated or events[-1].truncated):
                break
        else:
            raise RuntimeError(f"no episode end within {timeout:.0f} s (logs in {out / 'logs'})")
        time.sleep(0.5)  # let the recorder take the last messages
    finally:
        sup.stop()
        probe.destroy_node()
        rclpy.try_shutdown()
    # the flight is the part of the path after the handshake, from the first step of the episode
    last = events[-1]
    pos = np.asarray(path)
    info = {
        "goal_reached": bool(last.goal_reached),
        "distance_to_goal": float(last.distance_to_goal),
        "collisions": int(last.collisions),
    }
    ep = episode_metrics(pos, info, float(sum(e.reward for e in events)), len(events))
    ep.update(seed=seed)
    result = summarize([ep])
    result.update(
        episodes=1,
        seed=seed,
        world=world,
        per_episode=[ep],
        mode=f"node graph ({clock})",
        wall_time_s=time.monotonic() - t0,
    )
    from uav_sim.world import WorldConfig, generate_world

    # sim_node drew its world from default_rng(seed), as the env does (tested): draw it again for the plot
    spec = generate_world(WorldConfig(world=world), np.random.default_rng(seed))
    result["trajectories"] = [
        {
            "seed": seed,
            "xy": pos[:, :2].round(3).tolist(),
            "success": ep["success"],
            "goal": list(spec.goal),
            "layout": int(spec.layout),
            "movers": [[m.shape.center[0], m.y_low, m.y_high] for m in spec.movers],
        }
    ]
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="deltanav demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", default="gru_delta", help="shipped name, checkpoint path or 'baseline'")
    ap.add_argument("--world", default="corridor", choices=["corridor", "tunnel"])
    ap.add_argument("--seed", type=int, default=2026, help="episode seed (world, start, goal, movers)")
    ap.add_argument("--mode", default="graph", choices=["graph", "inprocess"])
    ap.add_argument("--clock", default="realtime", choices=["realtime", "lockstep"], help="graph mode's clock")
    ap.add_argument("--timeout", type=float, default=120.0, help="graph mode: give up after this many seconds")
    ap.add_argument("--name", default=None, help="run name (default demo-<time>)")
    ap.add_argument("--runs-dir", default="runs")
    args = ap.parse_args(argv)

    from ppo_gru_agent.evaluation import plot_trajectories

    policy = resolve_policy(args.policy)
    out = Path(args.runs_dir) / (args.name or time.strftime("demo-%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"demo: {policy} on the {args.world}, seed {args.seed}, {args.mode} -> {out}/", flush=True)
    try:
        if args.mode == "graph":
            result = fly_graph(policy, args.world, args.seed, args.clock, out, args.timeout)
        else:
            result = fly_inprocess(policy, args.world, args.seed)
    except RuntimeError as e:
        print(f"demo: {e}", file=sys.stderr)
        return 1
    result["policy"] = policy
    ep = result["per_episode"][0]
    print(
        f"demo: {'reached the goal' if ep['success'] else 'did not reach the goal'}: {ep['steps']} steps, "
        f"{ep['collisions']} collisions, path {ep['trajectory_length_m']:.1f} m, "
        f"final distance {ep['distance_to_goal_m']:.2f} m",
        flush=True,
    )
    plot_trajectories(result, str(out / "trajectory.png"))
    (out / "metrics.json").write_text(json.dumps({k: v for k, v in result.items() if k != "trajectories"}, indent=2))
    (out / "trajectory.json").write_text(json.dumps(result["trajectories"]))
    written = ["metrics.json", "trajectory.png"] + (["bag/", "logs/"] if args.mode == "graph" else [])
    print(f"demo: wrote {', '.join(str(out / w) for w in written)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
