"""Fingerprint of the env's behaviour, for performance work that must not change it.

Flies random actions through three worlds (7,200 steps, 45 collisions, about 5 % of the steps on the pybullet
contact path) and prints a SHA-256 over every observation, position, collision count and flight mode, and one over
the rewards. Run it before and after a change: the same first hash means the trajectories are bit for bit the same.

    ./deltanav env python bench/trajectory_hash.py

On the 2-core Intel Xeon (AVX-512) development machine the trajectory hash is 432d2ae0280e73a8. It is not a
test: numpy's SIMD functions (arctan2 in the registration) round by the CPU's instruction
set, so another machine may print another hash for the same code.
"""

from __future__ import annotations

import hashlib

import numpy as np

from uav_sim.env import UavNavEnv

RUNS = (("corridor", 0), ("tunnel", 1), ("corridor", 2))
STEPS_PER_RUN = 2400


def fingerprint() -> tuple[str, str, int]:
    """(trajectory hash, reward hash, collisions), each hash's first 16 hex digits."""
    trajectory, rewards, collisions = hashlib.sha256(), [], 0
    for world, seed in RUNS:
        env = UavNavEnv(world=world, seed=seed, max_episode_steps=400)
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(STEPS_PER_RUN):
            action = rng.uniform(-1, 1, 4).astype(np.float32)
            action[0] = abs(action[0])  # mostly forward, so the runs reach the obstacles
            obs, reward, terminated, truncated, info = env.step(action)
            for part in (obs, info["position"], np.array([info["collisions"]])):
                trajectory.update(part.tobytes())
            trajectory.update(info["flight_mode"].encode())
            rewards.append(reward)
            collisions += info["collision"]  # onsets
            if terminated or truncated:
                env.reset()
        env.close()
    return trajectory.hexdigest()[:16], hashlib.sha256(np.array(rewards).tobytes()).hexdigest()[:16], collisions


if __name__ == "__main__":
    traj, rew, n = fingerprint()
    print(f"trajectory {traj}  rewards {rew}  collisions {n}")
