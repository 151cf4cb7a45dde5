"""The analytic LiDAR is held to pybullet's rayTestBatch beam by beam, on every layout and the tunnel, movers included."""

import math

import numpy as np
import pytest

from uav_sim.lidar import cast_analytic, plane_section
from uav_sim.setpoints import FlightSetpoint
from uav_sim.simulator import SimConfig, Simulator
from uav_sim.world import NUM_CORRIDOR_LAYOUTS, WorldConfig

CASES = [("corridor", k) for k in range(NUM_CORRIDOR_LAYOUTS)] + [("tunnel", 0)]


def ill_conditioned(origin, yaw, section, cfg, nominal, tol=0.01):
    """Beams whose range jumps by more than ``tol`` when the ray moves by 0.1 degree or 5 mm sideways.

    Those are tangent rays (grazing a cylinder's silhouette or running along a box face): whether they hit,
    and where, is decided by sub-millimetre details such as Bullet's collision margin, not by the geometry.
    """
    bad = np.zeros(len(nominal), dtype=bool)
    nom = np.where(np.isfinite(nominal), nominal, 99.0)
    for dyaw in (-0.002, 0.002):
        r = cast_analytic(origin[:2], yaw + dyaw, section, cfg)
        bad |= np.abs(np.where(np.isfinite(r), r, 99.0) - nom) > tol
    for shift in (-0.005, 0.005):
        for axis in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
            r = cast_analytic(origin[:2] + shift * axis, yaw, section, cfg)
            bad |= np.abs(np.where(np.isfinite(r), r, 99.0) - nom) > tol
    return bad


@pytest.mark.parametrize("world,layout", CASES)
def test_analytic_matches_pybullet_beam_by_beam(world, layout):
    sim = Simulator(SimConfig(world=WorldConfig(world=world, layout=layout)))
    spec = sim.reset(np.random.default_rng(100 + layout))
    assert len(spec.movers) > 0
    beams = agree = inf_beams = 0
    for k in range(60):
        sim.step(FlightSetpoint(velocity=np.array([1.5, 0.6 * math.sin(k / 8), 0.0]), yaw_rate=0.4))
        a = sim.true_distances("analytic")
        a = np.where(a <= sim.cfg.lidar.range_max, a, np.inf)
        b = sim.true_distances("pybullet")
        section = plane_section(spec.shapes_at(sim.state.time), sim.state.position[2])
        with np.errstate(invalid="ignore"):
            same = (np.isinf(a) & np.isinf(b)) | (np.abs(a - b) <= 0.01)
        beams += len(a)
        agree += int(same.sum())
        inf_beams += int((np.isinf(a) & np.isinf(b)).sum())
        if not same.all():
            a_clip = np.where(a <= sim.cfg.lidar.range_max, a, np.inf)
            tangent = ill_conditioned(sim.state.position, sim.state.yaw, section, sim.cfg.lidar, a_clip)
            for i in np.flatnonzero(~same):
                assert tangent[i], f"beam {i} differs ({a[i]:.4f} vs pybullet {b[i]:.4f}) and is not a tangent ray"
    assert agree / beams >= 0.995
    assert inf_beams > 0  # the +inf case is exercised too
    sim.close()


def test_cached_static_cut_is_the_cut_at_every_height():
    # a box whose top (1.6 m) lies inside the flight band: the cached cut must change exactly there
    from uav_sim.lidar import AnalyticLidar, LidarConfig
    from uav_sim.world import Box, Cylinder

    shapes = [
        Box((3.0, 0.0, 0.8), (0.3, 0.3, 0.8)),
        Cylinder((5.0, 1.0, 1.5), 0.3, 3.0),
        Box((15.0, 3.1, 3.25), (15.2, 0.1, 3.25)),
    ]
    lidar = AnalyticLidar(LidarConfig())
    assert [len(a) for a in lidar.section([], 1.5)] == [0, 0, 0, 0, 0]  # no static shapes yet: an empty cut
    lidar.set_static(shapes)
    for z in [1.3, 1.45, 1.59, 1.6, 1.61, 1.7, 1.55, 1.3, 1.65, 1.5]:
        got, want = lidar.section([], z), plane_section(shapes, z)
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b), z
    assert len(lidar.section([], 1.5)[4]) == 2 and len(lidar.section([], 1.65)[4]) == 1


def test_range_model_rep117_and_noise_draws():
    """REP 117: +inf beyond range_max (and for NaN), -inf closer than range_min; noise only on returns, one draw
    each in beam order from the env's generator, clipped into [range_min, range_max]."""
    from uav_sim.lidar import LidarConfig, apply_range_model

    cfg = LidarConfig(noise_std=0.05)
    d = np.array([1.0, np.inf, 0.01, 5.0, 6.0, np.nan, 4.99, 0.07])
    clean = apply_range_model(d, cfg, None)
    assert clean.dtype == np.float32
    assert clean.tolist() == [1.0, np.inf, -np.inf, 5.0, np.inf, np.inf, np.float32(4.99), np.float32(0.07)]
    noisy = apply_range_model(d, cfg, np.random.default_rng(7))
    returns = np.array([0, 2, 3, 6, 7])
    draws = np.random.default_rng(7).normal(0.0, 0.05, size=len(returns))
    expect = np.clip(d[returns] + draws, cfg.range_min, cfg.range_max).astype(np.float32)
    expect[1] = -np.inf  # the 0.01 m return stays "too close" whatever its noise
    assert noisy[returns].tolist() == expect.tolist()
    assert np.all(np.isposinf(noisy[[1, 4, 5]]))
