"""The paper's Table 11: how sensor errors move the CA50 prediction of the calibrated model.

For each error source the measured inputs of every sweep row are offset (T_im +-5 K, P_im +-0.1 bar,
EGR +-5 percentage points, phi +-0.05, X_r +-0.03 around the model's mean residual), Eq. (13) is
evaluated with the controller's own model code, and the error against the measured CA50 is summarised
by its standard deviation and largest magnitude (CAD), over all points and cylinders of the sweep.

``python -m bench.calibration.sensitivity SWEEP_DIR [--model MODEL.yaml] --out table11.json``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controller import model as M

from .fit import predict
from .table import SweepTable, SweepTableError, read_sweep

#: (error source, label, input, offset) as in the paper's Table 11; EGR as a fraction.
TABLE11_ERRORS: tuple[tuple[str, str, str | None, float], ...] = (
    ("No Error", "-", None, 0.0),
    ("T_im", "+5 K", "t_im_K", 5.0),
    ("T_im", "-5 K", "t_im_K", -5.0),
    ("P_im", "+0.1 bar", "p_im_bar", 0.1),
    ("P_im", "-0.1 bar", "p_im_bar", -0.1),
    ("EGR", "+5%", "egr", 0.05),
    ("EGR", "-5%", "egr", -0.05),
    ("Equivalence Ratio", "+0.05", "phi", 0.05),
    ("Equivalence Ratio", "-0.05", "phi", -0.05),
    ("X_r", "+0.03", "x_r", 0.03),
    ("X_r", "-0.03", "x_r", -0.03),
)


def error_response(table: SweepTable, model: M.ControlModel) -> list[dict[str, Any]]:
    """Table 11 rows: ``{"source", "error", "ca50_err_mean", "ca50_err_std", "ca50_err_max"}`` (CAD)."""
    rows = []
    for source, label, key, offset in TABLE11_ERRORS:
        x_r = M.X_R_MEAN
        biased = table
        if key == "x_r":
            x_r += offset
        elif key is not None:
            values = getattr(table, key) + offset
            if key == "egr":
                values = np.clip(values, 0.0, 0.95)
            biased = dataclasses.replace(table, **{key: values})
        error = predict(model, biased, x_r=x_r)["ca50_cad"] - table.ca50_cad
        rows.append(
            {
                "source": source,
                "error": label,
                "ca50_err_mean": round(float(np.mean(error)), 4),
                "ca50_err_std": round(float(np.std(error)), 4),
                "ca50_err_max": round(float(np.max(np.abs(error))), 4),
            }
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bench.calibration.sensitivity", description=__doc__.splitlines()[0]
    )
    parser.add_argument("sweep_dir", help="directory with sweep.csv (from `hil sweep`)")
    parser.add_argument("--model", help="model YAML (default: the controller's default model)")
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    try:
        table = read_sweep(args.sweep_dir)
        model = M.load_model(args.model)
    except (SweepTableError, M.ModelFileError, FileNotFoundError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    rows = error_response(table, model)
    Path(args.out).write_text(
        json.dumps({"model": model.source, "rows": rows}, indent=2) + "\n", encoding="utf-8"
    )
    for row in rows:
        sys.stdout.write(
            f"{row['source']:>18} {row['error']:>9}  mean {row['ca50_err_mean']:+.2f}  "
            f"std {row['ca50_err_std']:.2f}  max {row['ca50_err_max']:.2f} CAD\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
