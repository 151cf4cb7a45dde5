import math

import numpy as np
import pytest

from uav_sim.world import (NUM_CORRIDOR_LAYOUTS, WorldConfig, corridor_static, generate_world, is_wall,
                           shape_footprint_radius)


def test_six_distinct_layouts():
    layouts = {tuple(corridor_static(k)) for k in range(NUM_CORRIDOR_LAYOUTS)}
    assert len(layouts) == NUM_CORRIDOR_LAYOUTS


@pytest.mark.parametrize("world", ["corridor", "tunnel"])
def test_movers_keep_clearance_and_speed(world):
    for seed in range(20):
        cfg = WorldConfig(world=world)
        spec = generate_world(cfg, np.random.default_rng(seed))
        assert len(spec.movers) >= 5
        statics = [s for s in spec.static if not is_wall(s)]
        for m in spec.movers:
            assert 0.3 <= m.speed <= 1.0
            for t in np.linspace(0, 60, 241):
                c = np.array(m.shape_at(t).center[:2])
                for s in statics:
                    gap = np.linalg.norm(c - np.array(s.center[:2])) - shape_footprint_radius(s) - m.shape.radius
                    assert gap >= cfg.mover_clearance - 1e-9
            assert abs(m.velocity_y(1.0)) == pytest.approx(m.speed)


def test_mover_motion_is_continuous_and_bounded():
    spec = generate_world(WorldConfig(), np.random.default_rng(1))
    for m in spec.movers:
        ys = np.array([m.position_y(t) for t in np.arange(0, 30, 0.05)])
        assert ys.min() >= m.y_low - 1e-9 and ys.max() <= m.y_high + 1e-9
        assert np.max(np.abs(np.diff(ys))) <= m.speed * 0.05 + 1e-9


def test_same_rng_same_world_and_start_goal_near_ends():
    a = generate_world(WorldConfig(), np.random.default_rng(9))
    b = generate_world(WorldConfig(), np.random.default_rng(9))
    assert a == b
    assert a.start[0] == 1.5 and a.goal[0] == 28.5 and abs(a.start[1]) <= 1.5


def test_obstacle_speed_scale():
    a = generate_world(WorldConfig(obstacle_speed_scale=0.5), np.random.default_rng(3))
    b = generate_world(WorldConfig(obstacle_speed_scale=1.0), np.random.default_rng(3))
    assert [m.speed for m in a.movers] == pytest.approx([0.5 * m.speed for m in b.movers])
