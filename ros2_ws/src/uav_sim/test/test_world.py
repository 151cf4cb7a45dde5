import math

import numpy as np
import pytest

from uav_sim.world import (
    MIN_PASSAGE,
    NUM_CORRIDOR_LAYOUTS,
    WorldConfig,
    corridor_static,
    generate_world,
    is_wall,
    shape_footprint_radius,
)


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


def _half_width(spec) -> float:
    side_walls = [s for s in spec.static if is_wall(s) and s.half_extents[0] > 2.0]
    return min(abs(s.center[1]) - s.half_extents[1] for s in side_walls)


def test_corridor_narrowing_keeps_everything_inside_a_narrower_corridor():
    widths = []
    for seed in range(40):
        spec = generate_world(WorldConfig(corridor_narrowing=1.0), np.random.default_rng(seed))
        hw = _half_width(spec)
        widths.append(hw)
        assert 2.0 - 1e-9 <= hw <= 3.0 + 1e-9
        assert sum(is_wall(s) for s in spec.static) == 4
        for s in spec.static:
            if not is_wall(s):
                assert abs(s.center[1]) + shape_footprint_radius(s) < hw
                # the wider gap beside it is never narrower than the paper corridor's narrowest
                assert hw + abs(s.center[1]) - shape_footprint_radius(s) >= MIN_PASSAGE - 1e-9
        assert len(spec.movers) <= round(7 * hw / 3.0)  # not more crowded than the paper's corridor
        for m in spec.movers:
            assert -hw - 1e-9 <= m.y_low - m.shape.radius and m.y_high + m.shape.radius <= hw + 1e-9
        for y in (spec.start[1], spec.goal[1]):
            assert abs(y) <= hw - 0.8 + 1e-9
    assert min(widths) < 2.3 and max(widths) > 2.7  # the draw spans the range, not one width


def test_no_narrowing_draws_the_paper_corridor_from_the_same_stream():
    spec = generate_world(WorldConfig(corridor_narrowing=0.0), np.random.default_rng(1))
    assert _half_width(spec) == pytest.approx(3.0) and spec.static == corridor_static(spec.layout)
    # pinned from the code before the option existed: seeds keep giving the same episodes
    assert spec.start[1] == pytest.approx(1.409776239648398, abs=1e-12)
    assert spec.goal[1] == pytest.approx(0.04820575664363602, abs=1e-12)
    assert spec.movers[0].shape.center[0] == pytest.approx(25.835896863659478, abs=1e-12)
    assert spec.static[-1].center[:2] == pytest.approx((24.338140676635955, 2.080629569127298), abs=1e-12)


@pytest.mark.parametrize(
    "cfg",
    [
        WorldConfig(corridor_narrowing=-0.1),
        WorldConfig(corridor_narrowing=1.6),
        WorldConfig(corridor_narrowing=math.nan),
        WorldConfig(world="tunnel", corridor_narrowing=0.5),
    ],
)
def test_bad_corridor_narrowing_is_refused(cfg):
    with pytest.raises(ValueError, match="corridor_narrowing"):
        generate_world(cfg, np.random.default_rng(0))


def test_a_thinned_narrow_corridor_keeps_its_walls():
    # below 2 m of half-width the end walls are no longer than an obstacle is wide in a 4 m corridor; they must
    # still count as walls, or obstacle_fraction thins them away
    widths = []
    for seed in range(20):
        spec = generate_world(WorldConfig(corridor_narrowing=1.5, obstacle_fraction=0.0), np.random.default_rng(seed))
        widths.append(_half_width(spec))
        assert len(spec.static) == 4 and all(is_wall(s) for s in spec.static) and not spec.movers
    assert min(widths) < 2.0
