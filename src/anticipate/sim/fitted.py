"""The IR response's fitted parameters and the range rule they imply (docs/assumptions.md, "IR
response").

Numbers only, no numba: :mod:`anticipate.config` checks a config against them when it loads
(an arena too small for the curve's range), and :mod:`anticipate.sim.sensors` evaluates the
curve with them.  The fits and their error against the sampled tables are in
docs/sensors.md (scripts/fit_sensors.py, scripts/fit_cylinder.py).
"""

from __future__ import annotations

import numpy as np

#: Names of the entries of ``CURVE_PARAMS`` (all in metres).
CURVE_PARAM_NAMES: tuple[str, ...] = ("d_sat", "d_max", "decay", "k_angle")
#: Fitted by scripts/fit_sensors.py (least squares over all entries of khepera-wall.sample).
CURVE_PARAMS: np.ndarray = np.array(
    [
        0.0172803,  # d_sat (m): straight-on reading is 1.0 up to here
        0.0400472,  # d_max (m): straight-on reading is exactly 0 from here on
        0.0108239,  # decay (m): exponential decay length between the two
        0.0179326,  # k_angle (m): extra distance per unit of (1 - cos a)
    ],
    dtype=np.float64,
)

#: Radius of evorobotpy2's small cylinder, the object of ``khepera-scylinder.sample`` (m).
CYLINDER_RADIUS = 0.0125  # m
#: Fitted by scripts/fit_cylinder.py (least squares over the gap > 0 rows of
#: khepera-scylinder.sample, the geometry of ``cylinder_geometry``); the ``ir_curve`` of a
#: sensor and a cylinder: d is the gap from the sensor to the cylinder's surface, a the angle
#: between the sensor's axis and the direction to the cylinder's centre (docs/sensors.md).
CYLINDER_PARAMS: np.ndarray = np.array(
    [
        0.0037526,  # d_sat (m): straight-on reading is 1.0 up to here
        0.0202512,  # d_max (m): straight-on reading is exactly 0 from here on
        0.0073310,  # decay (m)
        0.0015014,  # k_angle (m)
    ],
    dtype=np.float64,
)


def far_walls_out_of_range(width: float, height: float, d_max: float) -> bool:
    """Whether the farther wall of each axis is beyond the curve's range from every sensor
    (``curve_sensor`` relies on it): half the shorter arena side >= ``d_max``.  Dark walls
    only look farther (distances are divided by a colour factor <= 1)."""
    return 0.5 * min(width, height) >= d_max
