"""uav_sim: the pybullet world, the PX4-like vehicle, the LiDAR, the reward and the gymnasium env.

Importing the package registers ``deltanav/Corridor-v0`` and ``deltanav/Tunnel-v0``.
"""

import gymnasium as _gym

ENV_IDS = {"deltanav/Corridor-v0": "corridor", "deltanav/Tunnel-v0": "tunnel"}

for _env_id, _world in ENV_IDS.items():
    if _env_id not in _gym.registry:
        _gym.register(id=_env_id, entry_point="uav_sim.env:UavNavEnv", kwargs={"world": _world})
