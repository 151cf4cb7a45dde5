"""End to end on the real env (skipped when uav_sim / its dependencies are not importable)."""

import json

import pytest

pytest.importorskip("pybullet")
try:
    import uav_sim  # noqa: F401
    from uav_sim.env import UavNavEnv  # noqa: F401
except Exception as e:  # pragma: no cover
    pytest.skip(f"uav_sim env not importable: {e}", allow_module_level=True)

from ppo_gru_agent.checkpoint import LearnedPolicy, load_checkpoint
from ppo_gru_agent.evaluate import main as evaluate_main
from ppo_gru_agent.evaluation import METRIC_KEYS
from ppo_gru_agent.train import main as train_main


@pytest.mark.parametrize("variant,obs_dim", [("gru_delta", 729), ("lstm", 369)])
def test_train_and_evaluate_on_corridor(tmp_path, variant, obs_dim):
    out = tmp_path / variant
    rc = train_main(
        [
            "--variant",
            variant,
            "--total-steps",
            "128",
            "--num-envs",
            "2",
            "--rollout-steps",
            "64",
            "--seq-len",
            "32",
            "--workers",
            "0",
            "--eval-episodes",
            "1",
            "--no-progress",
            "--no-tensorboard",
            "--env-arg",
            "max_episode_steps=40",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    _, meta = load_checkpoint(out / "last.safetensors")
    assert meta["obs_dim"] == obs_dim and meta["variant"] == variant
    assert [n for n, _ in meta["observation_layout"]][:2] == (
        ["lidar", "delta"] if obs_dim == 729 else ["lidar", "velocity"]
    )
    pol = LearnedPolicy.from_checkpoint(out / "best.safetensors")
    assert pol.env_kwargs == {"delta_lidar": variant == "gru_delta"}
    js = tmp_path / "m.json"
    assert (
        evaluate_main(
            [
                "--policy",
                str(out / "best.safetensors"),
                "--world",
                "corridor",
                "--episodes",
                "1",
                "--seed",
                "5",
                "--env-arg",
                "max_episode_steps=30",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    res = json.loads(js.read_text())
    for k in (*METRIC_KEYS, "episodes", "seed", "world", "policy", "per_episode"):
        assert k in res, k
    assert res["episodes"] == 1 and res["world"] == "corridor"


def test_every_reader_of_the_goal_scales_it_as_the_env_does_in_every_world():
    """The relative goal in the observation is divided by one scale in every world. The env, the policy node's
    assembler and the baseline's decoder must agree, in the tunnel too: it once used its own width in the env,
    another in the policy node, and the corridor's in the baseline."""
    from uav_sim.world import GOAL_SCALE
    import numpy as np

    from ppo_gru_agent.baseline import FollowTheGapPolicy
    from ppo_gru_agent.onboard import ObservationAssembler
    from uav_sim.env import UavNavEnv

    for world in ("corridor", "tunnel"):
        env = UavNavEnv(world=world, seed=1)
        env.reset()
        scale = tuple(GOAL_SCALE)
        assert scale == tuple(ObservationAssembler(delta_lidar=True).goal_scale), world
        assert scale == tuple(FollowTheGapPolicy().cfg.goal_scale), world
        # and the observation's goal part is the goal offset divided by it
        obs = env._observe()
        rel = np.asarray(env.spec_world.goal) - env.sim.state.position
        np.testing.assert_allclose(obs[-3:], np.clip(rel / np.asarray(scale), -1, 1), atol=1e-6)
        env.close()
