"""Sensor models: one Khepera IR sensor's response to a wall, a fitted curve or the sampled table.

Where the sensors sit and how walls add up is :mod:`anticipate.sim.sensing`.

Spec sheet (docs/assumptions.md, rows "IR sensors", "network inputs", "IR response", "dark
walls"; the researcher's version with the figures and the command that measured them is
docs/sensors.md).

Layout
    8 sensors on the body rim (radius ``ROBOT_RADIUS`` = 0.0275 m) at +90, +45, +10, -10, -45,
    -90, -165, +165 degrees, counter-clockwise from the heading (Khepera I order: 0 = left,
    2/3 = front, 5 = right, 6/7 = back).  The network sees 4 pair means, ``PAIRS``:
    (0, 1) left, (2, 3) front, (4, 5) right, (6, 7) back (paper §3: "4 inputs (pairs of
    infra-red sensors)").

Geometry of one sensor and one straight wall
    ``d``   perpendicular distance (m) from the sensor's rim point to the wall line;
    ``a``   angle from the wall normal (the direction from the sensor towards the wall) to the
            sensor's axis, counter-clockwise positive; a = 0 means the sensor looks straight at
            the wall.  For a robot whose centre is at distance D from the wall, with the wall in
            direction beta (robot frame, counter-clockwise from the heading), sensor i at rim
            angle phi_i has ``a_i = phi_i - beta`` and ``d_i = D - R cos(a_i) >= D - R >= 0``.

Model 1, the parametric curve (default, ``ir_curve``)
    A nearest-point model with an angular attenuation expressed as extra distance::

        d_eff = d + k_angle * (1 - cos a)
        v     = (exp((d_max - d_eff) / decay) - 1) / (exp((d_max - d_sat) / decay) - 1)
        reading = clip(v, 0, 1)        and 0 when cos a <= 0 (wall behind the sensor)

    Straight on (a = 0) the reading is exactly 1 for d <= d_sat, falls exponentially and is
    exactly 0 for d >= d_max; an oblique sensor reads like a straight one ``k_angle (1 - cos a)``
    farther away.  Fitted by least squares over all 20 x 180 x 8 = 28,800 entries of the real
    table (``scripts/fit_sensors.py``):

        d_sat = 17.28 mm, d_max = 40.05 mm, decay = 10.82 mm, k_angle = 17.93 mm

    Error against the table: RMSE 0.1034, max |error| 1.00 (sensor 0 reads 0 at 5 mm and
    a = -42 degrees, wall to its rear, where the sensors read 0.85 on average).  A naive
    one-ray-per-sensor model (the same profile at the ray length d / cos a, its 3 parameters
    fitted the same way) reaches RMSE 0.1077; on the table's side lobes close to the body (rim
    distance <= 15 mm, 40-75 degrees off axis) it reads 0.080 too low on average (the curve:
    -0.005), RMSE 0.297 against the curve's 0.280.  No curve shared by all 8 sensors can do much
    better: the spread between sensors seen at the same (d, |a|) alone gives RMSE 0.0967.

    ``sin_a`` is accepted but unused: the lobe is symmetric.  A lobe tilt a0 shared by all
    sensors (cos a -> cos(a - a0)) would lower the RMSE only to 0.1015 (a0 = +6.6 degrees),
    and the tilts fitted per sensor scatter from -23 to +34 degrees: unit-to-unit variation,
    not a property of the sensor type.  ``sin_a`` stays in the signature so an asymmetric lobe
    needs no change in the kernel.

Model 2, the sampled table (``load_sample`` + ``table_reading``)
    The real Khepera readings against a white wall from evorobotpy2 (``khepera-wall.sample``,
    GPL-3.0, never copied into this repository).  Its meaning, read from evorobotpy2's
    ``lib/robot-env.cpp`` (``updateInfraredSensor``, ``load_obstacle``) and
    ``lib/utilities.cpp`` (``angv``, ``mangrelr``) and checked against the data:

    * distance row t is the distance from the robot's *rim* to the wall,
      ``first_distance + t * distance_step`` (5, 7, ..., 43 mm): EvoRobot computes
      ``idist = round((dist - radius - first) / step)`` from the centre distance ``dist``,
      clipped to [0, n_distances - 1], so below the first distance the first row is used;
      a wall contributes only while ``dist < first + radius + n_distances * step``, i.e. a
      rim distance below 45 mm, else nothing (0);
    * orientation column k is the direction of the nearest wall point in 360 / n_orientations
      = 2 degree bins, ``k = round(angle / 2pi * 180)``, 180 wrapped to 0 (bins centred on
      k * 2 degrees);
    * in our frame (sensor 0 at +90 degrees, counter-clockwise) the orientation turns
      *clockwise*: column k means beta = -k * 2 degrees.  Evidence: at column 45 the right
      sensors 4, 5 are saturated, at column 135 the left ones 0, 1, and the curve fitted
      with the counter-clockwise reading has RMSE 0.276 against 0.103
      (``scripts/fit_sensors.py --checks``).
      EvoRobot itself bins the counter-clockwise angle (``mangrelr(angv(...), dir)``, ``dir``
      growing when the left wheel is slower), so inside EvoRobot the table's sensor order is
      the mirror image of the Khepera order used here; harmless for EvoRobot's own runs, but
      it is why ``table_reading`` bins -beta.

Corners (both models)
    Every wall contributes on its own; the caller sums the contributions of all walls per
    sensor and clips the sum to [0, 1], as EvoRobot does (``act[s] += *o`` over objects, then
    ``if (act[s] > 1.0) act[s] = 1.0``).  For a robot inside a rectangular arena the nearest
    point of each wall segment is the foot of the perpendicular, so lines and segments agree.

Dark walls (docs/assumptions.md, "dark walls")
    Dark walls are seen at half the range: the caller divides the distance by the colour
    factor rho (1 white, 0.5 dark) before calling either model, as ``robot_wall_curve`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anticipate import files
from anticipate.sim._jit import helper, plain
from anticipate.sim._math import exp_bounded, like
from anticipate.sim.fitted import (  # noqa: F401 (the sensor model's parameters, read here)
    CURVE_PARAM_NAMES,
    CURVE_PARAMS,
    CYLINDER_PARAMS,
    CYLINDER_RADIUS,
)

#: Sensor angles on the rim, degrees counter-clockwise from the heading (Khepera I order).
SENSOR_ANGLES_DEG: tuple[float, ...] = (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -165.0, 165.0)
#: The same in radians.
SENSOR_ANGLES: np.ndarray = np.radians(np.array(SENSOR_ANGLES_DEG, dtype=np.float64))
#: Sensor pairs averaged into the 4 network inputs: left, front, right, back.
PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (2, 3), (4, 5), (6, 7))
N_SENSORS = 8
N_INPUTS = 4
#: Radius of the body rim on which the sensors sit (m); the Khepera I radius of docs/assumptions.md.
ROBOT_RADIUS = 0.0275  # m

_SENSOR_ANGLES = SENSOR_ANGLES  # module global, frozen into the compiled code


@helper
def ir_curve(d: float, cos_a: float, sin_a: float, p: np.ndarray) -> float:
    """Reading in [0, 1] of one sensor caused by one straight wall (the parametric curve).

    ``d``: perpendicular distance (m) from the sensor to the wall line, already divided by the
    wall's colour factor; ``cos_a``/``sin_a``: the incidence angle a (module docstring);
    ``p``: ``CURVE_PARAMS``-like array, or inside a SIMD loop the tuple ``curve_param_tuple(p)``
    built before the loop (LLVM cannot hoist loads from an array past the loop's stores: with
    an array ``p`` the loop stays scalar, with the tuple it is SIMD; tests/test_sensors.py
    guards the latter).  Only + - * /, min/max, selects and the vectorisable ``_math.exp``:
    a libm call would make the whole loop over robots scalar.  ``sin_a`` is unused (symmetric
    lobe).  The cut at cos a <= 0 only guards impossible inputs: on a disc inside the arena
    d >= R (1 - cos a), so with the fitted parameters the reading is already 0 from
    a = 83.2 degrees on.
    """
    d_sat = p[0]
    d_max = p[1]
    # loop-invariant terms: the compiler hoists them, the loop only multiplies
    one, zero = like(d, 1.0), like(d, 0.0)
    inv_decay = one / p[2]
    x_sat = (d_max - d_sat) * inv_decay
    inv_span = one / (exp_bounded(x_sat) - one)
    d_eff = d + p[3] * (one - cos_a)
    # v rises from 0 at x = 0 (d_eff = d_max) to 1 at x = x_sat (d_eff = d_sat) and is clipped
    # outside, so clamping x first is exact and keeps exp on a short range (x_sat <= 8 is
    # checked by the config: d_max - d_sat <= 8 decay lengths)
    x = min(max((d_max - d_eff) * inv_decay, zero), x_sat)
    v = one if x >= x_sat else min((exp_bounded(x) - one) * inv_span, one)
    return v if cos_a > zero else zero


@helper
def curve_param_tuple(p: np.ndarray) -> tuple[float, float, float, float]:
    """``p`` as a tuple of scalars: pass this to ``ir_curve`` inside a loop to keep it SIMD."""
    return (p[0], p[1], p[2], p[3])


@plain
def ir_curve_many(d: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``ir_curve`` over flat arrays (fit, tests, plots): the same compiled code as the kernel."""
    out = np.empty(d.size, dtype=np.float64)
    pt = curve_param_tuple(p)
    for j in range(d.size):
        out[j] = ir_curve(d[j], cos_a[j], sin_a[j], pt)
    return out


@plain
def robot_wall_curve(D: float, beta: float, p: np.ndarray, rho: float, out: np.ndarray) -> None:
    """Fill ``out[8]`` with the curve readings for one wall at centre distance ``D`` (m).

    ``beta``: direction of the wall (its normal from the robot) in the robot frame, radians
    counter-clockwise from the heading; ``rho``: colour factor (1 white, 0.5 dark).  Not
    vectorised (uses libm); for tests, the fit and reports.
    """
    for i in range(8):
        a = _SENSOR_ANGLES[i] - beta
        c = math.cos(a)
        d = D - ROBOT_RADIUS * c
        out[i] = min(max(ir_curve(d / rho, c, math.sin(a), p), 0.0), 1.0)


def cylinder_gap_rows(n_distances: int, first: float, step: float) -> np.ndarray:
    """The gap (m) between robot and cylinder bodies that each distance row of a cylinder
    table stands for: EvoRobot computes the row ``round((centre distance - R - r + first) /
    step)`` (``lib/robot-env.cpp``, ``SAMPLEDSCYLINDER``), so row k is a gap of
    ``k * step - first`` (-5, -3, -1, 1, ... mm; rows with a gap <= 0 are contact)."""
    return step * np.arange(n_distances) - first


def cylinder_geometry(table: SampleTable, object_radius: float = CYLINDER_RADIUS,
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(d, cos_a)`` of every entry of a cylinder table, shaped like its values: the robot at
    the origin heading +x, the cylinder's centre at ``R + r + gap`` in direction beta (column
    k: ``orientation_angle``, clockwise as for the wall: the right sensors saturate at column
    45), ``d`` the distance from sensor i's rim point to the cylinder's surface and ``a`` the
    angle between its axis and the direction to the centre (what ``sensing.object_sensor``
    computes in the kernel)."""
    gap = cylinder_gap_rows(table.n_distances, table.first_distance, table.distance_step)
    beta = orientation_angle(np.arange(table.n_orientations), table.n_orientations)
    D = ROBOT_RADIUS + object_radius + gap
    cx = D[:, None, None] * np.cos(beta)[None, :, None]
    cy = D[:, None, None] * np.sin(beta)[None, :, None]
    ux, uy = np.cos(SENSOR_ANGLES)[None, None, :], np.sin(SENSOR_ANGLES)[None, None, :]
    vx, vy = cx - ROBOT_RADIUS * ux, cy - ROBOT_RADIUS * uy
    dist = np.hypot(vx, vy)
    d = dist - object_radius
    cos_a = (vx * ux + vy * uy) / dist
    return (np.broadcast_to(d, table.values.shape).copy(),
            np.broadcast_to(cos_a, table.values.shape).copy())


def orientation_angle(k: int | np.ndarray, n_orientations: int) -> float | np.ndarray:
    """Wall direction beta (rad, robot frame, counter-clockwise) of table column ``k``.

    The table's orientation turns clockwise in our frame (module docstring), hence the sign.
    """
    beta = -2.0 * np.pi * np.asarray(k, dtype=np.float64) / n_orientations
    return float(beta) if beta.ndim == 0 else beta


class SampleFileError(ValueError):
    """A malformed ``.sample`` file; the message is one line: file, line number, what was
    expected."""

    def __init__(self, path: str | Path, line: int, message: str) -> None:
        self.path = str(path)
        self.line = line
        super().__init__(f"{path}: line {line}: {message}")


@dataclass(frozen=True)
class SampleTable:
    """An EvoRobot sampled sensor table (``.sample`` file), distances in metres.

    ``values[t, k, s]``: reading of sensor s with the object at rim distance
    ``first_distance + t * distance_step`` and in orientation column k (``orientation_angle``).
    """

    n_sensors: int
    n_orientations: int
    n_distances: int
    first_distance: float  # m
    distance_step: float  # m
    values: np.ndarray  # float64, shape (n_distances, n_orientations, n_sensors), read-only
    path: str

    @property
    def max_range(self) -> float:
        """Rim distance (m) from which a wall contributes nothing (EvoRobot's range test)."""
        return self.first_distance + self.n_distances * self.distance_step

    def geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d, cos_a, sin_a)`` of every entry, each of the shape of ``values`` (8 sensors).

        The sensor's distance to the wall and its incidence for the table's robot pose: the
        geometry the curve is fitted on.
        """
        if self.n_sensors != N_SENSORS:
            raise ValueError(f"{self.path}: geometry needs {N_SENSORS} sensors, "
                             f"has {self.n_sensors}")
        rim = self.first_distance + self.distance_step * np.arange(self.n_distances)
        beta = orientation_angle(np.arange(self.n_orientations), self.n_orientations)
        a = SENSOR_ANGLES[None, None, :] - beta[None, :, None]
        cos_a = np.broadcast_to(np.cos(a), self.values.shape)
        sin_a = np.broadcast_to(np.sin(a), self.values.shape)
        d = (ROBOT_RADIUS + rim)[:, None, None] - ROBOT_RADIUS * cos_a
        return d, cos_a.copy(), sin_a.copy()

    def reading(self, rim_dist: float, beta: float, i: int) -> float:
        """``table_reading`` on this table."""
        return float(
            table_reading(self.values, self.first_distance, self.distance_step, rim_dist, beta, i)
        )


def load_sample(path: str | Path, expect_sensors: int | None = 8) -> SampleTable:
    """Load an EvoRobot ``.sample`` file, checking every line.

    Format (evorobotpy2 ``load_obstacle``): a header of 5 integers ``n_sensors n_orientations
    n_distances first_distance_mm distance_step_mm``; per distance t a line ``TURN t`` and
    n_orientations lines of n_sensors values in [0, 1]; then ``END``.  Blank lines are skipped
    (EvoRobot reads with ``fscanf``, which skips white space).  ``expect_sensors``: required
    number of sensors, or None to accept any.  Raises ``SampleFileError`` on any deviation.
    """
    path = Path(path)
    try:
        data = files.read_input(path, "sensor table")
    except files.InputFileError as e:
        raise SampleFileError(path, 0, f"cannot read the file ({e.reason})") from None
    except OSError as e:
        raise SampleFileError(path, 0, f"cannot read the file ({e.strerror or e})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SampleFileError(path, data.count(b"\n", 0, e.start) + 1,
                              f"byte {data[e.start:e.end].hex(' ')} is not text: not a .sample "
                              "file") from None
    n_lines = len(text.splitlines())
    it = iter([(n, s.split()) for n, s in enumerate(text.splitlines(), start=1) if s.strip()])

    def shown(tok: list[str]) -> str:
        return repr(" ".join(tok)[:60])

    def next_line(expected: str) -> tuple[int, list[str]]:
        try:
            return next(it)
        except StopIteration:
            raise SampleFileError(path, n_lines + 1,
                                  f"file ends early, expected {expected}") from None

    n, tok = next_line("a header of 5 integers")
    header = ("expected a header of 5 integers "
              "'n_sensors n_orientations n_distances first_mm step_mm'")
    try:
        ns, no, nd, first, step = (int(x) for x in tok)
    except ValueError:  # wrong count or not integers
        raise SampleFileError(path, n, f"{header}, got {shown(tok)}") from None
    if min(ns, no, nd, step) <= 0 or first < 0:
        raise SampleFileError(path, n, f"{header} (counts, step > 0; first >= 0), got {shown(tok)}")
    if expect_sensors is not None and ns != expect_sensors:
        raise SampleFileError(path, n, f"expected {expect_sensors} sensors in the header, got {ns}")

    values = np.empty((nd, no, ns), dtype=np.float64)
    for t in range(nd):
        n, tok = next_line(f"'TURN {t}'")
        if tok != ["TURN", str(t)]:
            raise SampleFileError(path, n, f"expected 'TURN {t}', got {shown(tok)}")
        for k in range(no):
            n, tok = next_line(f"orientation {k} of TURN {t} ({ns} values)")
            if len(tok) != ns:
                raise SampleFileError(path, n, f"expected {ns} values, got {len(tok)}")
            for s, x in enumerate(tok):
                try:
                    v = float(x)
                except ValueError:
                    raise SampleFileError(path, n, f"expected a number, got {x[:30]!r}") from None
                if not 0.0 <= v <= 1.0:  # also rejects nan
                    raise SampleFileError(path, n, f"expected a value in [0, 1], got {x[:30]!r}")
                values[t, k, s] = v
    n, tok = next_line("'END'")
    if tok != ["END"]:
        raise SampleFileError(path, n, f"expected 'END' after {nd} TURN blocks, got {shown(tok)}")
    extra = next(it, None)
    if extra is not None:
        raise SampleFileError(path, extra[0],
                              f"expected nothing after 'END', got {shown(extra[1])}")
    values.setflags(write=False)
    return SampleTable(ns, no, nd, first * 1e-3, step * 1e-3, values, str(path))


@plain
def table_reading(
    values: np.ndarray,
    first_distance: float,
    distance_step: float,
    rim_dist: float,
    beta: float,
    i: int,
) -> float:
    """Table value of sensor ``i`` for one wall, with EvoRobot's binning.

    ``rim_dist``: distance (m) from the robot's rim to the wall, already divided by the colour
    factor; ``beta``: direction of the wall in the robot frame (rad, counter-clockwise).
    Distance: nearest row (``round``), rows below the first clamp to the first, rows past the
    last clamp to the last while ``rim_dist < first + n * step``, and 0 from there on.
    Orientation: nearest 360/n degree bin of the clockwise angle, n wrapped to 0.
    """
    nd = values.shape[0]
    no = values.shape[1]
    if not rim_dist < first_distance + nd * distance_step:
        return 0.0
    # C round() for x >= -0.5
    t = int(math.floor((rim_dist - first_distance) / distance_step + 0.5))
    t = min(max(t, 0), nd - 1)
    theta = (-beta) % (2.0 * math.pi)  # clockwise angle in [0, 2pi)
    k = int(math.floor(theta / (2.0 * math.pi) * no + 0.5))
    if k >= no:
        k = 0
    return values[t, k, i]
