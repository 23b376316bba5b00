"""Sensing: what the 8 IR sensors read at a pose in the arena (walls, noise, pair means).

The response curve of one sensor to one wall lives in :mod:`anticipate.sim.sensors` (the sensor
*models*); this module places the sensors on the robot and sums the walls.

Geometry (docs/assumptions.md): sensor i sits on the body rim at angle ``phi_i`` from the
heading and looks outward along that direction.  For each of the 4 walls the sensor's distance
to the wall line and the angle between its axis and the wall normal go into the single-wall
response of :mod:`anticipate.sim.sensors`; the 4 contributions are summed and clipped to 1, as
EvoRobot does, so in a corner both walls count.  Dark walls: distances are divided by the colour
factor ``rho`` (0.5: a dark wall is seen at half the range).  Noise: additive Gaussian, then
clipped to [0, 1].  The network sees the 4 pair means (left, front, right, back) of paper §4.1.

Everything here is scalar and libm-free (for the default curve model) so that the kernel's
loop over robots vectorises, and the Gymnasium environment calls the very same functions.
"""

from __future__ import annotations

import math

import numpy as np

from anticipate.sim._jit import helper, plain
from anticipate.sim._math import like
from anticipate.sim.rng import counter, normal_pair
from anticipate.sim.sensors import SENSOR_ANGLES, ir_curve, table_reading

SENSOR_COS = np.cos(SENSOR_ANGLES)
SENSOR_SIN = np.sin(SENSOR_ANGLES)

#: sensor models, as the kernel's integer flag
MODEL_CURVE = 0
MODEL_TABLE = 1
MODELS = {"curve": MODEL_CURVE, "table": MODEL_TABLE}


@helper
def curve_sensor(i, x, y, c, s, inv_rho, width, height, radius, p):
    """Reading of sensor i (before noise) with the parametric curve model.

    Of the two walls across each axis only the nearer one can be in range: the other is at
    least half the arena side away, and ``far_walls_out_of_range`` (checked by the config and
    by ``KernelParams``) makes that beyond the curve's ``d_max``, where its reading is exactly
    0.  So each axis evaluates one curve, not two, and the sum equals the sum over all 4
    walls (adding an exact 0 changes no bit; compiled into the kernel, where multiply-adds may
    fuse, the last bit of a reading can still differ from the 4-wall code's).
    """
    ci, si = like(x, SENSOR_COS[i]), like(x, SENSOR_SIN[i])
    dx = c * ci - s * si
    dy = s * ci + c * si
    px = x + radius * dx
    py = y + radius * dy
    # wall x = 0 sees the axis (-dx, -dy), wall x = W sees (dx, dy)
    near0 = px <= width - px
    vx = ir_curve((px if near0 else width - px) * inv_rho,
                  -dx if near0 else dx, -dy if near0 else dy, p)
    # wall y = 0 sees (-dy, dx), wall y = H sees (dy, -dx)
    near0 = py <= height - py
    vy = ir_curve((py if near0 else height - py) * inv_rho,
                  -dy if near0 else dy, dx if near0 else -dx, p)
    return min(vx + vy, like(x, 1.0))


@helper
def object_sensor(i, x, y, c, s, ox, oy, radius, object_radius, q):
    """Reading of sensor i (before noise) caused by a cylinder of ``object_radius`` centred
    at ``(ox, oy)``: the curve ``ir_curve`` with the cylinder's parameters ``q``
    (``sensors.CYLINDER_PARAMS``) at the gap d from the sensor's rim point to the cylinder's
    surface, and the angle a between the sensor's axis and the direction to its centre (the
    geometry it was fitted on, ``sensors.cylinder_geometry``).  No colour factor: the cylinder
    is always seen at its sampled range.  SIMD-safe: + - * / and one sqrt."""
    ci, si = like(x, SENSOR_COS[i]), like(x, SENSOR_SIN[i])
    dx = c * ci - s * si
    dy = s * ci + c * si
    vx = ox - (x + radius * dx)
    vy = oy - (y + radius * dy)
    dist = math.sqrt(vx * vx + vy * vy)
    return ir_curve(dist - object_radius, (vx * dx + vy * dy) / dist, dx * like(x, 0.0), q)


@plain
def object_table_sensor(i, x, y, th, ox, oy, radius, object_radius, values, first, step):
    """Reading of sensor i (before noise) caused by a cylinder, from its sampled EvoRobot
    table (not vectorised): row ``round((centre distance - R - r + first) / step)`` (the
    gap's row, clipped at 0; none past the last row), column of the direction of the
    cylinder's centre in the robot frame, read clockwise as the wall's (``sensors``)."""
    gap = math.sqrt((ox - x) ** 2 + (oy - y) ** 2) - radius - object_radius
    row_ = int(round((gap + first) / step))
    if row_ >= values.shape[0]:
        return 0.0
    n_orient = values.shape[1]
    beta = wrap(math.atan2(oy - y, ox - x) - th)
    col = int(round(-beta / (2.0 * math.pi) * n_orient)) % n_orient
    return values[max(row_, 0), col, i]


@plain
def table_sensor(i, x, y, th, inv_rho, width, height, radius, values, first, step):
    """Reading of sensor i (before noise) from a sampled EvoRobot table (not vectorised)."""
    v = (table_reading(values, first, step, (x - radius) * inv_rho, wrap(math.pi - th), i)
         + table_reading(values, first, step, (width - x - radius) * inv_rho, wrap(-th), i)
         + table_reading(values, first, step, (y - radius) * inv_rho, wrap(-0.5 * math.pi - th), i)
         + table_reading(values, first, step, (height - y - radius) * inv_rho,
                         wrap(0.5 * math.pi - th), i))
    return min(v, 1.0)


@helper
def wrap(a):
    """Angle into (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@helper
def add_noise(v, z, sigma):
    """Additive Gaussian noise ``sigma * z``, then clipped to [0, 1]."""
    return min(max(v + sigma * z, like(v, 0.0)), like(v, 1.0))


@helper
def noise_normals(key, epoch, step, table):
    """The 8 standard normals of one robot at one step (streams 0..3 of the counter)."""
    z0, z1 = normal_pair(key, counter(epoch, step, 0), table)
    z2, z3 = normal_pair(key, counter(epoch, step, 1), table)
    z4, z5 = normal_pair(key, counter(epoch, step, 2), table)
    z6, z7 = normal_pair(key, counter(epoch, step, 3), table)
    return z0, z1, z2, z3, z4, z5, z6, z7


@helper
def pair_means(r0, r1, r2, r3, r4, r5, r6, r7):
    """The 4 network inputs: left (0,1), front (2,3), right (4,5), back (6,7)."""
    h = like(r0, 0.5)
    return h * (r0 + r1), h * (r2 + r3), h * (r4 + r5), h * (r6 + r7)
