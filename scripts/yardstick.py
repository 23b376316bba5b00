#!/usr/bin/env python3
"""The project's yardstick: a fixed plain-numpy workload that every timing is reported beside.

    python scripts/yardstick.py [--robots 2000] [--steps 200] [--repeats 5]

Shared machines drift by tens of percent from one hour to the next, and two machines differ
by more; a kernel's rate divided by this yardstick's rate, both measured in the same run on
the same machine, travels much better than either figure alone.  The workload looks like the
kernel's but is written the plain way, batched over robots with numpy (float32, robot axis
last), and it is never optimised: changing it would change every ratio.  Per robot and step:

1. eight IR rays against the four walls of the 60 x 20 cm arena (nearest hit, linear
   activation over 5 cm), the eight readings averaged in four pairs;
2. a 4-5-2 tanh controller gives the two wheel speeds;
3. a 6-5-4 tanh model predicts the next step's four pair means from these and the speeds;
   its squared error on the previous prediction is back-propagated through both layers and
   the model's weights take one gradient step (learning rate 0.05);
4. differential-drive kinematics for 0.1 s, and a robot outside the walls is put back at the
   arena's centre (a crash, counted).

The random start and weights come from one seeded generator, so the work done is the same at
every run.  It prints one JSON line, ``{"yardstick_robot_steps_per_s": MEDIAN, ...}``, the
median over the repeats of robots x steps / seconds (the first repeat, numpy's warm-up, not
counted).  ``scripts/bench.py`` and the other bench scripts run it before and after their
measurements.  Its ratio to the yardstick the earlier timings of these pages were measured
against is in docs/speed.md, so that an old ratio can be converted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from _machine import cpu_model  # scripts/_machine.py, beside this script

WIDTH, HEIGHT = 0.60, 0.20  # arena (m)
RADIUS = 0.0275             # robot body radius (m)
IR_RANGE = 0.05             # IR range beyond the body (m)
V_MAX = 0.10                # wheel speed at |output| = 1 (m/s)
AXLE = 0.053                # wheel separation (m)
DT = 0.1                    # seconds a step
LEARNING_RATE = 0.05
RAY_DEG = (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -170.0, 170.0)  # sensor directions (deg)


def _layer(rng: np.random.Generator, n_out: int, n_in: int, n: int) -> tuple:
    """One layer's weights (n_out, n_in, robots) and biases (n_out, robots), N(0, 0.5)."""
    return (rng.normal(0, 0.5, (n_out, n_in, n)).astype(np.float32),
            rng.normal(0, 0.5, (n_out, n)).astype(np.float32))


def run(robots: int, steps: int, seed: int = 0) -> int:
    """``steps`` steps of ``robots`` robots; returns the number of crashes (a checksum)."""
    f32 = np.float32
    rng = np.random.default_rng(seed)
    x = rng.uniform(RADIUS + 0.01, WIDTH - RADIUS - 0.01, robots).astype(f32)
    y = rng.uniform(RADIUS + 0.01, HEIGHT - RADIUS - 0.01, robots).astype(f32)
    heading = rng.uniform(-np.pi, np.pi, robots).astype(f32)
    c_w1, c_b1 = _layer(rng, 5, 4, robots)
    c_w2, c_b2 = _layer(rng, 2, 5, robots)
    m_w1, m_b1 = _layer(rng, 5, 6, robots)
    m_w2, m_b2 = _layer(rng, 4, 5, robots)
    rays = np.deg2rad(np.array(RAY_DEG))[:, None]
    cos_ray, sin_ray = np.cos(rays).astype(f32), np.sin(rays).astype(f32)
    far = f32(1e9)
    prediction = None
    crashes = 0
    for _ in range(steps):
        # 1. sensing: the distance along each ray to the nearest wall
        c, s = np.cos(heading), np.sin(heading)
        dx = c * cos_ray - s * sin_ray  # (8, robots)
        dy = s * cos_ray + c * sin_ray
        with np.errstate(divide="ignore", invalid="ignore"):
            hit_x = np.where(dx > 0, (WIDTH - x) / dx, np.where(dx < 0, -x / dx, far))
            hit_y = np.where(dy > 0, (HEIGHT - y) / dy, np.where(dy < 0, -y / dy, far))
        distance = np.minimum(hit_x, hit_y) - RADIUS
        ir = np.clip(1 - distance / IR_RANGE, 0, 1).astype(f32)
        pairs = 0.5 * (ir[0::2] + ir[1::2])  # (4, robots)
        # 2. the controller
        hidden = np.tanh(np.einsum("ijn,jn->in", c_w1, pairs) + c_b1)
        speeds = np.tanh(np.einsum("ijn,jn->in", c_w2, hidden) + c_b2)  # (2, robots)
        # 3. the model: learn from the previous prediction's error, then predict the next step
        if prediction is not None:
            m_in, m_hidden, m_out = prediction
            error = m_out - pairs  # d(0.5 e^2)/d out
            g_out = error * (1 - m_out * m_out)
            g_hidden = np.einsum("ijn,in->jn", m_w2, g_out) * (1 - m_hidden * m_hidden)
            m_w2 -= LEARNING_RATE * g_out[:, None, :] * m_hidden[None, :, :]
            m_b2 -= LEARNING_RATE * g_out
            m_w1 -= LEARNING_RATE * g_hidden[:, None, :] * m_in[None, :, :]
            m_b1 -= LEARNING_RATE * g_hidden
        m_in = np.concatenate([pairs, speeds])
        m_hidden = np.tanh(np.einsum("ijn,jn->in", m_w1, m_in) + m_b1)
        m_out = np.tanh(np.einsum("ijn,jn->in", m_w2, m_hidden) + m_b2)
        prediction = (m_in, m_hidden, m_out)
        # 4. kinematics and the wall test
        v_left, v_right = V_MAX * speeds[0], V_MAX * speeds[1]
        v, omega = 0.5 * (v_left + v_right), (v_right - v_left) / AXLE
        heading = (heading + omega * DT).astype(f32)
        x = (x + v * np.cos(heading) * DT).astype(f32)
        y = (y + v * np.sin(heading) * DT).astype(f32)
        out = (x < RADIUS) | (x > WIDTH - RADIUS) | (y < RADIUS) | (y > HEIGHT - RADIUS)
        crashes += int(out.sum())
        x[out], y[out] = f32(WIDTH / 2), f32(HEIGHT / 2)
    return crashes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats after one warm-up")
    a = ap.parse_args()
    rates, crashes = [], 0
    for i in range(a.repeats + 1):
        t0 = time.perf_counter()
        crashes = run(a.robots, a.steps)
        seconds = time.perf_counter() - t0
        if i:
            rates.append(a.robots * a.steps / seconds)
    print(json.dumps({"yardstick_robot_steps_per_s": round(statistics.median(rates)),
                      "runs": [round(r) for r in rates], "robots": a.robots, "steps": a.steps,
                      "crashes": crashes, "numpy": np.__version__,
                      "cpu": cpu_model()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
