"""Tasks beyond the paper's target (issue 13): the task seam, area swept, tracking."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from anticipate import config, controllers, kernel, tasks
from anticipate.kernel import KernelParams, run_lives
from anticipate.sim import lanes, sensing, sensors, traces
from anticipate.sim.codes import CRASH, DARK, EV_CRASH, TIMEOUT
from anticipate.sim.rng import life_keys
from anticipate.tasks import area, tracking

REACTIVE = controllers.get("reactive")
AAA = controllers.get("aaa")
BIAS_L, BIAS_R = 25 + 5, 25 + 6 + 5  # reactive genome: the two motor biases


def _driver(left: float, right: float) -> np.ndarray:
    """A reactive genome with constant motor outputs sig(left), sig(right)."""
    g = np.zeros((1, REACTIVE.n_genes))
    g[0, BIAS_L], g[0, BIAS_R] = left, right
    return g


def _cells(xs, ys, cell=0.02, nx=30, ny=10) -> set[tuple[int, int]]:
    return {(min(int(x // cell), nx - 1), min(int(y // cell), ny - 1))
            for x, y in zip(xs, ys, strict=True)}


# ------------------------------------------------------------------ the seam


def test_registry_and_config_know_the_tasks():
    assert tasks.names()[:3] == ("target", "area", "tracking")
    assert config.Config().task.kind == "target"
    cfg = config.load_config("quick", overrides=["task.kind=area", "task.cell_size=0.05"])
    assert (cfg.task.kind, cfg.task.cell_size) == ("area", 0.05)
    with pytest.raises(config.ConfigError, match="task.kind"):
        config.load_config("paper", overrides=["task.kind=sweep"])
    with pytest.raises(config.ConfigError, match="task.cell_size"):
        config.load_config("paper", overrides=["task.cell_size=0"])


def test_default_task_stays_out_of_the_config_hash():
    """[task] at its defaults is not in the canonical TOML: stored runs keep their hash."""
    assert "[task]" not in config.to_toml(config.Config(), comments=False)
    assert "[task]" in config.to_toml(config.Config())
    area_cfg = config.replace(config.Config(), **{"task.kind": "area"})
    assert config.config_hash(area_cfg) != config.config_hash(config.Config())
    assert config.from_toml(config.to_toml(area_cfg)) == area_cfg


def test_kernel_params_carry_the_task():
    cfg = config.load_config("quick", overrides=["task.kind=area",
                                                 "task.crash_scores_zero=false"])
    p = KernelParams.from_config(cfg)
    assert (p.task, p.crash_scores_zero, p.cell_size) == ("area", False, 0.02)


# ------------------------------------------------------------------ area


def test_area_grid_is_30_by_10_cells():
    assert area.grid(0.6, 0.2, 0.02) == (30, 10)
    assert area.grid(0.6, 0.2, 0.025) == (24, 8)
    assert area.grid(0.6, 0.2, 0.07) == (9, 3)  # the last column and row are narrower
    assert area.prepare(KernelParams(task="area"), np.float32).words == 5  # 300 bits


def test_area_straight_run_counts_the_cells_computed_by_hand():
    """A straight runner (both motors saturated): its centre moves v = (2 sig(20) - 1) 8 mm a
    step from the drawn start until its disc touches a wall; the score is the distinct
    cells of the start and of every step's centre, counted here from the line's formula
    (crash_scores_zero off, so the crash epoch keeps its cells)."""
    p = KernelParams(noise_sigma=0.0, task="area", crash_scores_zero=False)
    for seed in (7, 8, 9):
        key = life_keys(seed, 1)
        res = run_lives(REACTIVE, _driver(20.0, 20.0), np.zeros((1, 1), np.int8), key, key, p)
        x0, y0, th, tx, ty = kernel.start_state(REACTIVE, p, int(key[0]), 0, DARK)
        assert math.isnan(tx) and math.isnan(ty)  # no target
        v = (2 / (1 + math.exp(-20)) - 1) * 0.08 * 0.1
        xs, ys = [x0], [y0]
        t = 0
        while True:
            t += 1
            xs.append(x0 + t * v * math.cos(th))
            ys.append(y0 + t * v * math.sin(th))
            if (xs[-1] - 0.0275 <= 0 or xs[-1] + 0.0275 >= 0.6 or ys[-1] - 0.0275 <= 0
                    or ys[-1] + 0.0275 >= 0.2):
                break
        # no centre within 20 um of a cell boundary: float32 rounding cannot flip a cell
        u = np.concatenate([xs, ys]) / 0.02
        frac = np.abs(u - np.round(u))
        assert frac.min() > 0.001, f"seed {seed}: a centre on a cell boundary; pick another"
        assert (res.outcome[0, 0], res.step[0, 0]) == (CRASH, t)
        assert res.score[0, 0] == res.fitness[0, 0] == len(_cells(xs, ys)) > 1


def test_area_revisited_cells_count_once():
    """A robot turning in place visits one cell for 500 steps: score 1.  One that circles
    on a wheel (left 0, right full: a circle of radius wheel_base / 2 about the left wheel)
    passes the same few cells again and again: the score is their number."""
    p = KernelParams(noise_sigma=0.0, task="area", epoch_steps=500)
    key = life_keys(11, 1)
    spin = run_lives(REACTIVE, _driver(-20.0, 20.0), np.zeros((1, 1), np.int8), key, key, p)
    assert (spin.outcome[0, 0], spin.step[0, 0], spin.fitness[0, 0]) == (TIMEOUT, 500, 1)
    # left wheel still (bias 0: o = 0.5, speed 0), right wheel at (2 sig(20) - 1) 0.08 m/s
    circle = run_lives(REACTIVE, _driver(0.0, 20.0), np.zeros((1, 1), np.int8), key, key, p)
    x0, y0, th, _, _ = kernel.start_state(REACTIVE, p, int(key[0]), 0, DARK)
    r = 0.053 / 2
    cx, cy = x0 - r * math.sin(th), y0 + r * math.cos(th)  # the left wheel
    dphi = (2 / (1 + math.exp(-20)) - 1) * 0.08 * 0.1 / 0.053  # turn a step
    phis = th - math.pi / 2 + dphi * np.arange(501)
    xs, ys = cx + r * np.cos(phis), cy + r * np.sin(phis)
    if circle.outcome[0, 0] == TIMEOUT:
        assert circle.fitness[0, 0] == len(_cells(xs, ys))
        assert 1 < circle.fitness[0, 0] <= 16  # a 53 mm circle spans at most 4 x 4 cells
        assert circle.fitness[0, 0] < 500 / 10  # revisits counted once
    else:
        pytest.skip("the circle touches a wall from this start; choose another key")


# ------------------------------------------------------------------ tracking

@pytest.fixture(scope="module")
def cylinder_table(data_file) -> sensors.SampleTable:
    """The real Khepera table of the small cylinder (anticipate.data finds it; skipped when it
    is not here: it is never copied into the repository)."""
    return sensors.load_sample(data_file("khepera-scylinder.sample"))


def test_shuttle_positions_at_known_times():
    """0.02 m/s, 0.1 s a step: 2 mm a step along x = 0.1 .. 0.5 at y = 0.1, from the left."""
    p = tracking.object_path(0.6, 0.2, "shuttle", 0.02, 0.1, 1000)
    for t, x in ((0, 0.1), (1, 0.102), (100, 0.3), (200, 0.5), (201, 0.498), (250, 0.4),
                 (400, 0.1), (450, 0.2), (800, 0.1)):
        assert p[t] == pytest.approx((x, 0.1), abs=1e-12), t


def test_loop_positions_at_known_times():
    """The ellipse (0.3, 0.1) + (0.2 cos u, 0.05 sin u), counter-clockwise from (0.5, 0.1) at
    constant speed: a quarter of its length later it is at the top (0.3, 0.15), half at the
    left end (0.1, 0.1); its length is 4 a E(1 - b^2 / a^2) (the complete elliptic integral)."""
    from scipy.special import ellipe

    a, b = 0.2, 0.05
    length = 4 * a * ellipe(1 - b * b / (a * a))
    assert tracking.loop_perimeter(0.6, 0.2) == pytest.approx(length, rel=1e-6)
    speed = tracking.loop_perimeter(0.6, 0.2) / 4 / (100 * 0.1)  # a quarter in 100 steps
    p = tracking.object_path(0.6, 0.2, "loop", speed, 0.1, 400)
    for t, xy in ((0, (0.5, 0.1)), (100, (0.3, 0.15)), (200, (0.1, 0.1)), (300, (0.3, 0.05)),
                  (400, (0.5, 0.1))):
        assert p[t] == pytest.approx(xy, abs=1e-6), t
    # constant speed: equal arcs, so equal chords but where the curve bends most (its ends,
    # radius b^2 / a = 12.5 mm: a chord of s is s^2 / (24 rho^2) = 0.12 % shorter there)
    step = np.hypot(*np.diff(p, axis=0).T)
    assert step.max() - step.min() < 1.5e-3 * step.mean()


def _curve(d: float, p=sensors.CYLINDER_PARAMS) -> float:
    """The curve's formula straight on (a = 0), by hand."""
    d_sat, d_max, decay, _ = p
    if d <= d_sat:
        return 1.0
    if d >= d_max:
        return 0.0
    return math.expm1((d_max - d) / decay) / math.expm1((d_max - d_sat) / decay)


@pytest.mark.parametrize("gap", [0.001, 0.00375, 0.006, 0.010, 0.015, 0.0202, 0.025])
def test_cylinder_curve_at_known_gaps(gap):
    """Sensor 2 (+10 degrees) looking straight at a cylinder ``gap`` beyond its rim point
    reads the formula at d = gap; 30 degrees off its axis, at d_eff = gap + k (1 - cos 30)."""
    x, y, th, R, r = 0.3, 0.1, 0.4, 0.0275, 0.0125
    phi = th + math.radians(10.0)
    px, py = x + R * math.cos(phi), y + R * math.sin(phi)
    q = tuple(sensors.CYLINDER_PARAMS)
    c, s = math.cos(th), math.sin(th)
    ox, oy = px + (gap + r) * math.cos(phi), py + (gap + r) * math.sin(phi)
    got = sensing.object_sensor(2, x, y, c, s, ox, oy, R, r, q)
    assert got == pytest.approx(_curve(gap), abs=1e-9)
    off = phi + math.radians(30.0)
    ox, oy = px + (gap + r) * math.cos(off), py + (gap + r) * math.sin(off)
    got = sensing.object_sensor(2, x, y, c, s, ox, oy, R, r, q)
    k = sensors.CYLINDER_PARAMS[3]
    assert got == pytest.approx(_curve(gap + k * (1 - math.cos(math.radians(30.0)))), abs=1e-9)


def _tracking_lane(x: float, y: float, event: float = 0.0):
    """A float64 lane buffer with one robot at (x, y) after step 1 of an epoch."""
    S = np.zeros(lanes.W0 * lanes.LANES)
    for r, v in ((lanes.R_X, x), (lanes.R_Y, y), (lanes.R_T, 1.0), (lanes.R_EVENT, event)):
        S[lanes.at(r, 0)] = v
    return S


def test_touching_the_cylinder_is_a_crash_exactly_at_contact():
    """Dyadic sizes (robot 1/32 m, cylinder 1/64 m: contact at a centre distance of 3/64 m,
    every number exact): a gap of 0 is a crash, one of 2^-30 m is not (and scores near)."""
    w = kernel.SimdScalars(0.6, 0.2, 1 / 32, 0.053, 0.1, 0.08, 0.02, 0.0, 500.0)
    path = np.array([[0.25, 0.125], [0.25, 0.125]])
    tp = (1 / 64, 0.05, *sensors.CYLINDER_PARAMS, 1.0)
    TS = np.zeros(0, np.int64)
    for x, crash, score in ((0.25 + 3 / 64, True, 0), (0.25 + 3 / 64 + 2 ** -30, False, 1),
                            (0.25 + 3 / 64 + 0.05, False, 1),
                            (0.25 + 3 / 64 + 0.05 + 2 ** -30, False, 0)):
        S = _tracking_lane(x, 0.125)
        added = tracking.update(S, TS, 1, w, tp, path)
        assert (S[lanes.at(lanes.R_EVENT, 0)] == EV_CRASH) == crash, x
        assert added == int(crash)
        assert S[lanes.at(lanes.R_SCORE, 0)] == score, x
        assert (S[lanes.at(lanes.R_TX, 0)], S[lanes.at(lanes.R_TY, 0)]) == (0.25, 0.125)


def test_tracking_epochs_score_near_steps_and_crash_on_the_cylinder():
    """Through the kernel: outcomes are timeouts or crashes, a crash scores 0, scores count
    steps (at most epoch_steps), traces carry the cylinder's path; with crash_scores_zero
    off a crash keeps its score."""
    n = 200
    g = np.random.default_rng(3).uniform(-1, 1, (n, AAA.n_genes))
    for path in ("shuttle", "loop"):
        p = KernelParams(learning_rate=0.1, task="tracking", path=path, epoch_steps=300)
        res = run_lives(AAA, g, np.zeros((n, 2), np.int8), life_keys(5, n), life_keys(6, n), p,
                        trace=[(0, 0)])
        assert set(np.unique(res.outcome)) <= {TIMEOUT, CRASH}
        assert np.all(res.fitness[res.outcome == CRASH] == 0)
        assert np.array_equal(res.fitness[res.outcome == TIMEOUT],
                              res.score[res.outcome == TIMEOUT])
        assert res.score.max() > 0 and np.all(res.score <= res.step)
        want = tracking.object_path(0.6, 0.2, path, 0.02, 0.1, 300)
        t = int(res.step[0, 0])
        got = res.traces[0, :t, [traces.TR_TX, traces.TR_TY]].T
        assert np.allclose(got, want[1:t + 1], atol=1e-6)
        keep = run_lives(AAA, g, np.zeros((n, 2), np.int8), life_keys(5, n), life_keys(6, n),
                         replace(p, crash_scores_zero=False))
        assert np.array_equal(keep.fitness, keep.score)
        assert np.array_equal(keep.score, res.score)


def test_cylinder_curve_fits_its_table(cylinder_table):
    """The fitted curve's error over the table's gap > 0 entries (docs/sensors.md)."""
    table = cylinder_table
    d, c = sensors.cylinder_geometry(table)
    gap = sensors.cylinder_gap_rows(table.n_distances, table.first_distance, table.distance_step)
    use = np.broadcast_to((gap > 0)[:, None, None], table.values.shape)
    pred = sensors.ir_curve_many(d[use], c[use], np.zeros(int(use.sum())),
                                 sensors.CYLINDER_PARAMS)
    rmse = float(np.sqrt(np.mean((pred - table.values[use]) ** 2)))
    assert 0.06 < rmse < 0.08  # 0.0748 as fitted; the floor of any shared curve is 0.0685


def test_cylinder_table_reading_uses_evorobot_rows_and_columns(cylinder_table):
    """Robot at the origin heading +x, the cylinder to its right (beta = -90 degrees: column
    45) at a gap of 1 mm (row 3): each sensor reads that table entry; past the last row, 0."""
    table = cylinder_table
    v = np.ascontiguousarray(table.values)
    R, r = 0.0275, 0.0125
    for i in range(8):
        got = sensing.object_table_sensor(i, 0.0, 0.0, 0.0, 0.0, -(R + r + 0.001), R, r, v,
                                          table.first_distance, table.distance_step)
        assert got == v[3, 45, i]
        far = sensing.object_table_sensor(i, 0.0, 0.0, 0.0, 0.0, -(R + r + 0.040), R, r, v,
                                          table.first_distance, table.distance_step)
        assert far == 0.0


# ------------------------------------------------------------------ every task


@pytest.mark.parametrize("kind", ["target", "area", "tracking"])
def test_every_task_is_deterministic_across_batch_sizes_threads_and_lane_modes(kind):
    n = 90
    g = np.random.default_rng(1).uniform(-2, 2, (n, AAA.n_genes))
    colours = np.tile(np.array([[0, 1, 0]], np.int8), (n, 1))
    p = KernelParams(learning_rate=0.1, task=kind, epoch_steps=200,
                     path="loop" if kind == "tracking" else "shuttle")
    sk, nk = life_keys(2, n), life_keys(3, n)

    def run(**kw):
        r = run_lives(AAA, g, colours, sk, nk, p, **kw)
        return (r.outcome, r.step, r.fitness, r.score, r.error, r.final_weights)

    ref = run(threads=1, unit=n, full=True)
    for kw in (dict(threads=2, unit=7), dict(threads=2, unit=30, full=False),
               dict(threads=1, unit=64, full=True)):
        for a, b in zip(ref, run(**kw), strict=True):
            assert np.array_equal(a, b), (kind, kw)
    # a life alone equals the life in the batch
    one = run_lives(AAA, g[17:18], colours[17:18], sk[17:18], nk[17:18], p)
    assert np.array_equal(one.score[0], ref[3][17]) and np.array_equal(one.step[0], ref[1][17])


# ------------------------------------------------------------------ the Gymnasium env


@pytest.mark.parametrize("kind", ["area", "tracking"])
def test_env_replays_the_kernel_and_returns_its_epoch_fitness(kind):
    """Noise off, the kernel's start (``start_key``): a frozen reactive controller in the env
    follows the kernel's trace, ends as the kernel's epoch did, its return is the kernel's
    epoch fitness, info carries the task's score, and a frame renders."""
    from anticipate.envs import ControllerAgent, KheperaArenaEnv

    n = 12
    genomes = np.random.default_rng(4).uniform(-3.0, 3.0, (n, REACTIVE.n_genes))
    keys = np.arange(n, dtype=np.uint64) + np.uint64(31)
    p = KernelParams(noise_sigma=0.0, task=kind)
    lives = run_lives(REACTIVE, genomes, np.zeros((n, 1), np.int8), keys, keys + np.uint64(5),
                      p, trace=[(i, 0) for i in range(n)])
    cfg = config.replace(config.Config(), **{"task.kind": kind})
    env = KheperaArenaEnv(noise_sigma=0.0, config=cfg, render_mode="rgb_array")
    for i in range(n):
        agent = ControllerAgent(REACTIVE, genomes[i])
        obs, info = env.reset(options={"start_key": int(keys[i]), "epoch": 0})
        assert info["task"] == kind
        ret, poses = 0.0, []
        while True:
            obs, reward, terminated, truncated, info = env.step(agent.policy(obs, info))
            ret += reward
            poses.append(info["pose"][:2])
            if terminated or truncated:
                break
        tr = lives.traces[i]
        assert len(poses) == lives.step[i, 0]
        assert np.max(np.abs(tr[: len(poses), 1:3] - np.array(poses))) <= 1e-6
        assert info["outcome"] == ("crash" if lives.outcome[i, 0] == CRASH else "timeout")
        assert ret == lives.fitness[i, 0] == info["fitness"]
        assert info["score"] == lives.score[i, 0]
        if kind == "tracking":
            assert np.allclose(info["target"], tr[len(poses) - 1, 4:6], atol=1e-6)
    assert env.render().ndim == 3
    with pytest.raises(ValueError, match="start_key"):
        env.reset(options={"start": (0.3, 0.1, 0.0, 0.0, 0.0)})


# ------------------------------------------------------------------ the command line


def test_bench_times_each_task_given(capsys):
    import json

    from anticipate.cli import main

    assert main(["bench", "--arch", "reactive", "--task", "target,area,tracking", "--robots", "8",
                 "--steps", "20", "--repeats", "1", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [r["task"] for r in rows] == ["target", "area", "tracking"]
    assert all(r["robot_steps_per_s"] > 0 for r in rows)
    assert main(["bench", "--task", "sweep"]) == 2
    assert "--task" in capsys.readouterr().err


def test_compile_compiles_the_tasks_asked_for_and_target_by_default(capsys):
    import json

    from anticipate.cli import main

    assert main(["compile", "--archs", "reactive", "--json"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {k["task"] for k in last["kernels"]} == {"target"}
    assert main(["compile", "--archs", "reactive", "--tasks", "area,tracking", "--json"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert sorted((k["task"], k["lanes"]) for k in last["kernels"]) == [
        ("area", "all"), ("area", "narrow"), ("tracking", "all"), ("tracking", "narrow")]


@pytest.mark.parametrize("kind", ["area", "tracking"])
def test_evolve_longrun_and_trajectories_run_each_task(tmp_path, capsys, kind):
    """A tiny evolution under the task, then its champion's long life and trajectories: the
    champion's config carries the task and the long life reports its epoch score."""
    import json

    from anticipate.cli import main
    from anticipate.protocol import runs

    run = tmp_path / "run"
    assert main(["evolve", "--preset", "quick", "--arch", "reactive", "--quiet", "--out",
                 str(run), "--set", f"task.kind={kind}", "--set", "evolution.generations=2"]) == 0
    champ = runs.load_champion(run)
    assert champ.config.task.kind == kind
    life = tmp_path / "life"
    assert main(["longrun", str(run), "--epochs", "20", "--out", str(life), "--quiet"]) == 0
    s = json.loads((life / "summary.json").read_text())
    assert s["task"] == kind and s["mean_epoch_score"] >= 0
    assert "mean epoch score" in capsys.readouterr().out
    traj = tmp_path / "traj"
    assert main(["trajectories", str(run), "--starts", "2", "--adapt", "white:2", "--out",
                 str(traj)]) == 0
    assert (traj / "trajectories.png").exists()


def test_table_model_sums_the_wall_and_cylinder_tables(data_file, cylinder_table):
    """sensors.model = "table" with task.object_table_file: the first step's readings (noise
    off) are the walls' table readings plus the cylinder's, clipped; without the cylinder's
    table the cylinder comes from its curve instead."""
    walls, cyl = sensors.load_sample(data_file("khepera-wall.sample")), cylinder_table
    g = np.random.default_rng(2).uniform(-1, 1, (4, REACTIVE.n_genes))
    keys = np.arange(4, dtype=np.uint64) + np.uint64(3)
    p = KernelParams(noise_sigma=0.0, task="tracking", sensor_model="table", table=walls,
                     object_table=cyl)
    res = run_lives(REACTIVE, g, np.zeros((4, 1), np.int8), keys, keys, p,
                    trace=[(i, 0) for i in range(4)])
    ox, oy = tracking.object_path(0.6, 0.2, "shuttle", 0.02, 0.1, 1)[0]
    wv, cv = np.ascontiguousarray(walls.values), np.ascontiguousarray(cyl.values)
    for i in range(4):
        x, y, th, tx, ty = (np.float32(v) for v in
                            kernel.start_state(REACTIVE, p, int(keys[i]), 0, DARK))
        assert (tx, ty) == (np.float32(ox), np.float32(oy))
        for s in range(8):
            f32 = np.float32  # the kernel's types: float32 poses and sizes, dark walls (1 / 0.5)
            want = min(sensing.table_sensor(s, x, y, th, f32(2.0), f32(0.6), f32(0.2),
                                            f32(0.0275), wv, walls.first_distance,
                                            walls.distance_step)
                       + sensing.object_table_sensor(s, x, y, th, tx, ty, f32(0.0275),
                                                     np.float64(f32(0.0125)), cv,
                                                     cyl.first_distance, cyl.distance_step), 1.0)
            assert res.traces[i, 0, traces.TR_R0 + s] == pytest.approx(want, abs=1e-6)
    curve = run_lives(REACTIVE, g, np.zeros((4, 1), np.int8), keys, keys,
                      replace(p, object_table=None), trace=[(i, 0) for i in range(4)])
    assert np.isfinite(curve.traces[:, 0, traces.TR_R0:traces.TR_R0 + 8]).all()


def test_config_knows_the_package_tasks_without_importing_them():
    """The choices of task.kind are the registry's, but reading a config compiles nothing."""
    assert config.sections._task_kinds()[:3] == tasks.names()[:3]
    assert set(tasks.names()) <= set(config.sections._task_kinds())
