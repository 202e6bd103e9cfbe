"""The sweep table ``sweep.csv``: one typed row per operating point and cylinder, written and read here.

:class:`SweepRow` is the schema; :data:`COLUMNS` (its field names, in order) is the CSV header.
:func:`write_table` writes rows, :func:`read_table` reads them back (or a table with the same columns
from a real engine's logs), and :func:`read_sweep` gives the fit's view of a sweep directory
(:class:`SweepTable`: arrays of the measured inputs, EGR from Eq. (1), the analyser outputs and the
truth). Columns (units):

==================== ======== ==========================================================================
column               unit     meaning
==================== ======== ==========================================================================
point                -        index of the operating point in the design (0-based)
cylinder             -        cylinder number 1..6
set_speed_rpm        rpm      design: engine speed setpoint
set_charge_temp_K    K        design: intake manifold (charge) temperature setpoint
set_boost_bar        bar      design: intake manifold pressure setpoint, absolute
set_phi              -        design: fuel equivalence ratio setpoint
set_egr              -        design: EGR fraction setpoint (0..1)
set_soi_cad          CAD aTDC design: SOI override
speed_rpm            rpm      measured, EEC1.EngineSpeed, window mean
p_im_kpa             kPa      measured, AIRPATH.IntakeManifoldPressure (absolute), window mean
p_im_drift_kpa       kPa      steadiness: mean P_im over the second half of the window minus the first
t_im_K               K        measured, AIRPATH.IntakeManifoldTemp, window mean
x_o2_im              -        measured, AIRPATH.IntakeO2Fraction (mass fraction), window mean
x_o2_em              -        measured, AIRPATH.ExhaustO2Fraction (mass fraction), window mean
phi                  -        measured, AIRPATH.EquivalenceRatio, window mean
soi_cad              CAD aTDC analyser, COMBUSTION.SOI (applied SOI), mean over the cylinder's events
ca50_cad             CAD aTDC analyser, COMBUSTION.CA50 (valid events only), mean
ca50_std_cad         CAD      analyser, cycle-to-cycle standard deviation of COMBUSTION.CA50
ca50_drift_cad       CAD      steadiness: mean CA50 over the second half of the window minus the first
soc_cad              CAD aTDC analyser, COMBUSTION_DETAIL.SOC, mean
burn_duration_cad    CAD      analyser, COMBUSTION_DETAIL.BurnDuration, mean
n_events             -        number of valid combustion events of the cylinder in the window
egr_true             -        truth, SIM_TRUTH page 0 EGR (fraction), mean
x_r_true             -        truth, SIM_TRUTH page 0 ResidualFraction, mean
p_ivc_bar_true       bar      truth, SIM_TRUTH page 0 PIVC (absolute), mean
t_ivc_K_true         K        truth, SIM_TRUTH page 0 TIVC, mean
phi_true             -        truth, SIM_TRUTH page 1 EquivalenceRatio (the cylinder's charge), mean
soc_true_cad         CAD aTDC truth, SIM_TRUTH page 1 SOC, mean
ca50_true_cad        CAD aTDC truth, SIM_TRUTH page 1 CA50 (without measurement noise), mean
==================== ======== ==========================================================================

File format: a header line with :data:`COLUMNS`, then one line per row sorted by point then
cylinder; ``point``, ``cylinder`` and ``n_events`` as integers, every other value to 9 significant
digits (``%.9g``), a missing or non-finite value as ``nan``.

Reading: the columns of :data:`REQUIRED_COLUMNS` must be present (any order, extra columns ignored);
a missing optional column reads as NaN (``n_events`` as 0), a non-numeric optional value as NaN.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from controller import model as M

__all__ = [
    "COLUMNS",
    "DRIFT_LIMITS",
    "REQUIRED_COLUMNS",
    "SweepRow",
    "SweepTable",
    "SweepTableError",
    "egr_eq1",
    "read_sweep",
    "read_table",
    "write_atomic",
    "write_table",
]


class SweepTableError(ValueError):
    """The sweep directory or table is missing, empty or malformed; one line naming the file."""


@dataclass(frozen=True)
class SweepRow:
    """One operating point x cylinder of the sweep table (columns and units in the module docstring)."""

    point: int
    cylinder: int
    set_speed_rpm: float
    set_charge_temp_K: float
    set_boost_bar: float
    set_phi: float
    set_egr: float
    set_soi_cad: float
    speed_rpm: float
    p_im_kpa: float
    p_im_drift_kpa: float
    t_im_K: float
    x_o2_im: float
    x_o2_em: float
    phi: float
    soi_cad: float
    ca50_cad: float
    ca50_std_cad: float
    ca50_drift_cad: float
    soc_cad: float
    burn_duration_cad: float
    n_events: int
    egr_true: float
    x_r_true: float
    p_ivc_bar_true: float
    t_ivc_K_true: float
    phi_true: float
    soc_true_cad: float
    ca50_true_cad: float

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SweepRow:
        """A row from a mapping holding every column (e.g. a finished point's JSON); KeyError if not."""
        return cls(**{name: values[name] for name in COLUMNS})


#: Column names of ``sweep.csv``, in file order.
COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(SweepRow))
#: Columns a table must have to be read (what the fit uses).
REQUIRED_COLUMNS: tuple[str, ...] = (
    "point", "cylinder", "speed_rpm", "p_im_kpa", "t_im_K", "x_o2_im", "x_o2_em", "phi",
    "soi_cad", "ca50_cad", "soc_cad", "t_ivc_K_true", "p_ivc_bar_true",
)  # fmt: skip
_INT_COLUMNS = frozenset({"point", "cylinder", "n_events"})
#: Steadiness columns and the drift above which a point counts as unsettled (kPa, CAD).
DRIFT_LIMITS: dict[str, float] = {"p_im_drift_kpa": 1.0, "ca50_drift_cad": 0.1}


# --------------------------------------------------------------------------------------------- write


def _fmt(column: str, value: float) -> str:
    if column in _INT_COLUMNS:
        return str(int(value))
    if not math.isfinite(value):
        return "nan"
    return format(float(value), ".9g")


def write_table(path: str | Path, rows: Iterable[SweepRow]) -> Path:
    """Write rows to ``path`` atomically (a temporary file, then a rename), in :data:`COLUMNS` order.

    Returns
    -------
    Path
        The written file.
    """
    lines = [",".join(COLUMNS)]
    for row in rows:
        lines.append(",".join(_fmt(col, v) for col, v in zip(COLUMNS, astuple(row), strict=True)))
    return write_atomic(Path(path), "\n".join(lines) + "\n")


def write_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename: never half-written."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


# --------------------------------------------------------------------------------------------- read


def _float_or_nan(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def _parse_row(path: Path, line: int, header: list[str], cells: list[str]) -> SweepRow:
    if len(cells) != len(header):
        raise SweepTableError(f"{path}: line {line}: expected {len(header)} fields, but got {len(cells)}")
    given = dict(zip(header, cells, strict=True))
    values: dict[str, Any] = {}
    for name in COLUMNS:
        if name not in given:
            values[name] = 0 if name in _INT_COLUMNS else math.nan
        elif name in REQUIRED_COLUMNS:
            try:
                values[name] = float(given[name])
            except ValueError:
                raise SweepTableError(
                    f"{path}: line {line}: column {name}: expected a number, but got {given[name]!r}"
                ) from None
        else:
            values[name] = _float_or_nan(given[name])
    if values["cylinder"] not in M.CYLINDERS:
        raise SweepTableError(f"{path}: column cylinder: expected 1..6, but got {values['cylinder']:g}")
    for name in _INT_COLUMNS:
        x = values[name]
        if not (math.isfinite(x) and x == int(x)):
            raise SweepTableError(f"{path}: line {line}: column {name}: expected an integer, but got {x!r}")
        values[name] = int(x)
    return SweepRow(**values)


def read_table(path: str | Path) -> list[SweepRow]:
    """Read and check a sweep table (rules in the module docstring; blank lines are skipped).

    Raises
    ------
    SweepTableError
        Missing or unreadable file, no header, missing required columns, no data rows, a line with
        the wrong number of fields, a non-numeric required value, a cylinder outside 1..6, or a
        non-integer point or event count; the message names the file (and the line).
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            body = list(reader)
    except FileNotFoundError:
        raise SweepTableError(f"{path}: missing") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SweepTableError(f"{path}: unreadable: {exc}") from exc
    if not header:
        raise SweepTableError(f"{path}: empty (no header line)")
    header = [h.strip() for h in header]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise SweepTableError(f"{path}: missing column(s) {', '.join(missing)}")
    body = [row for row in body if any(cell.strip() for cell in row)]
    if not body:
        raise SweepTableError(f"{path}: no data rows")
    return [_parse_row(path, i + 2, header, cells) for i, cells in enumerate(body)]


# --------------------------------------------------------------------------------------------- the fit's view


def egr_eq1(x_o2_im: float, x_o2_em: float) -> float:
    """EGR fraction from the measured O2 mass fractions by Eq. (1) with the ambient
    :data:`controller.model.X_O2_AMB` (:func:`controller.model.egr_from_o2`); NaN where Eq. (1) refuses
    the inputs (not fractions, or an exhaust fraction equal to the ambient one)."""
    try:
        return M.egr_from_o2(M.X_O2_AMB, x_o2_im, x_o2_em)
    except ValueError:
        return math.nan


@dataclass(frozen=True)
class SweepTable:
    """The sweep rows the fit uses, as arrays (one entry per point and cylinder).

    Attributes
    ----------
    point, cylinder : numpy.ndarray of int
        Design index and cylinder number (1..6).
    speed_rpm, p_im_bar, t_im_K, phi, egr : numpy.ndarray
        Measured inputs: rpm, bar absolute, K, -, EGR fraction from Eq. (1).
    soi_cad, ca50_cad, soc_cad : numpy.ndarray
        Applied SOI, measured CA50 and SOC, CAD aTDC.
    t_ivc_K, p_ivc_bar : numpy.ndarray
        True T_IVC (K) and P_IVC (bar absolute).
    unsettled : numpy.ndarray of bool
        The row's drift columns exceed :data:`DRIFT_LIMITS` (not at steady state).
    """

    point: np.ndarray
    cylinder: np.ndarray
    speed_rpm: np.ndarray
    p_im_bar: np.ndarray
    t_im_K: np.ndarray
    phi: np.ndarray
    egr: np.ndarray
    soi_cad: np.ndarray
    ca50_cad: np.ndarray
    soc_cad: np.ndarray
    t_ivc_K: np.ndarray
    p_ivc_bar: np.ndarray
    unsettled: np.ndarray

    @classmethod
    def from_rows(cls, rows: Sequence[SweepRow]) -> SweepTable:
        """All rows as arrays (none dropped); EGR by :func:`egr_eq1`, P_im converted kPa -> bar."""

        def col(name: str) -> np.ndarray:
            return np.array([getattr(r, name) for r in rows], dtype=float)

        unsettled = np.zeros(len(rows), dtype=bool)
        for name, limit in DRIFT_LIMITS.items():
            unsettled |= np.abs(col(name)) > limit
        return cls(
            point=np.array([r.point for r in rows], dtype=int),
            cylinder=np.array([r.cylinder for r in rows], dtype=int),
            speed_rpm=col("speed_rpm"),
            p_im_bar=col("p_im_kpa") / 100.0,
            t_im_K=col("t_im_K"),
            phi=col("phi"),
            egr=np.array([egr_eq1(r.x_o2_im, r.x_o2_em) for r in rows], dtype=float),
            soi_cad=col("soi_cad"),
            ca50_cad=col("ca50_cad"),
            soc_cad=col("soc_cad"),
            t_ivc_K=col("t_ivc_K_true"),
            p_ivc_bar=col("p_ivc_bar_true"),
            unsettled=unsettled,
        )

    def usable(self) -> np.ndarray:
        """Rows the fit can use: every value finite, speed, pressures, temperatures and phi positive."""
        arrays = (self.speed_rpm, self.p_im_bar, self.t_im_K, self.phi, self.egr, self.soi_cad,
                  self.ca50_cad, self.soc_cad, self.t_ivc_K, self.p_ivc_bar)  # fmt: skip
        ok = np.all(np.isfinite(np.column_stack(arrays)), axis=1)
        ok &= (self.speed_rpm > 0) & (self.p_im_bar > 0) & (self.t_im_K > 0) & (self.phi > 0)
        return ok & (self.t_ivc_K > 0) & (self.p_ivc_bar > 0)

    def subset(self, mask: np.ndarray) -> SweepTable:
        """Rows where ``mask`` is true."""
        return SweepTable(**{k: getattr(self, k)[mask] for k in self.__dataclass_fields__})

    def __len__(self) -> int:
        return int(self.point.size)


def read_sweep(sweep_dir: str | Path, min_rows_per_cylinder: int = 12) -> SweepTable:
    """The usable rows of ``sweep_dir/sweep.csv`` as the fit's arrays.

    Rows with a non-finite or non-positive input (e.g. a misfiring point, or O2 fractions Eq. (1)
    refuses) are dropped.

    Parameters
    ----------
    sweep_dir : str or Path
        Directory holding ``sweep.csv``.
    min_rows_per_cylinder : int
        Usable rows every cylinder needs (12: enough to fit Eqs. (3)-(4)).

    Raises
    ------
    SweepTableError
        Not a directory, no ``sweep.csv``, a malformed table (:func:`read_table`), or too few usable
        rows for a cylinder.
    """
    d = Path(sweep_dir)
    if not d.is_dir():
        raise SweepTableError(f"{d}: not a directory (expected a sweep directory with sweep.csv)")
    path = d / "sweep.csv"
    if not path.is_file():
        raise SweepTableError(f"{path}: missing (run `hil sweep --out {d}` first)")
    table = SweepTable.from_rows(read_table(path))
    table = table.subset(table.usable())
    for c in M.CYLINDERS:
        n = int(np.sum(table.cylinder == c))
        if n < min_rows_per_cylinder:
            raise SweepTableError(
                f"{path}: cylinder {c}: {n} usable rows, need at least {min_rows_per_cylinder} "
                "to fit Eqs. (3)-(4)"
            )
    return table
