"""Fit the IR curve of anticipate.sim.sensors to a sampled Khepera table; compare with one ray.

Usage::

    PYTHONPATH=src python scripts/fit_sensors.py [SAMPLE_FILE] [--plot FILE.png] [--checks]

SAMPLE_FILE defaults to khepera-wall.sample (evorobotpy2, folder xdiscrim/) as anticipate.data
finds it: in $ANTICIPATE_DATA, else in ./data.  Prints
the fitted ``CURVE_PARAMS`` ready to paste into sensors.py, and the RMSE / max error over all
table entries of: the curve, a one-ray-per-sensor baseline (same distance profile at the ray
length d / cos a, its own 3 parameters fitted the same way), and the floor that no curve shared
by all sensors can beat (the spread between sensors at the same distance and angle).
``--checks`` adds the evidence for the table's handedness (the curve refitted with the
orientation read the other way) and a fit of an asymmetric (tilted) lobe.
This script is where the literals in sensors.py come from.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.optimize import least_squares

from anticipate import data
from anticipate.files import RunError
from anticipate.sim.sensors import (
    CURVE_PARAM_NAMES,
    ROBOT_RADIUS,
    SENSOR_ANGLES,
    SampleFileError,
    SampleTable,
    ir_curve_many,
    load_sample,
)

DEFAULT_SAMPLE = "khepera-wall.sample"  # looked up by anticipate.data when not a path here

#: Deterministic starting points (m): the fit has flat regions (clipping), so try several.
STARTS = [
    [0.015, 0.035, 0.010, 0.020],
    [0.010, 0.045, 0.020, 0.005],
    [0.020, 0.030, 0.005, 0.040],
    [0.005, 0.060, 0.030, 0.010],
]
LOWER = [0.0, 0.005, 1e-4, 0.0]
UPPER = [0.05, 0.2, 0.2, 0.2]


def curve(table: SampleTable, p: np.ndarray) -> np.ndarray:
    """The curve (the compiled ``ir_curve``) at every table entry."""
    d, c, s = table.geometry()
    return ir_curve_many(d.ravel(), c.ravel(), s.ravel(), np.asarray(p, float)).reshape(d.shape)


def one_ray(table: SampleTable, q: np.ndarray) -> np.ndarray:
    """Baseline: one ray per sensor along its axis; the same profile at the ray length d / cos a."""
    d, c, _ = table.geometry()
    d_sat, d_max, decay = q
    ray = d / np.maximum(c, 1e-12)
    v = np.expm1((d_max - ray) / decay) / np.expm1((d_max - d_sat) / decay)
    return np.where(c > 0.0, np.clip(v, 0.0, 1.0), 0.0)


def fit(model, table: SampleTable, starts, lower, upper) -> np.ndarray:
    """Least squares over all entries, best of several starts."""
    best = None
    for x0 in starts:
        r = least_squares(
            lambda p: (model(table, p) - table.values).ravel(),
            np.asarray(x0, float),
            bounds=(lower, upper),
            x_scale="jac",
            diff_step=1e-4,
        )
        if best is None or r.cost < best.cost:
            best = r
    return best.x


def shared_floor(table: SampleTable, symmetric: bool) -> float:
    """RMSE of the best function of (d, a) shared by all 8 sensors: the per-geometry mean.

    Entries of different sensors seen at the same distance and incidence (``|a|`` when
    ``symmetric``) get the same value from any such function, so their spread is a floor.
    """
    d, c, s = table.geometry()
    a = np.degrees(np.arctan2(s, c)).ravel()
    a = np.abs(a) if symmetric else a
    key = np.round(d.ravel() * 1e9).astype(np.int64) * 10_000 + np.round(a * 10).astype(np.int64)
    _, inv = np.unique(key, return_inverse=True)
    y = table.values.ravel()
    mean = np.bincount(inv, y) / np.bincount(inv)
    return float(np.sqrt(np.mean((y - mean[inv]) ** 2)))


def errors(pred: np.ndarray, table: SampleTable) -> dict[str, float]:
    """RMSE and max error, overall and in two regions of interest."""
    d, c, s = table.geometry()
    rim = d - ROBOT_RADIUS * (1.0 - c)
    a = np.abs(np.degrees(np.arctan2(s, c)))
    res = pred - table.values
    lobes = (rim <= 0.015 + 1e-9) & (a >= 40.0) & (a <= 75.0)
    front = a <= 15.0
    rmse = lambda m: float(np.sqrt(np.mean(res[m] ** 2)))  # noqa: E731
    return {
        "rmse": float(np.sqrt(np.mean(res**2))),
        "max": float(np.abs(res).max()),
        "rmse_side_lobes": rmse(lobes),
        "bias_side_lobes": float(res[lobes].mean()),
        "rmse_front": rmse(front),
    }


def orientation_check(table: SampleTable) -> None:
    """Evidence for the table's handedness: refit the curve reading column k as beta = +k * 2 deg.

    ``SampleTable.geometry`` reads it clockwise (beta = -k * 2 deg); the wrong reading fits far
    worse.
    """
    d, c, s = table.geometry()
    # beta -> -beta: a = phi + k*2deg; mirror through the sensor angles: a' = 2 phi - a
    phi = SENSOR_ANGLES[None, None, :]
    a_ccw = 2.0 * phi - np.arctan2(s, c)
    rim = d - ROBOT_RADIUS * (1.0 - c)
    c2, s2 = np.cos(a_ccw), np.sin(a_ccw)
    d2 = rim + ROBOT_RADIUS * (1.0 - c2)

    def res(x: np.ndarray) -> np.ndarray:
        return ir_curve_many(d2.ravel(), c2.ravel(), s2.ravel(), x) - table.values.ravel()

    best = min((least_squares(res, np.asarray(x0, float), bounds=(LOWER, UPPER), x_scale="jac",
                              diff_step=1e-4) for x0 in STARTS), key=lambda r: r.cost)
    print("# orientation read counter-clockwise instead: "
          f"curve rmse {np.sqrt(np.mean(best.fun**2)):.4f}")


def tilt_study(table: SampleTable, p: np.ndarray) -> None:
    """Would an asymmetric lobe help?  Fit a lobe tilt a0 (cos a -> cos(a - a0)).

    Shared by all sensors (with the 4 curve parameters refitted), then per sensor with the
    curve parameters fixed: consistent per-sensor tilts would argue for a tilted lobe.
    """
    d, c, s = table.geometry()

    def tilted(x: np.ndarray, sl: slice = slice(None)) -> np.ndarray:
        ct = c[..., sl] * np.cos(x[-1]) + s[..., sl] * np.sin(x[-1])
        return ir_curve_many(d[..., sl].ravel(), ct.ravel(), s[..., sl].ravel(), x[:4].copy())

    r = least_squares(lambda x: tilted(x) - table.values.ravel(), np.append(p, 0.05),
                      bounds=(LOWER + [-0.6], UPPER + [0.6]), x_scale="jac", diff_step=1e-4)
    print(f"# shared lobe tilt a0 = {np.degrees(r.x[-1]):+.1f} deg: "
          f"rmse {np.sqrt(np.mean(r.fun**2)):.4f}")
    per = []
    for i in range(table.n_sensors):
        def res(x: np.ndarray, i: int = i) -> np.ndarray:  # sensor i's residuals
            return tilted(np.append(p, x), slice(i, i + 1)) - table.values[..., i].ravel()

        ri = least_squares(res, [0.0], bounds=([-0.6], [0.6]), diff_step=1e-3)
        per.append(np.degrees(ri.x[0]))
    print("# per-sensor tilt (deg, curve fixed): " + " ".join(f"{x:+.0f}" for x in per))


def plot(table: SampleTable, p: np.ndarray, q: np.ndarray, path: str) -> None:
    """Distance response straight on and angular response at 3 rim distances."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, c, s = table.geometry()
    a = np.degrees(np.arctan2(s, c))
    rim_mm = (table.first_distance + table.distance_step * np.arange(table.n_distances)) * 1e3
    fc, fr = curve(table, p), one_ray(table, q)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    on = np.abs(a) <= 1.0 + 1e-9
    for t in range(table.n_distances):
        ax[0].plot(np.full(on[t].sum(), rim_mm[t]), table.values[t][on[t]], ".", color="0.6", ms=3)
    mean = lambda f: [f[t][on[t]].mean() for t in range(table.n_distances)]  # noqa: E731
    ax[0].plot(rim_mm, mean(table.values), "k-", label="table (mean of sensors)")
    ax[0].plot(rim_mm, mean(fc), "C0-", label="curve")
    ax[0].plot(rim_mm, mean(fr), "C1--", label="one ray")
    ax[0].set(xlabel="rim distance (mm)", ylabel="reading",
              title="sensor facing the wall (|a| <= 1 deg)")
    ax[0].legend()
    bins = np.arange(-90, 91, 4)
    for j, t in enumerate((0, 5, 9)):
        for f, style, lab in ((table.values, "-", "table"), (fc, "-.", "curve"),
                              (fr, ":", "one ray")):
            idx = np.digitize(a[t].ravel(), bins)
            m = [f[t].ravel()[idx == b].mean() if np.any(idx == b) else np.nan
                 for b in range(1, len(bins))]
            ax[1].plot(bins[:-1] + 2, m, style, color=f"C{j}",
                       label=f"{lab}, rim {rim_mm[t]:.0f} mm")
    ax[1].set(xlabel="incidence a (deg)", ylabel="reading",
              title="angular response (mean of sensors)")
    ax[1].legend(fontsize=6, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sample", nargs="?", default=DEFAULT_SAMPLE,
                    help=f"a .sample file (default {DEFAULT_SAMPLE}, found in $ANTICIPATE_DATA)")
    ap.add_argument("--plot", metavar="FILE", help="write a comparison PNG")
    ap.add_argument("--checks", action="store_true",
                    help="also check the table's handedness and fit an asymmetric (tilted) lobe")
    args = ap.parse_args(argv)
    try:
        table = load_sample(data.resolve(args.sample))
    except (RunError, SampleFileError) as e:
        ap.exit(2, f"error: {e}\n")

    p = fit(curve, table, STARTS, LOWER, UPPER)
    q = fit(one_ray, table, [x[:3] for x in STARTS], LOWER[:3], UPPER[:3])
    ec, er = errors(curve(table, p), table), errors(one_ray(table, q), table)

    print(f"# fitted on {table.path}: {table.values.size} entries")
    literals = ", ".join(f"{x:.6g}" for x in p)
    print(f"CURVE_PARAMS = np.array([{literals}])  # {', '.join(CURVE_PARAM_NAMES)}")
    for name, x in zip(CURVE_PARAM_NAMES, p, strict=True):
        print(f"#   {name:8s} = {x * 1e3:7.2f} mm")
    print("# one-ray baseline (d_sat, d_max, decay) = ("
          + ", ".join(f"{x * 1e3:.2f} mm" for x in q) + ")")
    print(f"# {'':8s} {'rmse':>7s} {'max':>7s} {'lobes rmse':>11s} {'lobes bias':>11s} "
          f"{'front rmse':>11s}")
    for name, e in (("curve", ec), ("one ray", er)):
        print(
            f"# {name:8s} {e['rmse']:7.4f} {e['max']:7.4f} {e['rmse_side_lobes']:11.4f}"
            f" {e['bias_side_lobes']:+11.4f} {e['rmse_front']:11.4f}"
        )
    print("# lobes: rim distance <= 15 mm, 40 <= |a| <= 75 deg (bias: mean of model - table)")
    print("# front: |a| <= 15 deg")
    print(
        "# floor of any function of (d, |a|) shared by all sensors: "
        f"rmse {shared_floor(table, True):.4f}"
        f" (of (d, signed a): {shared_floor(table, False):.4f})"
    )
    if args.checks:
        orientation_check(table)
        tilt_study(table, p)
    if args.plot:
        plot(table, p, q, args.plot)
        print(f"# wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
