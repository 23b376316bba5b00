"""IR sensor models: golden values, invariants, the fit against the real table, the loader."""

from __future__ import annotations

import math
import platform
import re
from pathlib import Path

import numba as nb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from anticipate.sim.sensors import (
    CURVE_PARAM_NAMES,
    CURVE_PARAMS,
    N_INPUTS,
    N_SENSORS,
    PAIRS,
    ROBOT_RADIUS,
    SENSOR_ANGLES,
    SENSOR_ANGLES_DEG,
    SampleFileError,
    SampleTable,
    curve_param_tuple,
    ir_curve,
    ir_curve_many,
    load_sample,
    orientation_angle,
    robot_wall_curve,
    table_reading,
)

D_SAT, D_MAX, DECAY, K_ANGLE = (float(x) for x in CURVE_PARAMS)
MIRROR = (5, 4, 3, 2, 1, 0, 7, 6)  # sensor seen in a left-right mirror


@pytest.fixture(scope="module")
def real_table(data_file) -> SampleTable:
    """The real Khepera wall table (anticipate.data finds it; skipped when it is not here)."""
    return load_sample(data_file("khepera-wall.sample"))


def hand_curve(d: float, a_deg: float) -> float:
    """The documented formula, written out with math.exp."""
    c = math.cos(math.radians(a_deg))
    if c <= 0.0:
        return 0.0
    d_eff = d + K_ANGLE * (1.0 - c)
    v = (math.exp((D_MAX - d_eff) / DECAY) - 1.0) / (math.exp((D_MAX - D_SAT) / DECAY) - 1.0)
    return min(max(v, 0.0), 1.0)


def curve(d: float, a_deg: float, p: np.ndarray = CURVE_PARAMS) -> float:
    a = math.radians(a_deg)
    return ir_curve(d, math.cos(a), math.sin(a), p)


# --- layout -------------------------------------------------------------------------------


def test_layout_constants():
    """Khepera I layout of SPEC §1, and the 4 pair means the network sees."""
    assert SENSOR_ANGLES_DEG == (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -165.0, 165.0)
    assert SENSOR_ANGLES.dtype == np.float64
    np.testing.assert_allclose(np.degrees(SENSOR_ANGLES), SENSOR_ANGLES_DEG)
    assert PAIRS == ((0, 1), (2, 3), (4, 5), (6, 7))
    assert (N_SENSORS, N_INPUTS) == (8, 4)
    assert len(CURVE_PARAM_NAMES) == CURVE_PARAMS.size == 4


# --- the curve: golden values -------------------------------------------------------------


def test_golden_literal_params():
    """With d_max - d = decay and d_max - d_sat = 2 decay, the reading is
    (e-1)/(e^2-1) = 1/(e+1)."""
    p = np.array([0.015, 0.035, 0.010, 0.020])
    assert curve(0.025, 0.0, p) == pytest.approx(0.2689414213699951, rel=1e-12)
    # 60 degrees off axis adds k (1 - 1/2) = 10 mm: d_eff = 25 mm again
    assert curve(0.015, 60.0, p) == pytest.approx(0.2689414213699951, rel=1e-9)


@pytest.mark.parametrize("d_mm", [18.0, 20.0, 25.0, 30.0, 35.0, 39.0])
def test_golden_straight_on(d_mm):
    """A sensor facing the wall straight on reads the formula's value."""
    assert curve(d_mm * 1e-3, 0.0) == pytest.approx(hand_curve(d_mm * 1e-3, 0.0), rel=1e-10,
                                                    abs=1e-12)


@pytest.mark.parametrize("d_mm,a_deg", [(5.0, 45.0), (10.0, 30.0), (12.0, -60.0), (20.0, 20.0)])
def test_golden_oblique(d_mm, a_deg):
    assert curve(d_mm * 1e-3, a_deg) == pytest.approx(hand_curve(d_mm * 1e-3, a_deg), rel=1e-10,
                                                      abs=1e-12)


@pytest.mark.parametrize("d_mm", [0.0, 1.0, 5.0, 10.0, 15.0, 17.0])
def test_saturates_near_the_body(d_mm):
    """Straight on, the reading is exactly 1 up to d_sat (~17 mm from the rim)."""
    assert curve(d_mm * 1e-3, 0.0) == 1.0


@pytest.mark.parametrize("d_mm", [40.1, 45.0, 60.0, 200.0])
def test_exactly_zero_beyond_range(d_mm):
    assert curve(d_mm * 1e-3, 0.0) == 0.0


@given(d=st.floats(D_MAX, 1.0), a=st.floats(-10.0, 10.0))
@settings(deadline=None)
def test_zero_beyond_range_at_any_angle(d, a):
    """Obliquity only adds distance, so nothing beyond d_max is ever seen."""
    assert ir_curve(d, math.cos(a), math.sin(a), CURVE_PARAMS) == 0.0


@pytest.mark.parametrize("a_deg", [90.5, 100.0, 180.0, -135.0])
def test_wall_behind_the_sensor_is_not_seen(a_deg):
    assert curve(0.001, a_deg) == 0.0


@given(a=st.floats(84.0, 90.0), rim=st.floats(0.0, 0.1))
@settings(deadline=None)
def test_grazing_wall_fades_to_zero_for_a_disc(a, rim):
    """On a disc inside the arena d >= R (1 - cos a), so the reading is already 0 from 84 deg on:
    the hard cut at cos a <= 0 never makes the simulated readings jump."""
    c = math.cos(math.radians(a))
    d = rim + ROBOT_RADIUS * (1.0 - c)
    assert ir_curve(d, c, math.sin(math.radians(a)), CURVE_PARAMS) == 0.0


@given(d=st.floats(0.0, 0.2), a=st.floats(-100.0, 100.0), rho=st.sampled_from([1.0, 0.5]))
@settings(deadline=None)
def test_curve_in_unit_interval(d, a, rho):
    v = ir_curve(d / rho, math.cos(a), math.sin(a), CURVE_PARAMS)
    assert 0.0 <= v <= 1.0


@given(d1=st.floats(0.0, 0.2), d2=st.floats(0.0, 0.2), a=st.floats(-3.2, 3.2))
@settings(deadline=None)
def test_curve_non_increasing_in_distance(d1, d2, a):
    lo, hi = sorted((d1, d2))
    c, s = math.cos(a), math.sin(a)
    assert ir_curve(lo, c, s, CURVE_PARAMS) >= ir_curve(hi, c, s, CURVE_PARAMS)


def test_curve_many_matches_scalar():
    rng = np.random.default_rng(0)
    d, a = rng.uniform(0, 0.06, 200), rng.uniform(-np.pi, np.pi, 200)
    many = ir_curve_many(d, np.cos(a), np.sin(a), CURVE_PARAMS)
    one = [ir_curve(x, math.cos(y), math.sin(y), CURVE_PARAMS) for x, y in zip(d, a, strict=True)]
    np.testing.assert_array_equal(many, one)


# --- one robot, one wall ------------------------------------------------------------------


def test_robot_facing_wall_golden():
    """Wall straight ahead at rim distance 20 mm: front sensors at +-10 deg, side/back see
    nothing."""
    out = np.empty(8)
    D = ROBOT_RADIUS + 0.020
    robot_wall_curve(D, 0.0, CURVE_PARAMS, 1.0, out)
    front = hand_curve(D - ROBOT_RADIUS * math.cos(math.radians(10.0)), 10.0)
    assert out[2] == pytest.approx(front, rel=1e-10) and out[3] == pytest.approx(front, rel=1e-10)
    side = hand_curve(D - ROBOT_RADIUS * math.cos(math.radians(45.0)), 45.0)
    assert out[1] == pytest.approx(side, rel=1e-10) and out[4] == pytest.approx(side, rel=1e-10)
    assert out[0] == out[5] == out[6] == out[7] == 0.0


@given(rim=st.floats(0.0, 0.1), beta=st.floats(-7.0, 7.0), rho=st.sampled_from([1.0, 0.5]))
@settings(deadline=None)
def test_robot_wall_curve_in_unit_interval_and_mirror_symmetric(rim, beta, rho):
    """Readings in [0, 1]; a wall mirrored left-right gives the mirrored sensors' readings."""
    out, mir = np.empty(8), np.empty(8)
    robot_wall_curve(ROBOT_RADIUS + rim, beta, CURVE_PARAMS, rho, out)
    robot_wall_curve(ROBOT_RADIUS + rim, -beta, CURVE_PARAMS, rho, mir)
    assert np.all((out >= 0.0) & (out <= 1.0))
    np.testing.assert_allclose(out, mir[list(MIRROR)], atol=1e-12)


@pytest.mark.parametrize("rim_mm", [9.0, 12.0, 15.0, 18.0, 22.0, 26.0, 30.0, 35.0])
def test_white_wall_seen_more_than_dark(rim_mm):
    """Dark walls are seen at half the range (rho = 0.5), so less at the same distance."""
    white, dark = np.empty(8), np.empty(8)
    robot_wall_curve(ROBOT_RADIUS + rim_mm * 1e-3, 0.0, CURVE_PARAMS, 1.0, white)
    robot_wall_curve(ROBOT_RADIUS + rim_mm * 1e-3, 0.0, CURVE_PARAMS, 0.5, dark)
    assert white[2] > dark[2] and white[3] > dark[3]
    assert np.all(white >= dark)


# --- the curve against the real table ----------------------------------------------------


def test_curve_fits_real_table(real_table):
    """RMSE < 0.105 over all 28,800 entries.

    Why 0.105: scripts/fit_sensors.py measures 0.1034 for the curve, 0.1077 for the best
    one-ray-per-sensor model, and 0.0967 as the floor of any function of (d, |a|) shared by
    all sensors; the threshold asks the curve to beat the best one-ray model with some margin
    for refits.
    """
    d, c, s = real_table.geometry()
    pred = ir_curve_many(d.ravel(), c.ravel(), s.ravel(), CURVE_PARAMS).reshape(d.shape)
    rmse = float(np.sqrt(np.mean((pred - real_table.values) ** 2)))
    assert rmse < 0.105, rmse


def test_curve_unbiased_on_side_lobes(real_table):
    """Close to the body (rim <= 15 mm) 40-75 deg off axis a single ray reads 0.08 too low on
    average; the curve's mean error there must stay within +-0.03."""
    d, c, s = real_table.geometry()
    pred = ir_curve_many(d.ravel(), c.ravel(), s.ravel(), CURVE_PARAMS).reshape(d.shape)
    rim = d - ROBOT_RADIUS * (1.0 - c)
    a = np.abs(np.degrees(np.arctan2(s, c)))
    lobes = (rim <= 0.015 + 1e-9) & (a >= 40.0) & (a <= 75.0)
    assert abs(float((pred - real_table.values)[lobes].mean())) < 0.03


# --- SIMD: ir_curve must stay vectorisable ------------------------------------------------


@nb.njit
def _simd_loop(d, c, s, p, out):
    pt = curve_param_tuple(p)
    for j in range(d.size):
        out[j] = ir_curve(d[j], c[j], s[j], pt)


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="checks x86 assembly")
def test_ir_curve_loop_is_simd():
    """A loop over robots calling ir_curve compiles to packed (SIMD) arithmetic and calls no libm.

    Guards the rule that ir_curve uses only + - * /, min/max, selects, sqrt and _math.exp.
    """
    n = 64
    _simd_loop(np.zeros(n), np.ones(n), np.zeros(n), CURVE_PARAMS, np.empty(n))
    asm = _simd_loop.inspect_asm(_simd_loop.signatures[0])
    # a packed fused multiply-add (vfmadd...pd: helpers may contract, _jit.HELPER) is 2 ops
    packed = (len(re.findall(r"\bv?(?:mul|add|sub|div)pd\b", asm))
              + 2 * len(re.findall(r"\bvfn?m(?:add|sub)\w*pd\b", asm)))
    # measured: 30 packed ops when vectorised (40 before FMA contraction); a math.exp inside
    # leaves 7 and a libm call
    assert packed >= 20, f"ir_curve loop did not vectorise ({packed} packed ops)"
    libm = r"(?:exp|log|pow|cos|sin|tan|atan2?)(?:@PLT)?\b"
    assert not re.search(r"\$" + libm, asm) and not re.search(r"call\w*\s+" + libm, asm)


# --- the sampled table --------------------------------------------------------------------


def test_real_table_loads(real_table):
    t = real_table
    assert t.values.shape == (20, 180, 8) and t.values.dtype == np.float64
    assert (t.n_sensors, t.n_orientations, t.n_distances) == (8, 180, 20)
    assert t.first_distance == pytest.approx(0.005) and t.distance_step == pytest.approx(0.002)
    assert t.max_range == pytest.approx(0.045)
    assert not t.values.flags.writeable
    np.testing.assert_array_equal(t.values[0, 0, 1:5], 1.0)  # wall ahead: sensors 1-4 saturated


def test_real_table_orientation_turns_clockwise(real_table):
    """A wall on the left (beta = +90 deg) saturates the left sensors 0, 1; on the right 4, 5."""
    left = [real_table.reading(0.005, math.pi / 2, i) for i in range(8)]
    right = [real_table.reading(0.005, -math.pi / 2, i) for i in range(8)]
    assert left[0] == 1.0 and left[1] > 0.8 and max(left[3:7]) < 0.1
    assert right[4] == right[5] == 1.0 and max(right[0:3]) < 0.1


def _write_sample(path: Path, ns: int = 8, no: int = 6, nd: int = 3, seed: int = 0) -> np.ndarray:
    """A small valid .sample file with distinct values; returns them."""
    vals = np.round(np.random.default_rng(seed).uniform(0, 1, (nd, no, ns)), 6)
    lines = [f"{ns} {no} {nd} 5 2 "]
    for t in range(nd):
        lines.append(f"TURN {t}")
        lines += [" ".join(f"{v:.6f}" for v in vals[t, k]) + " " for k in range(no)]
    lines.append("END")
    path.write_text("\n".join(lines) + "\n")
    return vals


def test_small_file_loads_any_shape(tmp_path):
    f = tmp_path / "small.sample"
    vals = _write_sample(f, ns=3, no=4, nd=2)
    t = load_sample(f, expect_sensors=None)
    np.testing.assert_array_equal(t.values, vals)
    assert t.path == str(f) and t.first_distance == pytest.approx(0.005)


def test_blank_lines_are_skipped(tmp_path):
    """EvoRobot reads with fscanf, which skips white space, so blank lines are harmless."""
    f = tmp_path / "blank.sample"
    vals = _write_sample(f)
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:3] + [""] + lines[3:]) + "\n\n")
    np.testing.assert_array_equal(load_sample(f).values, vals)


# Lines of a valid file from _write_sample(no=6, nd=3): 1 header, 2 TURN 0, 3-8 values,
# 9 TURN 1, 10-15, 16 TURN 2, 17-22, 23 END.
def _edit(lines: list[str], lineno: int, text: str | None) -> list[str]:
    out = list(lines)
    if text is None:
        del out[lineno - 1 :]
    else:
        out[lineno - 1] = text
    return out


ROW = "0.1 0.2 0.3 0.4 0.5 0.6 0.7 "
MALFORMED = {
    "header too short": (1, "8 6 3 5", "header"),
    "header not integers": (1, "8 6 3 5.5 2", "header"),
    "header zero step": (1, "8 6 3 5 0", "header"),
    "wrong sensor count": (1, "7 6 3 5 2", "expected 8 sensors"),
    "wrong TURN": (9, "TURN 5", "TURN 1"),
    "TURN missing": (16, ROW + "0.8", "TURN 2"),
    "short line": (4, ROW, "expected 8 values"),
    "long line": (12, ROW + "0.8 0.9", "expected 8 values"),
    "non-numeric": (17, ROW + "abc", "number"),
    "above 1": (5, ROW + "1.5", "[0, 1]"),
    "below 0": (20, "-0.1 " + ROW, "[0, 1]"),
    "nan": (6, ROW + "nan", "[0, 1]"),
    "END wrong": (23, "FIN", "END"),
    "text after END": (24, "0.1", "nothing after"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_raises_with_file_and_line(tmp_path, case):
    lineno, text, what = MALFORMED[case]
    f = tmp_path / "bad.sample"
    _write_sample(f, ns=7 if case == "wrong sensor count" else 8)
    lines = f.read_text().splitlines()
    if lineno > len(lines):
        lines.append(text)
    else:
        lines = _edit(lines, lineno, text)
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(SampleFileError) as e:
        load_sample(f)
    msg = str(e.value)
    assert "bad.sample" in msg and f"line {lineno}:" in msg and what in msg, msg
    assert "\n" not in msg and e.value.line == lineno
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("keep", [0, 1, 5, 15, 22])
def test_truncated_file_raises_at_end(tmp_path, keep):
    """A file cut after `keep` lines fails at line keep + 1, saying what was expected."""
    f = tmp_path / "cut.sample"
    _write_sample(f)
    lines = f.read_text().splitlines()[:keep]
    f.write_text("".join(s + "\n" for s in lines))
    with pytest.raises(SampleFileError) as e:
        load_sample(f)
    msg = str(e.value)
    assert "cut.sample" in msg and f"line {keep + 1}:" in msg and "expected" in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(SampleFileError, match="nope.sample"):
        load_sample(tmp_path / "nope.sample")


def test_table_reading_at_bin_centres(tmp_path):
    """At the centre of every (distance, orientation) bin the raw entry comes back."""
    f = tmp_path / "t.sample"
    vals = _write_sample(f, no=12, nd=5)
    t = load_sample(f)
    for d in range(5):
        for k in range(12):
            beta = float(orientation_angle(k, 12))
            got = [table_reading(t.values, t.first_distance, t.distance_step, 0.005 + 0.002 * d,
                                 beta, i)
                   for i in range(8)]
            np.testing.assert_array_equal(got, vals[d, k])


def test_table_reading_real_bin_centres(real_table):
    t = real_table
    rng = np.random.default_rng(1)
    for d, k, i in zip(rng.integers(0, 20, 500), rng.integers(0, 180, 500),
                       rng.integers(0, 8, 500), strict=True):
        rim = t.first_distance + d * t.distance_step
        assert t.reading(rim, float(orientation_angle(k, 180)), int(i)) == t.values[d, k, i]


def test_table_reading_binning(tmp_path):
    """Nearest bin (EvoRobot's round), clamps below the first distance, 0 from first + n * step."""
    f = tmp_path / "t.sample"
    vals = _write_sample(f, no=12, nd=5)
    t = load_sample(f)
    r = t.reading
    bin_ = 2 * math.pi / 12
    assert r(0.005 + 0.00099, 0.0, 0) == vals[0, 0, 0]  # still row 0
    assert r(0.005 + 0.00101, 0.0, 0) == vals[1, 0, 0]  # row 1
    assert r(0.0, 0.0, 0) == r(-0.01, 0.0, 0) == vals[0, 0, 0]  # below the first distance
    assert r(0.005 + 4 * 0.002 + 0.0019, 0.0, 0) == vals[4, 0, 0]  # last row up to 15 mm
    assert r(t.max_range, 0.0, 0) == 0.0 and r(1.0, 0.0, 0) == 0.0
    assert r(0.005, -0.49 * bin_, 3) == vals[0, 0, 3]  # orientation: nearest bin
    assert r(0.005, -0.51 * bin_, 3) == vals[0, 1, 3]  # clockwise = increasing column
    assert r(0.005, +0.49 * bin_, 3) == vals[0, 0, 3]  # wraps: just counter-clockwise of 0
    assert r(0.005, +0.51 * bin_, 3) == vals[0, 11, 3]
    assert r(0.005, -2 * math.pi + 0.1 * bin_, 3) == vals[0, 0, 3]


def test_geometry_of_table(real_table):
    """Sensor distances are never below the rim distance; orientation 0 puts the wall ahead."""
    d, c, _ = real_table.geometry()
    rim = real_table.first_distance + real_table.distance_step * np.arange(20)
    assert d.shape == (20, 180, 8)
    assert np.all(d >= rim[:, None, None] - 1e-15)
    np.testing.assert_allclose(c[0, 0], np.cos(SENSOR_ANGLES))
