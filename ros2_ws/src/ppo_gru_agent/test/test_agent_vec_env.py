import functools

import numpy as np

from ppo_gru_agent.vec_env import SubprocVecEnv, make_env

CUE = "ppo_gru_agent.toy_envs:ppo_gru_agent/CueMemory-v0"


def test_subprocess_workers_match_in_process():
    fns = [functools.partial(make_env, CUE, {}) for _ in range(5)]
    seeds = [11, 12, 13, 14, 15]
    local, remote = SubprocVecEnv(fns, 0, seeds), SubprocVecEnv(fns, 2, seeds)
    try:
        np.testing.assert_array_equal(local.reset(), remote.reset())
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(20):
            a = rng.uniform(-1, 1, (5, 1)).astype(np.float32)
            lo, ro = local.step(a), remote.step(a)
            for x, y in zip(lo[:4], ro[:4]):
                np.testing.assert_array_equal(x, y)
            assert lo[4].keys() == ro[4].keys()
            for i in lo[4]:
                np.testing.assert_array_equal(lo[4][i][0], ro[4][i][0])
                assert lo[4][i][1] == ro[4][i][1]
                ended += 1
        assert ended == 10  # episodes of 8 steps: each env ended twice in 20 steps
    finally:
        local.close()
        remote.close()
