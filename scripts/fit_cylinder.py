"""Fit the IR curve of a sensor and a small cylinder to a sampled Khepera table.

Usage::

    PYTHONPATH=src python scripts/fit_cylinder.py [SAMPLE_FILE]

SAMPLE_FILE defaults to khepera-scylinder.sample (evorobotpy2, folder xdiscrim/) as
anticipate.data finds it: in $ANTICIPATE_DATA, else in ./data. The model is the wall's curve
(``sensors.ir_curve``, 4 parameters) on the cylinder's geometry (``sensors.cylinder_geometry``:
the gap from the sensor to the cylinder's surface, the angle to its centre), fitted by least
squares over every entry with a gap > 0 (rows of contact cannot occur: touching is a crash).
Prints ``CYLINDER_PARAMS`` ready to paste into sensors.py and the RMSE / max error of: the fit,
the wall's curve used as is, and the floor no curve shared by all sensors can beat. This script
is where the literals of ``sensors.CYLINDER_PARAMS`` come from.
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
    CURVE_PARAMS,
    CYLINDER_RADIUS,
    SampleFileError,
    cylinder_gap_rows,
    cylinder_geometry,
    ir_curve_many,
    load_sample,
)

DEFAULT = "khepera-scylinder.sample"  # looked up by anticipate.data when not a path here
STARTS = [[0.002, 0.02, 0.005, 0.01], [0.005, 0.03, 0.01, 0.02], [0.0, 0.015, 0.003, 0.005],
          [0.003, 0.025, 0.008, 0.03]]
LOWER, UPPER = [0.0, 0.003, 1e-4, 0.0], [0.05, 0.2, 0.2, 0.2]


def predict(d: np.ndarray, c: np.ndarray, p: np.ndarray) -> np.ndarray:
    return ir_curve_many(d.ravel(), c.ravel(), np.zeros(d.size), np.asarray(p, float))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sample", nargs="?", default=DEFAULT,
                    help=f"the sampled table (default {DEFAULT}; a bare name is looked up "
                    "as anticipate.data looks it up)")
    a = ap.parse_args(argv)
    try:
        path = data.resolve(a.sample)
        table = load_sample(path)
    except (RunError, SampleFileError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    d, c = cylinder_geometry(table, CYLINDER_RADIUS)
    gap = cylinder_gap_rows(table.n_distances, table.first_distance, table.distance_step)
    use = np.broadcast_to((gap > 0)[:, None, None], table.values.shape)
    d, c, y = d[use], c[use], table.values[use]
    best = min((least_squares(lambda p: predict(d, c, p) - y, np.asarray(x0, float),
                              bounds=(LOWER, UPPER), x_scale="jac", diff_step=1e-4)
                for x0 in STARTS), key=lambda r: r.cost)
    p = best.x

    def report(name: str, pred: np.ndarray) -> None:
        res = pred - y
        print(f"# {name:28s} rmse {np.sqrt(np.mean(res ** 2)):.4f}  max |err| "
              f"{np.abs(res).max():.3f}")

    print(f"# {path.name}: {y.size} entries with a gap > 0 "
          f"({int(use[:, 0, 0].sum())} distance rows x {table.n_orientations} x 8)")
    report("cylinder curve (fitted)", predict(d, c, p))
    report("the wall's curve as is", predict(d, c, CURVE_PARAMS))
    # floor: entries of different sensors at the same (d, a) get one value from any curve
    key = np.round(d * 1e7).astype(np.int64) * 100_000 + np.round(np.degrees(np.arccos(
        np.clip(c, -1, 1))) * 10).astype(np.int64)
    _, inv = np.unique(key, return_inverse=True)
    mean = np.bincount(inv, y) / np.bincount(inv)
    floor = np.sqrt(np.mean((y - mean[inv]) ** 2))
    print(f"# floor of a curve shared by all sensors: rmse {floor:.4f}")
    print("CYLINDER_PARAMS = [")
    for name, v in zip(CURVE_PARAM_NAMES, p, strict=True):
        print(f"    {v:.7f},  # {name} (m)")
    print("]")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
