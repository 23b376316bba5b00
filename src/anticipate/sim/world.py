"""The Khepera world of the paper (§2.1) as small pure functions on scalars.

Spec sheet (docs/assumptions.md; every value is a field of :class:`anticipate.config.WorldConfig`):

=====================  =========================  ===========================================
what                   default                    meaning
=====================  =========================  ===========================================
arena                  0.60 m x 0.20 m            rectangle, walls at x=0, x=W, y=0, y=H
robot                  disc, radius 0.0275 m      Khepera I body
wheel base             0.053 m                    distance between the wheels
time step              0.1 s                      one control step
wheel speed            (2 o - 1) * 0.08 m/s       motor output o in [0, 1]; o0 left, o1 right
kinematics             exact differential drive   arc of radius v / omega; straight line when
                                                  both wheels turn at the same speed
crash                  disc touches a wall        tested after the move; ends the epoch
target                 disc of radius 0.02 m      reached when the robot *centre* is strictly
                                                  inside it; invisible to the sensors
=====================  =========================  ===========================================

Pose: centre (x, y) in metres, heading ``th`` in radians counter-clockwise from the +x axis,
and its cosine and sine ``(c, s)`` carried along so the kernel never calls libm in its
vectorised loop.  These functions are called both by the compiled lifetime kernel (inside a
SIMD loop over robots) and by the Gymnasium environment (one robot), so there is one physics.
"""

from __future__ import annotations

import math

from anticipate.sim._jit import helper
from anticipate.sim._math import cos_small, like, sin_small, sinc_small


@helper
def wheel_speeds(o_left: float, o_right: float, max_speed: float) -> tuple[float, float]:
    """Motor outputs in [0, 1] -> wheel speeds (m/s): ``(2 o - 1) * max_speed``."""
    two, one = like(o_left, 2.0), like(o_left, 1.0)
    return (two * o_left - one) * max_speed, (two * o_right - one) * max_speed


@helper
def sincos(a: float) -> tuple[float, float]:
    """(sin a, cos a) for |a| <= 3.2 rad: Taylor on a/8, then three double-angle steps."""
    q = a * like(a, 0.125)
    s = sin_small(q)
    c = cos_small(q)
    for _ in range(3):
        s, c = like(a, 2.0) * s * c, c * c - s * s
    return s, c


@helper
def sinc(a: float) -> float:
    """sin(a)/a for |a| <= 3.2, exactly 1 at a = 0: sinc(8q) = sinc(q) cos(q) cos(2q) cos(4q)."""
    q = a * like(a, 0.125)
    s = sin_small(q)
    c = cos_small(q)
    r = sinc_small(q)
    for _ in range(3):
        r *= c
        s, c = like(a, 2.0) * s * c, c * c - s * s
    return r


@helper
def wrap_angle(a: float) -> float:
    """Wrap an angle into (-pi, pi] (one correction suffices: a step turns by < pi)."""
    pi = like(a, math.pi)
    if a > pi:
        a -= like(a, 2.0 * math.pi)
    elif a <= -pi:
        a += like(a, 2.0 * math.pi)
    return a


@helper
def move(
    x: float, y: float, th: float, c: float, s: float,
    v_left: float, v_right: float, dt: float, wheel_base: float,
) -> tuple[float, float, float, float, float]:
    """Exact differential-drive motion over one time step.

    The robot turns by ``d = (v_right - v_left) / wheel_base * dt`` along an arc; its centre
    moves along the chord of that arc, of length ``v dt sinc(d/2)``, in the direction
    ``th + d/2``.  At equal wheel speeds ``d = 0``, ``sinc(0) = 1`` exactly and this is the
    straight line ``x + v dt cos th``.  Requires |d| <= 3.2 rad (checked by the config).
    Returns the new ``(x, y, th, cos th, sin th)``.
    """
    v = like(x, 0.5) * (v_left + v_right)
    d = (v_right - v_left) / wheel_base * dt
    h = like(x, 0.5) * d
    sh, ch = sincos(h)
    chord = v * dt * sinc(h)
    # direction of the chord: heading rotated by h
    cm = c * ch - s * sh
    sm = s * ch + c * sh
    x = x + chord * cm
    y = y + chord * sm
    # new heading: rotated by h once more
    cn = cm * ch - sm * sh
    sn = sm * ch + cm * sh
    # keep (c, s) on the unit circle over thousands of steps
    inv = like(x, 1.0) / math.sqrt(cn * cn + sn * sn)
    return x, y, wrap_angle(th + d), cn * inv, sn * inv


@helper
def touches_wall(x: float, y: float, radius: float, width: float, height: float) -> bool:
    """True when the robot disc touches or crosses a wall (a crash)."""
    return ((x - radius <= 0.0) | (x + radius >= width)
            | (y - radius <= 0.0) | (y + radius >= height))


@helper
def in_target(x: float, y: float, tx: float, ty: float, target_radius: float) -> bool:
    """True when the robot centre is strictly inside the target disc."""
    dx = x - tx
    dy = y - ty
    return dx * dx + dy * dy < target_radius * target_radius


#: redraws of an epoch's start when the robot begins inside the target (or the tracked
#: object); docs/assumptions.md, 'starts'. The kernel's tasks and the Gymnasium env read this one
#: value.
MAX_START_ATTEMPTS = 1000


@helper
def start_pose(
    u_x: float, u_y: float, u_th: float, width: float, height: float, radius: float, margin: float,
) -> tuple[float, float, float]:
    """Robot start from three uniforms in [0, 1): centre with the disc >= margin inside the
    walls, heading uniform in [-pi, pi)."""
    lo = radius + margin
    x = lo + u_x * (width - 2.0 * lo)
    y = lo + u_y * (height - 2.0 * lo)
    th = -math.pi + u_th * 2.0 * math.pi
    return x, y, th


@helper
def target_position(
    u_x: float, u_y: float, width: float, height: float, target_radius: float,
) -> tuple[float, float]:
    """Target centre from two uniforms in [0, 1), with the whole target disc inside the arena."""
    return (target_radius + u_x * (width - 2.0 * target_radius),
            target_radius + u_y * (height - 2.0 * target_radius))
