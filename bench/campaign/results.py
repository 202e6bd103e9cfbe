"""The campaign's results table: one row per run, cylinder and phase, written as runs finish.

Layout of ``DIR``:

- ``parts/RUN_ID.parquet`` (or ``.csv``): the rows of one finished run, written atomically when it
  finishes; a run whose part exists is done (a resumed campaign skips it). A failed run has one row
  with ``status = "failed"`` and its one-line ``error`` (no score fields).
- ``results.parquet`` (or ``results.csv``): every part in run order, rewritten at the end of each
  campaign session.

Parquet needs pyarrow (the optional extra ``cluster``); without it the same tables are CSV. The
format is chosen when the directory is made (``campaign.json``) and kept on resume.
Columns: the run's parameters (:meth:`bench.campaign.spec.RunParams.columns`), ``status``, ``error``,
``wall_s``, then the score's per-phase per-cylinder fields as :func:`bench.score.score` gives them
(whatever they are) and ``whole_run_err_std`` of the cylinder.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any

__all__ = ["ResultStore", "has_pyarrow"]


def has_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every key of ``rows`` in order of first appearance."""
    out: dict[str, None] = {}
    for row in rows:
        out.update(dict.fromkeys(row))
    return list(out)


def _cell(text: str) -> Any:
    """A CSV cell back as None, int, float or str."""
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


class ResultStore:
    """The parts and the table of one campaign directory (see the module docstring).

    :param fmt: ``"parquet"`` or ``"csv"``.
    """

    def __init__(self, out_dir: Path, fmt: str) -> None:
        if fmt not in ("parquet", "csv"):
            raise ValueError(f"results format: expected parquet or csv, got {fmt!r}")
        self.out = Path(out_dir)
        self.fmt = fmt
        self.parts = self.out / "parts"

    @property
    def table_path(self) -> Path:
        return self.out / f"results.{self.fmt}"

    def done_ids(self) -> set[str]:
        """Run ids with a part (finished, failed ones included)."""
        if not self.parts.is_dir():
            return set()
        return {p.stem for p in self.parts.glob(f"*.{self.fmt}")}

    def failed_ids(self) -> set[str]:
        """Run ids whose part records a failure."""
        return {row["run_id"] for row in self.read_all() if row.get("status") == "failed"}

    def write(self, run_id: str, rows: list[dict[str, Any]]) -> Path:
        """Write one run's rows atomically (a temporary file renamed into place)."""
        self.parts.mkdir(parents=True, exist_ok=True)
        path = self.parts / f"{run_id}.{self.fmt}"
        tmp = path.with_name(f".{path.name}.tmp")
        self._write_table(tmp, rows)
        os.replace(tmp, path)
        return path

    def _write_table(self, path: Path, rows: list[dict[str, Any]]) -> None:
        columns = _columns(rows)
        if self.fmt == "parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.table({c: [_plain(r.get(c)) for r in rows] for c in columns})
            pq.write_table(table, path)
            return
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: "" if row.get(c) is None else row.get(c) for c in columns})
        path.write_text(buf.getvalue(), encoding="utf-8")

    def _read_part(self, path: Path) -> list[dict[str, Any]]:
        if self.fmt == "parquet":
            import pyarrow.parquet as pq

            return pq.read_table(path).to_pylist()
        with path.open(encoding="utf-8", newline="") as f:
            return [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(f)]

    def read_all(self) -> list[dict[str, Any]]:
        """Every row of every part, in run order (then phase, then cylinder); missing columns None."""
        rows: list[dict[str, Any]] = []
        if self.parts.is_dir():
            for path in sorted(self.parts.glob(f"*.{self.fmt}")):
                rows.extend(self._read_part(path))
        columns = _columns(rows)
        rows = [{c: row.get(c) for c in columns} for row in rows]
        rows.sort(key=lambda r: (r.get("run") or 0, r.get("phase") or 0, r.get("cylinder") or 0))
        return rows

    def consolidate(self) -> Path:
        """Write ``results.<fmt>`` from the parts; its path."""
        rows = self.read_all()
        tmp = self.table_path.with_name(f".{self.table_path.name}.tmp")
        self._write_table(tmp, rows)
        os.replace(tmp, self.table_path)
        return self.table_path


def _plain(value: Any) -> Any:
    """NaN/inf as None (Parquet null), so a column's type does not depend on a value."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
