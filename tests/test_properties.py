"""Property tests (issue 5, part 4), over hypothesis-drawn poses, motor outputs and genomes.

Already elsewhere: wheel speeds (vl, vr) then (-vl, -vr) return to the start pose
(tests/test_world.py, which includes v = vl = vr), sensor readings with noise and pair means
in [0, 1] for the curve model (tests/test_world.py), a schedule string round-trips through
its parser (tests/test_schedule.py).  Here: the same properties where the compiled kernel
produces them (traces of whole epochs), the robot disc inside the arena after every step
without a crash, the start draws, and the bounds of epoch and life fitness.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from anticipate import controllers, kernel
from anticipate.kernel import CRASH, TARGET, TRACE_FIELDS, KernelParams, run_lives
from anticipate.sim import world
from anticipate.sim.rng import life_keys

P = KernelParams()
W, H, R = P.arena_width, P.arena_height, P.robot_radius
F = {name: i for i, name in enumerate(TRACE_FIELDS)}
KERNEL = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _inside(x: float, y: float) -> bool:
    """The whole robot disc strictly inside the arena."""
    return R < x < W - R and R < y < H - R


# ------------------------------------------------------------------------- the world alone

@given(st.floats(R + 1e-9, W - R - 1e-9), st.floats(R + 1e-9, H - R - 1e-9),
       st.floats(-math.pi, math.pi),
       st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=300))
@settings(max_examples=300, deadline=None)
def test_every_step_without_a_crash_keeps_the_disc_inside(x, y, th, motors):
    """From any pose with the disc inside, moving step by step with any motor outputs in
    [0, 1]: after each step without a crash the disc is inside the arena; a crash is exactly
    a disc touching or crossing a wall, and no step moves the centre more than 8 mm."""
    c, s = math.cos(th), math.sin(th)
    for o_l, o_r in motors:
        vl, vr = world.wheel_speeds(o_l, o_r, P.max_speed)
        x1, y1, th, c, s = world.move(x, y, th, c, s, vl, vr, P.time_step, P.wheel_base)
        assert math.hypot(x1 - x, y1 - y) <= P.max_speed * P.time_step + 1e-15
        x, y = x1, y1
        crashed = world.touches_wall(x, y, R, W, H)
        assert crashed == (not _inside(x, y))
        if crashed:
            break
        assert _inside(x, y)


@given(st.integers(0, 2**64 - 1), st.integers(0, 10**6), st.sampled_from([0, 1]))
@settings(max_examples=200, deadline=None)
def test_start_draws_put_the_robot_inside_and_off_the_target(key, epoch, colour):
    """Every start: the disc at least start_margin inside the walls, the target disc inside
    the arena, the robot centre not already on the target (SPEC §1)."""
    x, y, th, tx, ty = kernel.start_state(controllers.get("reactive"), P, key, epoch, colour)
    m = R + P.start_margin
    assert m - 1e-12 <= x <= W - m + 1e-12 and m - 1e-12 <= y <= H - m + 1e-12
    assert -math.pi <= th <= math.pi
    t = P.target_radius
    assert t <= tx <= W - t and t <= ty <= H - t
    assert not world.in_target(x, y, tx, ty, t)


# ------------------------------------------------------------------------ the compiled kernel

def _genomes(arch: str, max_lives: int = 6):
    n = controllers.get(arch).n_genes
    return st.integers(1, max_lives).flatmap(lambda k: hnp.arrays(
        np.float64, (k, n), elements=st.floats(-10, 10, allow_nan=False, width=64)))


def _lives_strategy():
    return st.sampled_from(controllers.ARCHITECTURES).flatmap(lambda arch: st.tuples(
        st.just(arch), _genomes(arch), st.integers(1, 3), st.sampled_from([0.0, 0.1, 1e3]),
        st.integers(0, 2**32), st.booleans()))


@given(_lives_strategy())
@KERNEL
def test_kernel_traces_keep_the_world_invariants(case):
    """Every traced step of every epoch of hypothesis-drawn genomes (any architecture,
    learning rate 0, 0.1 or 1e3, dark or white walls): the disc is inside the arena unless
    that step is the epoch's crash; sensor readings, pair means and motor outputs are in
    [0, 1]; each pair mean is the mean of its two sensors and lies between them."""
    arch, genomes, epochs, lr, seed, white = case
    n = genomes.shape[0]
    params = KernelParams(learning_rate=lr if controllers.get(arch).learns else 0.0)
    colours = np.full((1, epochs), int(white), np.int8)
    trace = [(i, e) for i in range(n) for e in range(epochs)]
    res = run_lives(controllers.get(arch), genomes, colours, life_keys((seed, 1), n),
                    life_keys((seed, 2), n), params, trace=trace, threads=1)
    for b, (i, e) in enumerate(trace):
        tr = res.traces[b]
        rows = tr[np.isfinite(tr[:, F["x"]])]
        assert len(rows) == res.step[i, e]
        x, y = rows[:, F["x"]], rows[:, F["y"]]
        inside = (R < x) & (x < W - R) & (R < y) & (y < H - R)
        assert np.array_equal(inside, rows[:, F["event"]] != kernel.EV_CRASH)
        assert (rows[:-1, F["event"]] == kernel.EV_NONE).all()
        assert (rows[-1, F["event"]] == kernel.EV_CRASH) == (res.outcome[i, e] == CRASH)
        r = rows[:, F["r0"]:F["r0"] + 8]
        s = rows[:, F["in0"]:F["in0"] + 4]
        o = rows[:, F["out0"]:F["out0"] + 2]
        for a in (r, s, o):
            assert np.all((a >= 0.0) & (a <= 1.0))
        lo, hi = np.minimum(r[:, 0::2], r[:, 1::2]), np.maximum(r[:, 0::2], r[:, 1::2])
        assert np.all((lo <= s) & (s <= hi))
        r32 = r.astype(np.float32)  # the kernel computes in float32 (run.precision)
        means32 = np.float32(0.5) * (r32[:, 0::2] + r32[:, 1::2])
        assert np.array_equal(s, means32.astype(np.float64))


@given(_lives_strategy(), st.sampled_from([50, 500]))
@KERNEL
def test_epoch_and_life_fitness_bounds(case, epoch_steps):
    """Epoch fitness is T - t on reaching the target at step t, else 0, so in [0, T]
    (T = 500 in the paper); a life's fitness is their sum, in [0, T x epochs]."""
    arch, genomes, epochs, lr, seed, white = case
    n = genomes.shape[0]
    epochs *= 3
    params = KernelParams(epoch_steps=epoch_steps,
                          learning_rate=lr if controllers.get(arch).learns else 0.0)
    colours = (np.arange(epochs) % 2 == int(white)).astype(np.int8)[None]
    res = run_lives(controllers.get(arch), genomes, colours, life_keys((seed, 3), n),
                    life_keys((seed, 4), n), params)
    f = res.fitness
    assert np.all((0 <= f) & (f <= epoch_steps))
    assert np.all((1 <= res.step) & (res.step <= epoch_steps))
    hit = res.outcome == TARGET
    assert np.array_equal(f[hit], epoch_steps - res.step[hit]) and np.all(f[~hit] == 0)
    life = res.life_fitness
    assert np.all((0 <= life) & (life <= epoch_steps * epochs))
    assert np.array_equal(life, f.sum(axis=1))
