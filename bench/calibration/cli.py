"""Command lines of the calibration: ``hil sweep`` and ``hil calibrate`` (argument parsing and printing only).

``python -m bench.calibration.sweep [--points 288] [--seed 0] [--out DIR] ...`` runs :func:`sweep_main`,
``python -m bench.calibration.fit DIR --out MODEL.yaml [--holdout 0.2] [--seed 0] [--soc-weight W]`` runs
:func:`fit_main`; ``hil sweep`` and ``hil calibrate`` run the same functions under their own names. Bad
input gives one line ``error: ...`` on stderr (as everywhere in ``hil``) and exit code 2; argument
syntax errors are argparse's ``<prog>: error: ...``. ``debug`` (``hil --debug``) adds the traceback
after the line.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence

from common.progress import Progress
from controller.model import ModelFileError

from .fit import DRIFT_LIMITS, FIT_PROG, SOC_WEIGHT, CalibrationError, calibrate, fit_command
from .sweep import DURATION_S, SWEEP_PROG, WINDOW_S, SweepError, SweepRunError, run_sweep
from .table import SweepTableError

__all__ = ["build_sweep_parser", "fit_main", "sweep_main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


# --------------------------------------------------------------------------------------------- hil sweep


def build_sweep_parser(prog: str = SWEEP_PROG) -> argparse.ArgumentParser:
    """Argument parser of the sweep (``hil sweep`` passes its own ``prog``)."""
    p = _Parser(prog=prog, description="Steady-state calibration sweep over the paper's Table 2 ranges.")
    p.add_argument("--points", type=int, default=288, help="operating points (default 288)")
    p.add_argument("--out", default="sweep", help="output directory (default ./sweep)")
    p.add_argument("--seed", type=int, default=0, help="design and plant seed (default 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--dask", metavar="SPEC", help="run on Dask: local:N or tcp://HOST:PORT")
    p.add_argument("--keep-logs", action="store_true", help="write DIR/logs/point_NNN.blf")
    p.add_argument("--resume", action="store_true", help="skip points already finished in DIR/points")
    p.add_argument("--duration", type=float, default=DURATION_S, help=f"s per point (default {DURATION_S:g})")
    p.add_argument(
        "--window", type=float, default=WINDOW_S, help=f"averaging window, s (default {WINDOW_S:g})"
    )
    p.add_argument(
        "--engine", metavar="NAME|FILE", help="a shipped engine or an engine file (default: maxxforce13)"
    )
    return p


def _error(text: str, debug: bool) -> None:
    """The one error line; with ``debug`` also the traceback of the exception being handled."""
    sys.stderr.write(f"error: {text}\n")
    if debug:
        traceback.print_exc(file=sys.stderr)


def sweep_main(argv: Sequence[str] | None = None, *, prog: str = SWEEP_PROG, debug: bool = False) -> int:
    """``hil sweep``: run the sweep, progress and ETA on stderr, the CSV path on stdout.

    :param prog: the program's name in its usage and argument errors (``hil sweep`` from ``hil``).
    :param debug: the traceback after an error's line (``hil --debug``).

    Returns
    -------
    int
        0 on success, 2 on bad arguments, 1 when a point fails to run.
    """
    args = build_sweep_parser(prog).parse_args(argv)
    bar: list[Progress] = []

    def report(done: int, total: int) -> None:  # on a terminal only (common.progress)
        if not bar:
            bar.append(Progress("sweep", total, unit="points"))
        bar[0].update(done)

    try:
        path = run_sweep(
            args.points, args.out, args.seed, args.workers, args.keep_logs, report,
            resume=args.resume, duration_s=args.duration, window_s=args.window, engine=args.engine,
            dask=args.dask,
        )  # fmt: skip
    except SweepError as exc:
        _error(str(exc), debug)
        return 2
    except SweepRunError as exc:
        if bar:
            bar[0].close()  # end the progress line
        _error(f"{exc} (finished points are kept; rerun with --resume)", debug)
        return 1
    sys.stdout.write(f"{path}\n")
    return 0


# --------------------------------------------------------------------------------------------- hil calibrate


def fit_main(argv: Sequence[str] | None = None, *, prog: str = FIT_PROG, debug: bool = False) -> int:
    """``python -m bench.calibration.fit DIR --out MODEL.yaml [--holdout 0.2] [--seed 0]``; ``hil calibrate``.

    :param prog: the program's name in its usage and argument errors (``hil calibrate`` from ``hil``).
    :param debug: the traceback after an error's line (``hil --debug``).

    Returns
    -------
    int
        0 on success, 2 on a bad directory, table or argument (one-line message on stderr).
    """
    p = _Parser(prog=prog, description="Calibrate the CA50 model from a sweep.")
    p.add_argument("sweep_dir", help="directory with sweep.csv (from `hil sweep`)")
    p.add_argument("--out", required=True, help="model YAML to write")
    p.add_argument("--holdout", type=float, default=0.2, help="fraction of points held out (default 0.2)")
    p.add_argument("--seed", type=int, default=0, help="hold-out split seed (default 0)")
    p.add_argument(
        "--soc-weight",
        type=float,
        default=SOC_WEIGHT,
        help=f"weight of SOC residuals in the Eq. 13 fit ({SOC_WEIGHT:g})",
    )
    args = p.parse_args(argv)
    command = fit_command(args.sweep_dir, args.out, args.holdout, args.seed, args.soc_weight)
    try:
        result = calibrate(
            args.sweep_dir,
            args.out,
            holdout=args.holdout,
            seed=args.seed,
            soc_weight=args.soc_weight,
            command=command,
        )
    except (CalibrationError, SweepTableError, ModelFileError) as exc:
        _error(str(exc), debug)
        return 2
    lines = [f"wrote {result['model']} ({result['points']['train']} training, "
             f"{result['points']['holdout']} held-out points)"]  # fmt: skip
    for name, m in result["rmse"].items():
        lines.append(f"  RMSE {name:10s} train {m['train']:.4g}  held out {m['holdout']:.4g}")
    lines.append("  held out, CAD: cyl  SOC std  SOC max  CA50 std  CA50 max")
    for row in result["validation"]["cylinders"]:
        lines.append(
            f"                 {row['cylinder']:3d}  {row['soc_std']:7.3f}  {row['soc_max']:7.3f}  "
            f"{row['ca50_std']:8.3f}  {row['ca50_max']:8.3f}"
        )
    if result["unsettled_points"]:
        lines.append(
            f"  warning: {result['unsettled_points']} points were not at steady state "
            f"(drift over the averaging window above {DRIFT_LIMITS}); consider a longer sweep --duration"
        )
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
