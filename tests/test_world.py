"""Golden values computed by hand for the world: kinematics, crash, target, sensing geometry."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipate.sim import _jit, fitted, sensing, world
from anticipate.sim.sensors import CURVE_PARAMS, SENSOR_ANGLES, ir_curve

W, H, R = 0.60, 0.20, 0.0275
BASE, DT = 0.053, 0.1
P = tuple(CURVE_PARAMS)


def test_straight_line_at_equal_wheel_speeds():
    """Equal wheel speeds move the centre v*dt along the heading and keep the heading."""
    th = 0.3
    x, y, th1, c, s = world.move(0.1, 0.1, th, math.cos(th), math.sin(th), 0.05, 0.05, DT, BASE)
    assert x == pytest.approx(0.1 + 0.005 * math.cos(0.3), abs=1e-15)
    assert y == pytest.approx(0.1 + 0.005 * math.sin(0.3), abs=1e-15)
    assert th1 == th
    assert (c, s) == pytest.approx((math.cos(th), math.sin(th)), abs=1e-15)


def test_rotation_in_place():
    """Opposite wheel speeds turn by 2 v dt / base about the centre, which does not move."""
    x, y, th, c, s = world.move(0.3, 0.1, 0.0, 1.0, 0.0, -0.08, 0.08, DT, BASE)
    turn = 2 * 0.08 * DT / BASE
    assert (x, y) == (0.3, 0.1)
    assert th == pytest.approx(turn, abs=1e-15)
    assert (c, s) == pytest.approx((math.cos(turn), math.sin(turn)), abs=1e-14)


def test_quarter_arc_in_one_step():
    """Left wheel still, right wheel at (pi/2) base / dt: a quarter circle of radius base/2
    about the left wheel, from (0, 0) heading +x to (base/2, base/2) heading +y."""
    vr = (math.pi / 2) * BASE / DT
    x, y, th, c, s = world.move(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, vr, DT, BASE)
    assert (x, y) == pytest.approx((BASE / 2, BASE / 2), abs=1e-14)
    assert th == pytest.approx(math.pi / 2, abs=1e-14)
    assert (c, s) == pytest.approx((0.0, 1.0), abs=1e-14)


def test_arc_over_many_steps_matches_the_circle():
    """100 steps of a constant arc end on the circle of radius v / omega."""
    vl, vr = 0.02, 0.08
    v, omega = 0.5 * (vl + vr), (vr - vl) / BASE
    x, y, th, c, s = 0.0, 0.0, 0.0, 1.0, 0.0
    for _ in range(100):
        x, y, th, c, s = world.move(x, y, th, c, s, vl, vr, DT, BASE)
    a = omega * DT * 100
    rad = v / omega
    assert x == pytest.approx(rad * math.sin(a), abs=1e-12)
    assert y == pytest.approx(rad * (1 - math.cos(a)), abs=1e-12)
    assert th == pytest.approx(math.remainder(a, 2 * math.pi), abs=1e-12)


@given(st.floats(0.05, 0.55), st.floats(0.05, 0.15), st.floats(-math.pi, math.pi),
       st.floats(-0.08, 0.08), st.floats(-0.08, 0.08))
@settings(max_examples=200, deadline=None)
def test_forward_then_backward_returns_to_start(x, y, th, vl, vr):
    """Wheel speeds (vl, vr) then (-vl, -vr) return to the start pose."""
    p = world.move(x, y, th, math.cos(th), math.sin(th), vl, vr, DT, BASE)
    x2, y2, th2, c2, s2 = world.move(*p, -vl, -vr, DT, BASE)
    assert (x2, y2) == pytest.approx((x, y), abs=1e-12)
    assert math.cos(th2 - th) == pytest.approx(1.0, abs=1e-12)


def test_crash_exactly_when_the_disc_touches_a_wall():
    """The disc touches the wall x = 0 when x = radius: a crash there, not a hair before."""
    assert world.touches_wall(R, 0.1, R, W, H)
    assert not world.touches_wall(R + 1e-12, 0.1, R, W, H)
    assert world.touches_wall(W - R, 0.1, R, W, H)
    assert not world.touches_wall(W - R - 1e-12, 0.1, R, W, H)
    assert world.touches_wall(0.3, R, R, W, H) and world.touches_wall(0.3, H - R, R, W, H)
    assert not world.touches_wall(0.3, 0.1, R, W, H)


def test_target_reached_strictly_inside_2cm():
    """The robot centre must be strictly inside the 2 cm target disc."""
    assert world.in_target(0.3 + 0.0199, 0.1, 0.3, 0.1, 0.02)
    assert not world.in_target(0.3 + 0.0201, 0.1, 0.3, 0.1, 0.02)
    assert not world.in_target(0.3, 0.1 + 0.02, 0.3, 0.1, 0.02)
    assert world.in_target(0.3 + 0.012, 0.1 + 0.012, 0.3, 0.1, 0.02)  # 16.97 mm away


def test_wheel_speeds_map_motor_outputs():
    """Motor output o in [0,1] maps to (2o - 1) * max_speed."""
    assert world.wheel_speeds(0.0, 1.0, 0.08) == (-0.08, 0.08)
    assert world.wheel_speeds(0.5, 0.75, 0.08) == (0.0, 0.04)


def _hand_curve(d: float, a: float) -> float:
    d_sat, d_max, decay, k = CURVE_PARAMS
    d_eff = d + k * (1 - math.cos(a))
    v = (math.exp((d_max - d_eff) / decay) - 1) / (math.exp((d_max - d_sat) / decay) - 1)
    return min(max(v, 0.0), 1.0) if math.cos(a) > 0 else 0.0


@pytest.mark.parametrize("gap_mm", [2.0, 10.0, 20.0, 25.0, 30.0, 36.0, 50.0])
def test_sensor_facing_a_wall_reads_the_curve(gap_mm):
    """Robot mid-height heading +x, its rim gap_mm from the wall x = W: sensor 2 (+10 deg)
    sees only that wall, at distance gap + R (1 - cos 10 deg) and incidence 10 deg."""
    x = W - R - gap_mm * 1e-3
    got = sensing.curve_sensor(2, x, 0.1, 1.0, 0.0, 1.0, W, H, R, P)
    a = SENSOR_ANGLES[2]
    d = W - (x + R * math.cos(a))
    assert got == pytest.approx(_hand_curve(d, a), abs=1e-9)


def test_sensor_readings_saturate_close_and_vanish_far():
    """Close up the front sensors read 1; beyond ~40 mm every sensor reads exactly 0."""
    near = [sensing.curve_sensor(i, W - R - 0.002, 0.1, 1.0, 0.0, 1.0, W, H, R, P) for i in (2, 3)]
    assert near == [1.0, 1.0]
    far = [sensing.curve_sensor(i, 0.3, 0.1, 1.0, 0.0, 1.0, W, H, R, P) for i in range(8)]
    assert far == [0.0] * 8


@pytest.mark.parametrize("gap_mm", [12.0, 18.0, 22.0])
def test_white_walls_read_higher_than_dark(gap_mm):
    """Dark walls (distances divided by 0.5) read less than white ones at the same distance."""
    x = W - R - gap_mm * 1e-3
    white = sensing.curve_sensor(2, x, 0.1, 1.0, 0.0, 1.0, W, H, R, P)
    dark = sensing.curve_sensor(2, x, 0.1, 1.0, 0.0, 1.0 / 0.5, W, H, R, P)
    assert white > dark >= 0.0


def test_corner_sums_both_walls_and_clips():
    """In a corner both walls contribute; the sum is clipped to 1."""
    x, y = W - R - 0.02, H - R - 0.02
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    both = sensing.curve_sensor(1, x, y, c, s, 1.0, W, H, R, P)  # +45 deg: faces the top wall
    only_top = sensing.curve_sensor(1, 0.3, y, c, s, 1.0, W, H, R, P)
    assert 0.0 <= only_top <= both <= 1.0


@given(st.floats(R, W - R), st.floats(R, H - R), st.floats(-math.pi, math.pi),
       st.sampled_from([1.0, 2.0]), st.floats(-1.0, 1.0), st.floats(-5.0, 5.0))
@settings(max_examples=300, deadline=None)
def test_readings_and_pair_means_stay_in_unit_interval(x, y, th, inv_rho, _u, z):
    """Every reading, with noise, is in [0, 1]; a pair mean lies between its two sensors."""
    c, s = math.cos(th), math.sin(th)
    r = [sensing.add_noise(sensing.curve_sensor(i, x, y, c, s, inv_rho, W, H, R, P), z, 0.03)
         for i in range(8)]
    assert all(0.0 <= v <= 1.0 for v in r)
    means = sensing.pair_means(*r)
    for m, (a, b) in zip(means, ((0, 1), (2, 3), (4, 5), (6, 7)), strict=True):
        assert min(r[a], r[b]) <= m <= max(r[a], r[b])


@_jit.plain
def _four_walls(i, x, y, c, s, inv_rho, p):
    """The 4-wall sum EvoRobot adds up, and the two farther walls' readings, compiled with the
    kernel's flags (multiply-adds fuse as in ``curve_sensor``)."""
    ci, si = sensing.SENSOR_COS[i], sensing.SENSOR_SIN[i]
    dx = c * ci - s * si
    dy = s * ci + c * si
    px, py = x + R * dx, y + R * dy
    far_x = (ir_curve((W - px) * inv_rho, dx, dy, p) if px <= W - px
             else ir_curve(px * inv_rho, -dx, -dy, p))
    far_y = (ir_curve((H - py) * inv_rho, dy, -dx, p) if py <= H - py
             else ir_curve(py * inv_rho, -dy, dx, p))
    four = (ir_curve(px * inv_rho, -dx, -dy, p) + ir_curve((W - px) * inv_rho, dx, dy, p)
            + ir_curve(py * inv_rho, -dy, dx, p) + ir_curve((H - py) * inv_rho, dy, -dx, p))
    return min(four, 1.0), far_x, far_y


@given(st.floats(R, W - R), st.floats(R, H - R), st.floats(-math.pi, math.pi),
       st.sampled_from([1.0, 2.0]))
@settings(max_examples=300, deadline=None)
def test_nearer_walls_only_equals_the_sum_over_all_four(x, y, th, inv_rho):
    """curve_sensor evaluates one wall per axis; the sum over all 4 walls (what EvoRobot adds
    up) is the same reading, because the farther walls read exactly 0 in this arena.  (Equal
    to the last bit or two only: all compiled code may fuse multiply-adds, _jit.HELPER, and
    the two codes have different shapes, so LLVM fuses differently.)"""
    assert fitted.far_walls_out_of_range(W, H, P[1])
    c, s = math.cos(th), math.sin(th)
    for i in range(8):
        four, far_x, far_y = _four_walls(i, x, y, c, s, inv_rho, P)
        assert (far_x, far_y) == (0.0, 0.0)
        one = sensing.curve_sensor(i, x, y, c, s, inv_rho, W, H, R, P)
        assert one == pytest.approx(four, rel=1e-13, abs=1e-15)


def test_arena_too_small_for_nearer_wall_sensing_is_refused():
    from anticipate.kernel import KernelParams

    with pytest.raises(ValueError, match="too small for the IR curve"):
        KernelParams(arena_width=0.6, arena_height=0.07).scalars()
