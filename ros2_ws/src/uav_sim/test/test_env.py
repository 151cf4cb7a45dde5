import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uav_sim
from uav_sim.env import UavNavEnv


@pytest.mark.parametrize("env_id", sorted(uav_sim.ENV_IDS))
@pytest.mark.parametrize("delta", [True, False])
def test_check_env_passes_for_every_id(env_id, delta):
    env = gym.make(env_id, delta_lidar=delta)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == ((729,) if delta else (369,))
    env.close()


def test_observation_layout_sizes():
    env = UavNavEnv(delta_lidar=True)
    assert env.observation_layout == [("lidar", 360), ("delta", 360), ("velocity", 3), ("attitude", 3), ("goal", 3)]
    env.close()


def rollout(seed, steps=120, **kw):
    env = UavNavEnv(**kw)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs]
    infos = []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        out.append(obs)
        infos.append((r, info["collisions"], tuple(info["position"])))
        if term or trunc:
            break
    env.close()
    return np.array(out), infos


def test_same_seed_same_episode_bit_for_bit():
    a, ia = rollout(11)
    b, ib = rollout(11)
    assert a.tobytes() == b.tobytes()
    assert ia == ib
    c, _ = rollout(12)
    assert a.shape != c.shape or a.tobytes() != c.tobytes()


def test_paper5_action_layout_drops_wy():
    env = UavNavEnv(action_layout="paper5", seed=1)
    env.reset()
    assert env.action_space.shape == (5,)
    env.step(np.array([0.5, 0, 0, 1.0, 0], dtype=np.float32))
    assert abs(env.sim.state.yaw) < 1e-9  # wy ignored, wz zero -> no yaw
    env.close()


def test_flying_forward_makes_progress_and_reward_terms_are_reported():
    env = UavNavEnv(seed=5, num_dynamic_obstacles=0, layout=0)
    env.reset()
    x0 = env.sim.state.position[0]
    for _ in range(20):
        _, r, _, _, info = env.step(np.array([1.0, 0, 0, 0], dtype=np.float32))
    assert env.sim.state.position[0] - x0 > 1.0
    assert set(info["reward_terms"]) == {"goal", "collision", "stability", "smoothness", "progress"}
    assert info["reward_terms"]["progress"] > 0
    assert abs(r - sum(info["reward_terms"].values())) < 1e-9
    env.close()


def test_goal_reached_terminates_with_bonus():
    env = UavNavEnv(seed=2, num_dynamic_obstacles=0)
    env.reset()
    env.sim.state.position[:] = np.array(env.spec_world.goal) - np.array([0.6, 0, 0])
    import pybullet as p

    p.resetBasePositionAndOrientation(
        env.sim.vehicle_id, env.sim.state.position.tolist(), (0, 0, 0, 1), physicsClientId=env.sim.client
    )
    env.reward_fn.reset(env.sim.state.velocity, env.sim.distance_to_goal())
    for _ in range(30):
        _, r, term, trunc, info = env.step(np.array([0.5, 0, 0, 0], dtype=np.float32))
        if term:
            break
    assert term and info["goal_reached"] and info["reward_terms"]["goal"] == 1500.0
    env.close()


def test_collision_onset_is_penalised_once_and_episode_continues():
    env = UavNavEnv(seed=3, num_dynamic_obstacles=0, layout=0)
    env.reset()
    onsets, terms = 0, []
    for _ in range(80):  # fly into the left wall and keep pushing
        _, r, term, trunc, info = env.step(np.array([0, 1.0, 0, 0], dtype=np.float32))
        onsets += int(info["collision"])
        terms.append(info["reward_terms"]["collision"])
        assert not term
    assert onsets == 1 == info["collisions"]
    assert terms.count(-200.0) == 1
    assert env.sim.state.position[1] < 3.0 - 0.2  # pybullet's contact kept the vehicle out of the wall
    env.close()


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0], [0, np.inf, 0, 0], [0, 0, 0]])
def test_bad_action_raises_clear_error(bad):
    env = UavNavEnv(seed=0)
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(bad, dtype=np.float32))
    env.step(np.zeros(4, dtype=np.float32))  # the env is still usable afterwards
    env.close()


def test_out_of_bounds_action_is_clipped():
    a, b = UavNavEnv(seed=4), UavNavEnv(seed=4)
    a.reset(), b.reset()
    for _ in range(10):
        oa = a.step(np.array([5.0, -7.0, 3.0, 9.0], dtype=np.float32))[0]
        ob = b.step(np.array([1.0, -1.0, 1.0, 1.0], dtype=np.float32))[0]
    assert oa.tobytes() == ob.tobytes()
    a.close(), b.close()


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"layout": 6}, "layout"),
        ({"layout": -1}, "layout"),
        ({"lidar_noise_std": -0.1}, "noise"),
        ({"world": "mars"}, "world"),
        ({"lidar_noise_std": float("nan")}, "noise"),
        ({"num_dynamic_obstacles": -2}, "num_dynamic_obstacles"),
        ({"obstacle_speed_scale": float("inf")}, "speed"),
        ({"action_layout": "joystick"}, "action_layout"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
    ],
)
def test_bad_env_arguments_raise_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UavNavEnv(**kwargs)


def test_tunnel_is_noisier_by_default():
    assert UavNavEnv(world="tunnel").sim_cfg.lidar.noise_std == 0.03
    assert UavNavEnv(world="corridor").sim_cfg.lidar.noise_std == 0.01


def test_curriculum_grows_the_obstacle_share_and_is_off_by_default():
    env = UavNavEnv(seed=0, curriculum_steps=100)
    shares = []
    for _ in range(4):
        env.reset()
        shares.append((env.sim.cfg.world.obstacle_fraction, len(env.spec_world.static), len(env.spec_world.movers)))
        for _ in range(40):
            env.step(np.zeros(4, dtype=np.float32))
    assert [s[0] for s in shares] == [0.0, 0.4, 0.8, 1.0]
    assert shares[0][1:] == (4, 0)  # walls only
    assert shares[-1][1:] == (10, 7)  # the full corridor
    full = UavNavEnv(seed=0)
    full.reset()
    assert len(full.spec_world.static) == 10 and len(full.spec_world.movers) == 7
    with pytest.raises(ValueError, match="curriculum_steps"):
        UavNavEnv(curriculum_steps=-5)


def test_sim_node_and_env_draw_the_same_world_for_a_seed():
    """What is trained is what flies: sim_node's runner and the env build identical worlds from one seed."""
    from uav_sim.simulator import SimConfig, Simulator
    from uav_sim.world import WorldConfig

    env = UavNavEnv(seed=42)
    env.reset()
    sim = Simulator(SimConfig(world=WorldConfig()))
    spec = sim.reset(np.random.default_rng(42))
    assert spec == env.spec_world


def test_goal_radius_curriculum_shrinks_to_the_papers_half_metre():
    env = UavNavEnv(seed=0, goal_radius_start=2.5, goal_curriculum_steps=100)
    radii = []
    for _ in range(3):
        env.reset()
        radii.append(round(env.sim.cfg.goal_radius, 6))
        for _ in range(50):
            env.step(np.zeros(4, dtype=np.float32))
    assert radii == [2.5, 1.5, 0.5]
    assert UavNavEnv(seed=0).sim.cfg.goal_radius == 0.5
    with pytest.raises(ValueError, match="goal_radius_start"):
        UavNavEnv(goal_radius_start=0.1)


def test_delta_without_registration_is_the_raw_scan_difference():
    """The registration ablation: the same flight, the same scans, only the delta's previous scan is not moved."""
    action = np.array([0.8, 0.3, 0.0, 0.5], dtype=np.float32)  # forward, sideways and turning: the frame moves
    envs = [UavNavEnv(seed=3, lidar_noise_std=0.0, delta_registration=reg) for reg in (True, False)]
    obs = [env.reset()[0] for env in envs]
    differs = 0
    for _ in range(20):
        prev = obs
        obs = [env.step(action)[0] for env in envs]
        registered, raw = obs
        assert np.array_equal(registered[:360], raw[:360])  # the scan itself is the same
        assert np.allclose(raw[360:720], raw[:360] - prev[1][:360], atol=1e-6)
        differs += not np.allclose(registered[360:720], raw[360:720], atol=1e-3)
    assert differs >= 15
    for env in envs:
        env.close()
    with pytest.raises(ValueError, match="delta_registration"):
        UavNavEnv(delta_registration="no")
