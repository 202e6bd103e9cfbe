"""transport.logfile: every log opens in one place, stamped at the wall clock, in any python-can format
(MF4 with asammdf); the readers (bench.buslog, asammdf, can-utils) see ordinary timestamps."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import time
from pathlib import Path

import can
import pytest

from bench.buslog import decode_frames, read_log, relative_time
from dbc import Codec
from transport import BusConfigError, check_log_file, open_log

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "maxxforce13.dbc"
HAS_ASAMMDF = importlib.util.find_spec("asammdf") is not None
#: ``make test-mf4`` (HIL_REQUIRE_MF4=1) runs these where asammdf is installed: there they must not skip
needs_asammdf = pytest.mark.skipif(
    not HAS_ASAMMDF and os.environ.get("HIL_REQUIRE_MF4") != "1",
    reason="asammdf (the extra mf4) is not installed",
)


def _engine_frames(codec: Codec, n_cycles: int = 5) -> list[can.Message]:
    """COMBUSTION frames of six cylinders at 1200 rpm (20 ms per cylinder), simulated time from 0 s."""
    frames = []
    for k in range(6 * n_cycles):
        values = dict(Cylinder=k % 6 + 1, Cycle=k // 6, CA50=7.0 + 0.01 * k, SOI=-5.0, CA50Valid=1,
                      SoiSource=0)  # fmt: skip
        frames.append(codec.encode("COMBUSTION", values, timestamp=0.02 * k))
    return frames


def _write(path: Path, frames: list[can.Message], clock: str = "sim"):
    log = open_log(path, clock=clock)  # type: ignore[arg-type]
    for msg in frames:
        log.on_message_received(msg)
    log.stop()
    return log


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log", ".csv", ".trc"])
def test_a_simulated_time_log_starts_at_the_wall_clock_and_keeps_the_simulated_spacing(
    codec: Codec, tmp_path: Path, suffix: str
) -> None:
    frames = _engine_frames(codec)
    before = time.time()
    log = _write(tmp_path / f"run{suffix}", frames)
    reader = can.ASCReader(log.path, relative_timestamp=False) if suffix == ".asc" else read_log(log.path)
    stamps = [m.timestamp for m in reader]  # (python-can reads ASC relative to its header's date by default)
    assert before - 1.0 <= stamps[0] <= time.time() + 1.0  # an ordinary date, not 1970
    # BLF keeps its start in ms; python-can's ASC header drops the leading zeros of the ms (.064 -> .64)
    assert stamps[0] == pytest.approx(log.start_unix_s, abs=1.0 if suffix == ".asc" else 1e-3)
    spacing_s = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert spacing_s == pytest.approx([0.02] * len(spacing_s), abs=2e-6)


def test_the_frames_a_node_holds_are_not_changed_by_logging_them(codec: Codec, tmp_path: Path) -> None:
    frames = _engine_frames(codec, 1)
    _write(tmp_path / "run.blf", frames)
    assert [m.timestamp for m in frames] == pytest.approx([0.02 * k for k in range(6)])


def test_a_wall_clock_log_writes_the_timestamps_it_is_given(codec: Codec, tmp_path: Path) -> None:
    now = time.time()
    frames = [codec.encode("COMBUSTION", dict(Cylinder=1, Cycle=0, CA50=8.0, SOI=-5.0, CA50Valid=1,
                                              SoiSource=0), timestamp=now + 0.5)]  # fmt: skip
    log = _write(tmp_path / "ctrl.log", frames, clock="wall")
    assert [m.timestamp for m in read_log(log.path)] == pytest.approx([now + 0.5], abs=1e-6)


def test_the_log_start_for_a_run_summary_is_unix_seconds_and_utc(codec: Codec, tmp_path: Path) -> None:
    log = open_log(tmp_path / "run.blf", start_unix_s=1_765_800_000.25)
    log.stop()
    assert log.describe() == {
        "file": str(tmp_path / "run.blf"), "start_unix_s": 1_765_800_000.25,
        "start_utc": "2025-12-15T12:00:00.250000+00:00", "clock": "sim",
    }  # fmt: skip


def test_relative_time_puts_the_first_frame_at_0_s(codec: Codec, tmp_path: Path) -> None:
    log = _write(tmp_path / "run.blf", _engine_frames(codec, 1))
    assert [m.timestamp for m in relative_time(read_log(log.path))] == pytest.approx(
        [0.02 * k for k in range(6)], abs=2e-6
    )


def test_an_unknown_log_extension_is_a_one_line_error_naming_the_allowed_ones(tmp_path: Path) -> None:
    with pytest.raises(BusConfigError, match=r"--log: expected a file ending in one of .asc, .blf, .*\.mf4"):
        check_log_file(str(tmp_path / "run.xyz"))


def test_an_mf4_log_without_asammdf_names_the_extra_to_install(tmp_path: Path, monkeypatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "asammdf" else real(n, *a))
    with pytest.raises(BusConfigError) as err:
        check_log_file(str(tmp_path / "run.mf4"))
    assert str(err.value) == (
        f"--log {tmp_path / 'run.mf4'}: MF4 logs need asammdf, the extra 'mf4': "
        "pip install 'maxxforce-hil[mf4]'"
    )


def test_a_node_given_an_mf4_log_without_asammdf_exits_2_with_that_line(tmp_path: Path) -> None:
    code = (
        "import sys, importlib.util as u; real = u.find_spec; "
        "u.find_spec = lambda n, *a: None if n == 'asammdf' else real(n, *a); "
        "import controller.__main__ as c; sys.exit(c.main(sys.argv[1:]))"
    )
    proc = subprocess.run(
        [str(Path(__import__("sys").executable)), "-c", code, "--log", str(tmp_path / "run.mf4")],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"error: --log {tmp_path / 'run.mf4'}: MF4 logs need asammdf, the extra 'mf4': "
        "pip install 'maxxforce-hil[mf4]'"
    ]


@needs_asammdf
def test_an_mf4_log_reads_back_through_the_bench_decoder_frame_for_frame(codec: Codec, tmp_path) -> None:
    frames = _engine_frames(codec)
    log = _write(tmp_path / "run.mf4", frames)
    back = list(read_log(log.path))
    written = [(f.arbitration_id, bytes(f.data)) for f in frames]
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == written
    assert back[0].timestamp == pytest.approx(log.start_unix_s, abs=0.05)
    decoded = [d.signals["CA50"] for d in decode_frames(back, codec)]
    assert decoded == pytest.approx([7.0 + 0.01 * k for k in range(30)])


@needs_asammdf
def test_asammdf_extracts_the_same_signals_from_an_mf4_log_with_our_dbc(codec: Codec, tmp_path: Path) -> None:
    from asammdf import MDF

    log = _write(tmp_path / "run.mf4", _engine_frames(codec))
    with MDF(str(log.path)) as mdf:
        signals = mdf.extract_bus_logging({"CAN": [(str(DBC), 0)]})
        group = next(i for i, g in enumerate(signals.groups) if " COMBUSTION " in g.channel_group.comment)
        ca50 = signals.get("CA50", group=group)
        cylinder = signals.get("Cylinder", group=group)
        start = mdf.header.start_time.timestamp()
    decoded = decode_frames(read_log(log.path), codec)
    ours = [(d.signals["Cylinder"], d.signals["CA50"], d.timestamp) for d in decoded]
    assert list(cylinder.samples) == [c for c, _, _ in ours]
    assert list(ca50.samples) == pytest.approx([v for _, v, _ in ours])
    assert list(ca50.timestamps + start) == pytest.approx([t for _, _, t in ours], abs=1e-6)


@pytest.mark.skipif(shutil.which("log2asc") is None, reason="can-utils' log2asc is not installed")
def test_can_utils_log2asc_writes_its_header_once_for_a_simulated_time_log(codec: Codec, tmp_path) -> None:
    log = _write(tmp_path / "run.log", _engine_frames(codec, 20))  # 2.4 s of frames, 120 in the first second
    asc = tmp_path / "run.asc"
    subprocess.run(["log2asc", "-I", str(log.path), "-O", str(asc), "can0"], check=True, timeout=30)
    lines = asc.read_text().splitlines()
    assert sum(line.startswith("date ") for line in lines) == 1
    assert sum(line.startswith("base hex") for line in lines) == 1
