"""Compile deltanav's numba kernels once, or load them from numba's cache, before node processes start.

Each kernel (the LiDAR cast and range model, the scan registration, the flight controller, follow-the-gap's
free distance, the GRU's backward step) is compiled on its first call and cached beside its module. In a fresh
checkout every process would otherwise compile them itself, about 3 s on one core, several at once when a test
or a profile starts a node graph. ``./deltanav test``, ``up``, ``demo`` and ``bench`` run this first (well under
a second once cached).
"""

from __future__ import annotations

import sys
import time


def precompile() -> float:
    """Run every kernel once on the argument types the code passes; returns the seconds it took."""
    t0 = time.perf_counter()
    import numpy as np
    import torch
    from ppo_gru_agent.baseline import FollowTheGapPolicy
    from ppo_gru_agent.gru import gru_sequence
    from uav_sim.env import UavNavEnv
    from uav_sim.setpoints import FlightSetpoint

    env = UavNavEnv(seed=0)
    try:
        obs, _ = env.reset(seed=0)
        guide = FollowTheGapPolicy(delta_lidar=True)
        for _ in range(3):
            obs, *_ = env.step(guide.act(obs))
        UavNavEnv.step_many([env], [guide.act(obs)])  # the batched cast
        # the controller's sub-step as the pybullet path calls it (free flight runs it inside its own kernel)
        env.sim.controller.substep(
            FlightSetpoint(velocity=np.zeros(3)), env.sim.state.position, env.sim.state.velocity, 0.0, 1.0 / 120
        )
    finally:
        env.close()
    gi = torch.zeros(2, 1, 6, requires_grad=True)  # the PPO update's backward, float32 as in training
    gru_sequence(gi, torch.zeros(1, 2), torch.zeros(6, 2), torch.zeros(6), torch.ones(2, 1))[0].sum().backward()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    seconds = precompile()
    print(f"[deltanav] numba kernels ready ({seconds:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
