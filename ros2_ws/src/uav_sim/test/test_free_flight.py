"""The free-flight fast path (``SimConfig.free_flight``) flies what pybullet flies, contacts included."""

import numpy as np
import pybullet as p
import pytest

from uav_sim.env import UavNavEnv
from uav_sim.simulator import Simulator
from uav_sim.world import Box, Cylinder, ShapeArrays, Sphere


def test_pybullet_integrates_a_force_free_body_as_x_plus_v_h():
    sim = Simulator()
    sim.reset(np.random.default_rng(0))
    c, vid, h = sim.client, sim.vehicle_id, sim.dt / sim.substeps
    pos = np.array(p.getBasePositionAndOrientation(vid, physicsClientId=c)[0])
    rng = np.random.default_rng(1)
    for _ in range(50):
        v = rng.uniform(-0.5, 0.5, 3)
        p.resetBaseVelocity(vid, v.tolist(), (0, 0, 0), physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        new = np.array(p.getBasePositionAndOrientation(vid, physicsClientId=c)[0])
        assert np.array_equal(new, pos + v * h)  # bit for bit: what the fast path relies on
        assert np.array_equal(np.array(p.getBaseVelocity(vid, physicsClientId=c)[0]), v)
        pos = new
    sim.close()


def fly(free_flight: bool, seed: int, actions):
    env = UavNavEnv(seed=seed, lidar_noise_std=0.01)
    env.sim.cfg.free_flight = free_flight
    obs, _ = env.reset()
    trace = [obs]
    calls = {"pybullet": 0}
    pybullet_flight = env.sim._pybullet_flight

    def counted(*a):
        calls["pybullet"] += 1
        return pybullet_flight(*a)

    env.sim._pybullet_flight = counted
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        trace.append(
            (
                obs,
                r,
                term,
                trunc,
                info["collision"],
                info["in_contact"],
                info["collisions"],
                info["position"],
                info["velocity"],
                info["attitude"],
                info["path_length"],
            )
        )
        if term or trunc:
            trace.append(env.reset()[0])
    env.close()
    return trace, calls["pybullet"]


@pytest.mark.parametrize("seed", [0, 3])
def test_fast_path_flies_pybullets_trajectory(seed):
    # full-speed dashes in random directions: the vehicle hits walls, obstacles and movers many times
    rng = np.random.default_rng(seed)
    actions = np.repeat(rng.uniform(-1, 1, (40, 4)), 20, axis=0).astype(np.float32)
    actions[:, 3] *= 0.3
    fast, fast_pybullet_steps = fly(True, seed, actions)
    ref, ref_pybullet_steps = fly(False, seed, actions)
    assert ref_pybullet_steps == len(actions)
    assert 0 < fast_pybullet_steps < 0.6 * len(actions)  # both paths are exercised
    contacts = sum(1 for row in ref if isinstance(row, tuple) and row[5])
    assert contacts > 10
    for a, b in zip(fast, ref, strict=True):
        if isinstance(a, tuple):
            assert a[2:7] == b[2:7]  # ends, collision onsets, contacts and counts: identical
            for x, y in zip(a[:2] + a[7:], b[:2] + b[7:], strict=True):
                # bit for bit in free flight; a contact step after free flight may differ in the last bit
                # (pybullet's body is re-placed then), which the following contacts carry: 1e-12 m seen
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
        else:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_shape_distance_is_exact_for_boxes_and_cylinders_and_a_lower_bound_for_spheres():
    box = Box((1.0, 2.0, 1.5), (0.5, 0.2, 1.5), yaw=np.pi / 2)  # yawed: 0.2 along x, 0.5 along y
    assert ShapeArrays([box]).min_distance((1.0 + 0.2 + 0.3, 2.0, 1.5)) == pytest.approx(0.3)
    assert ShapeArrays([box]).min_distance((1.0, 2.0 + 0.5 + 0.4, 1.5)) == pytest.approx(0.4)
    assert ShapeArrays([box]).min_distance((1.0, 2.0, 1.5)) == pytest.approx(-0.2)  # inside: minus the depth
    assert ShapeArrays([box]).min_distance((1.0, 2.0, 3.0 + 0.6)) == pytest.approx(0.6)  # above the top
    cyl = Cylinder((0.0, 0.0, 1.0), 0.3, 2.0)
    assert ShapeArrays([cyl]).min_distance((1.0, 0.0, 1.0)) == pytest.approx(0.7)
    assert ShapeArrays([cyl]).min_distance((0.3 + 0.3, 0.0, 2.0 + 0.4)) == pytest.approx(0.5)  # off the rim
    ball = Sphere((0.0, 0.0, 1.5), 0.3)
    for q in [(1.0, 0.0, 1.5), (0.4, 0.0, 2.0), (0.2, 0.2, 1.9)]:
        d = ShapeArrays([ball]).min_distance(q)
        assert d <= np.linalg.norm(np.subtract(q, (0.0, 0.0, 1.5))) - 0.3 + 1e-12
    assert ShapeArrays([ball]).min_distance((1.0, 0.0, 1.5)) == pytest.approx(0.7)
    assert ShapeArrays([]).min_distance((0.0, 0.0, 0.0)) == np.inf


@pytest.mark.parametrize("world", ["corridor", "tunnel"])
def test_bodies_kept_across_resets_fly_a_fresh_simulations_trajectory(world, monkeypatch):
    """A reset keeps the static bodies the next world shares (simulator.FRESH_SIMULATION_EVERY): short episodes of
    full-speed dashes, with contacts, fly bit for bit what a resetSimulation before every world flies."""
    import uav_sim.simulator as simulator

    rng = np.random.default_rng(5)
    actions = np.repeat(rng.uniform(-1, 1, (60, 4)), 20, axis=0).astype(np.float32)

    def trace(fresh_every):
        monkeypatch.setattr(simulator, "FRESH_SIMULATION_EVERY", fresh_every)
        env = UavNavEnv(world=world, seed=2, max_episode_steps=100)
        rows, contacts = [env.reset()[0].tobytes()], 0
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            contacts += info["in_contact"]
            rows.append((obs.tobytes(), r, info["collisions"], info["position"].tobytes(), info["layout"]))
            if term or trunc:
                rows.append(env.reset()[0].tobytes())
        env.close()
        return rows, contacts

    kept, kept_contacts = trace(simulator.FRESH_SIMULATION_EVERY)
    fresh, _ = trace(1)
    assert kept_contacts > 5  # the contact path, where pybullet's bodies matter, is exercised
    assert sum(isinstance(row, bytes) for row in kept) > 10  # and many resets
    assert kept == fresh
