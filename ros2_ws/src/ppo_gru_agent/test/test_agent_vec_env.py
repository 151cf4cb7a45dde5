import functools

import numpy as np

from ppo_gru_agent.vec_env import EnvGroup, make_env

CUE = "toy_envs:ppo_gru_agent/CueMemory-v0"


def test_env_group_auto_resets_and_reports_episodes():
    fns = [functools.partial(make_env, CUE, {}) for _ in range(3)]
    group, alone = EnvGroup(fns, [11, 12, 13]), [fn() for fn in fns]
    try:
        np.testing.assert_array_equal(
            group.reset(), np.stack([e.reset(seed=s)[0] for e, s in zip(alone, [11, 12, 13])])
        )
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(20):
            a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
            obs, rew, term, trunc, final = group.step(a)
            for i, e in enumerate(alone):
                o, r, t, u, _ = e.step(a[i])
                assert (rew[i], term[i], trunc[i]) == (r, t, u)
                if t or u:
                    np.testing.assert_array_equal(final[i][0], o)
                    assert final[i][1]["length"] == 8
                    o, _ = e.reset()
                    ended += 1
                np.testing.assert_array_equal(obs[i], o)
        assert ended == 6 and group.guide_actions is None  # episodes of 8 steps: each env ended twice in 20 steps
    finally:
        group.close()


def test_batched_stepping_gives_each_env_its_own_step():
    """A worker steps its deltanav envs with one LiDAR cast for all (UavNavEnv.step_many): every observation,
    reward, end flag and episode statistic is the one the env's own step() gives, resets and movers included."""
    import gymnasium as gym

    from ppo_gru_agent.vec_env import EpisodeTracker, batched_step_fn, step_envs

    from uav_sim.env import UavNavEnv

    assert batched_step_fn([make_env("deltanav/Corridor-v0") for _ in range(2)]) is not None  # what train makes
    # the env's own time limit (gym.make would turn max_episode_steps into a TimeLimit wrapper)
    kwargs = [{"layout": k % 3, "max_episode_steps": 60, "num_dynamic_obstacles": 3 + k} for k in range(3)]
    batched = [gym.wrappers.OrderEnforcing(UavNavEnv(**kw)) for kw in kwargs]
    single = [gym.wrappers.OrderEnforcing(UavNavEnv(**kw)) for kw in kwargs]
    many = batched_step_fn(batched)
    assert many is not None
    trackers_b, trackers_s = [EpisodeTracker() for _ in kwargs], [EpisodeTracker() for _ in kwargs]
    for k, (b, s) in enumerate(zip(batched, single)):
        np.testing.assert_array_equal(b.reset(seed=40 + k)[0], s.reset(seed=40 + k)[0])
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(150):
        actions = rng.uniform(-1, 1, (len(kwargs), 4)).astype(np.float32)
        ob, rb, tb, ub, fb = step_envs(batched, trackers_b, actions, many)
        outs = [s.step(a) for s, a in zip(single, actions)]
        for k, (s, tr, (o, r, t, u, info)) in enumerate(zip(single, trackers_s, outs)):
            tr.add(r, info)
            if t or u:
                assert k in fb and fb[k][1] == tr.finish(info, t, u)
                np.testing.assert_array_equal(fb[k][0], o)
                o, _ = s.reset()
                ends += 1
            np.testing.assert_array_equal(ob[k], np.asarray(o, np.float32))
            assert (rb[k], tb[k], ub[k]) == (r, t, u)
    assert ends >= 3  # the time limit ended episodes, and the envs went on after the reset

    # any other wrapper must see every step: then each env steps on its own
    limited = [make_env("deltanav/Corridor-v0", {"max_episode_steps": 10})]
    assert batched_step_fn(limited) is None
    for e in batched + single + limited:
        e.close()
