"""Scoring and plots on synthetic logs with known answers (written with python-can, read back)."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import can
import numpy as np
import pytest

from bench.metrics import overshoot_of, settle_index
from bench.plots import plot_run
from bench.score import load_run, score, write_metrics
from dbc import Codec

FIRING_ORDER = (1, 5, 3, 6, 2, 4)
CYCLE_S = 0.1  # 1200 rpm, four-stroke

# Errors (CAD) from the activation cycle (3) on, in phase 0 (ref 8) and phase 1 (ref 10).
TAIL = [-0.05, 0.07] * 40
CYL1_P0 = [3.0, 2.0, 0.5, 1.5, 0.8, 0.2, 0.1]  # settles at index 4, overshoot 1.5
CYL1_P1 = [-2.0, -1.2, -0.5, 0.9, 1.1, 0.3]  # settles at index 5, overshoot 1.1
CYL5_P0 = [1.5, 1.2, 0.4]  # settles at index 2, overshoot 0.4
OTHER_P1 = [-2.0]  # settles at index 1, overshoot 0.0 (the zero tail)


class LogBuilder:
    """Frames of one synthetic log, sent by its own :class:`Codec` (fills CRC and Counter)."""

    def __init__(self) -> None:
        self.codec = Codec()
        self.frames: list[can.Message] = []

    def add(self, name: str, t: float, **signals: float) -> can.Message:
        msg = self.codec.encode(name, signals, timestamp=t)
        self.frames.append(msg)
        return msg

    def bench(self, t: float, phase: int, ref: float) -> can.Message:
        return self.add("BENCH_CMD", t, RunState=1, Phase=phase, CA50Ref=ref, BoostTarget=2.0, EgrTarget=0.25)

    def combustion(
        self,
        t: float,
        cyl: int,
        cycle: int,
        ca50: float,
        *,
        valid: int = 1,
        source: int = 0,
        soi: float = -5.0,
    ) -> can.Message:
        return self.add(
            "COMBUSTION",
            t,
            Cylinder=cyl,
            Cycle=cycle % 65536,
            CA50=ca50,
            SOI=soi,
            CA50Valid=valid,
            SoiSource=source,
        )

    def airpath(self, t: float, pim_kpa: float) -> can.Message:
        return self.add(
            "AIRPATH",
            t,
            IntakeManifoldPressure=pim_kpa,
            IntakeManifoldTemp=300.0,
            IntakeO2Fraction=0.2,
            ExhaustO2Fraction=0.1,
            EquivalenceRatio=0.7,
        )

    def write(self, path: Path) -> Path:
        with can.Logger(str(path)) as logger:
            for msg in sorted(self.frames, key=lambda m: m.timestamp):
                logger.on_message_received(msg)
        return path


def _event_time(cycle: int, slot: int, t0: float = 0.0) -> float:
    return t0 + 0.005 + (cycle - 1) * CYCLE_S + slot * CYCLE_S / 6


def _err(seq: Sequence[float], k: int, pad: float | None) -> float:
    """k-th error of a sequence continued by the alternating tail (or by ``pad``)."""
    if k < len(seq):
        return seq[k]
    return TAIL[k % 2] if pad is None else pad


def build_run(
    *,
    n_cycles: int = 80,
    change_cycle: int | None = 41,
    bench: bool = True,
    first_cycle: int = 1,
    t0: float = 1000.0,
    extra: Callable[[LogBuilder, can.Message, int, int], None] | None = None,
) -> LogBuilder:
    """Cycle 1 unfired, cycle 2 fired on the start-up base map, controller active from cycle 3.

    Cylinder 1 follows CYL1_P0 / CYL1_P1 then the alternating tail, and is unfuelled in cycle 12
    (with a garbage CA50 that must be ignored); cylinder 5 follows CYL5_P0 then 0; the others are
    0 in phase 0 and OTHER_P1 then 0 in phase 1. The phase changes (ref 8 -> 10) at ``change_cycle``.
    """
    log = LogBuilder()
    k_phase = {c: 0 for c in FIRING_ORDER}
    for n in range(1, n_cycles + 1):
        cycle = first_cycle + n - 1
        phase = 1 if change_cycle is not None and n >= change_cycle else 0
        ref = 10.0 if phase else 8.0
        t_cycle = t0 + (n - 1) * CYCLE_S
        if bench:
            log.bench(t_cycle, phase, ref)
        for j in range(5):
            log.airpath(t_cycle + 0.002 + 0.02 * j, 150.0 + 50.0 * phase)
        if change_cycle is not None and n == change_cycle:
            k_phase = {c: 0 for c in FIRING_ORDER}
        for slot, cyl in enumerate(FIRING_ORDER):
            t = _event_time(n, slot, t0)
            if n == 1:
                msg = log.combustion(t, cyl, cycle, 0.0, valid=0, source=3)
            elif n == 2:
                msg = log.combustion(t, cyl, cycle, ref + 6.0, source=4)
            elif cyl == 1 and n == 12:
                msg = log.combustion(t, cyl, cycle, 30.0, valid=0, source=3)
            else:
                k = k_phase[cyl]
                k_phase[cyl] += 1
                if cyl == 1:
                    e = _err(CYL1_P1 if phase else CYL1_P0, k, None)
                elif cyl == 5 and not phase:
                    e = _err(CYL5_P0, k, 0.0)
                else:
                    e = _err(OTHER_P1 if phase else [], k, 0.0)
                msg = log.combustion(t, cyl, cycle, ref + e)
            if extra is not None:
                extra(log, msg, cyl, n)
    return log


def _expected_cyl1_errors() -> list[float]:
    """Cylinder 1's controlled fired errors over the whole default run (80 cycles, change at 41)."""
    p0 = [_err(CYL1_P0, k, None) for k in range(40 - 2 - 1)]  # cycles 3..40 minus the unfuelled 12
    p1 = [_err(CYL1_P1, k, None) for k in range(40)]
    return p0 + p1


def _row(doc: dict, phase: int, cyl: int) -> dict:
    (row,) = [r for r in doc["rows"] if r["phase"] == phase and r["cylinder"] == cyl]
    return row


@pytest.fixture(scope="module")
def main_doc(tmp_path_factory: pytest.TempPathFactory) -> dict:
    path = build_run().write(tmp_path_factory.mktemp("main") / "run.blf")
    return score(load_run(path), "case2", "adaptive")


def test_settle_index_and_overshoot_on_known_sequences() -> None:
    err = np.array([3, 2, 0.5, 1.5, 0.8, 0.2, 0.1, 0.1])
    assert settle_index(err) == 4
    assert overshoot_of(err) == pytest.approx(1.5)
    assert settle_index(np.array([0.5, -1.0, 0.2])) == 0  # exactly 1 CAD is inside the band
    assert settle_index(np.array([0.5, 0.2, 1.01])) is None
    assert overshoot_of(np.array([2.0, -3.0, 1.5])) == 0.0


def test_settle_band_and_overshoot_per_phase(main_doc: dict) -> None:
    r10 = _row(main_doc, 0, 1)
    assert r10["settle_cycles"] == 4
    assert r10["overshoot"] == pytest.approx(1.5, abs=1e-6)
    assert r10["ss_err_min"] == pytest.approx(-0.05, abs=1e-6)
    assert r10["ss_err_max"] == pytest.approx(0.07, abs=1e-6)
    assert r10["err_mean"] == pytest.approx(0.01, abs=1e-6)
    assert r10["err_std"] == pytest.approx(0.06, abs=1e-6)
    r11 = _row(main_doc, 1, 1)
    assert r11["settle_cycles"] == 5
    assert r11["overshoot"] == pytest.approx(1.1, abs=1e-6)
    assert (r11["ss_err_min"], r11["ss_err_max"]) == (
        pytest.approx(-0.05, abs=1e-6),
        pytest.approx(0.07, abs=1e-6),
    )
    r50 = _row(main_doc, 0, 5)
    assert r50["settle_cycles"] == 2
    assert r50["overshoot"] == pytest.approx(0.4, abs=1e-6)
    for cyl in (2, 3, 4, 6):
        assert _row(main_doc, 0, cyl)["settle_cycles"] == 0
        assert _row(main_doc, 1, cyl)["settle_cycles"] == 1
        assert _row(main_doc, 1, cyl)["overshoot"] == pytest.approx(0.0, abs=1e-6)
        assert _row(main_doc, 0, cyl)["ss_err_max"] == pytest.approx(0.0, abs=1e-6)


def test_tight_bands_iae_and_peak_per_phase_from_the_log(main_doc: dict) -> None:
    """Cylinder 1, phase 0: 3.0, 2.0, 0.5, 1.5, 0.8, 0.2, 0.1, then -0.05/0.07 alternating."""
    r10 = _row(main_doc, 0, 1)
    assert (r10["settle_cycles"], r10["settle_cycles_0p5"], r10["settle_cycles_0p1"]) == (4, 5, 6)
    assert r10["peak_err"] == pytest.approx(3.0, abs=1e-6)
    n_tail = 37 - len(CYL1_P0)  # cycles 3..40 without the unfuelled cycle 12
    tail = sum(abs(_err(CYL1_P0, k, None)) for k in range(len(CYL1_P0), len(CYL1_P0) + n_tail))
    assert r10["iae"] == pytest.approx(sum(map(abs, CYL1_P0)) + tail, abs=1e-4)
    r11 = _row(main_doc, 1, 1)  # -2.0, -1.2, -0.5, 0.9, 1.1, 0.3, then the tail
    assert (r11["settle_cycles"], r11["settle_cycles_0p5"], r11["settle_cycles_0p1"]) == (5, 5, 6)
    assert r11["peak_err"] == pytest.approx(2.0, abs=1e-6)
    p0, p1 = main_doc["summary"]["phases"]
    assert (p0["settle_cycles_0p5_max"], p0["settle_cycles_0p1_max"]) == (5, 6)
    assert (p1["settle_cycles_0p5_max"], p1["settle_cycles_0p1_max"]) == (5, 6)
    assert p0["peak_err_max"] == pytest.approx(3.0, abs=1e-6)
    assert p1["iae_max"] == pytest.approx(r11["iae"], abs=1e-6)


def test_summary_per_phase_and_whole_run_std(main_doc: dict) -> None:
    p0, p1 = main_doc["summary"]["phases"]
    assert (p0["phase"], p1["phase"]) == (0, 1)
    assert (p0["settle_cycles_max"], p1["settle_cycles_max"]) == (4, 5)
    assert p0["ss_err_min"] == pytest.approx(-0.05, abs=1e-6)
    assert p0["ss_err_max"] == pytest.approx(0.07, abs=1e-6)
    assert p1["ca50_ref"] == pytest.approx(10.0)
    assert p1["start_s"] == pytest.approx(_event_time(41, 0) - 0.0, abs=1e-6)
    std = main_doc["summary"]["whole_run_err_std"]
    assert set(std) == {"1", "2", "3", "4", "5", "6"}
    assert std["1"] == pytest.approx(float(np.std(_expected_cyl1_errors())), abs=1e-6)
    frames = main_doc["summary"]["frames"]
    assert frames["per_message"] == {"AIRPATH": 400, "BENCH_CMD": 80, "COMBUSTION": 480}
    assert frames["total"] == 960
    assert frames["unknown"] == 0 and frames["e2e_rejected"] == {}


def test_phase_detection_and_arrays(tmp_path: Path) -> None:
    run = load_run(build_run().write(tmp_path / "run.blf"))
    c1 = run.cylinders[1]
    assert run.phases() == [0, 1]
    assert c1.time_s[0] == pytest.approx(0.005, abs=1e-6)  # first frame (BENCH_CMD at t0) is time 0
    first_p1 = int(np.flatnonzero(c1.phase == 1)[0])
    assert c1.cycle[first_p1] == 41
    assert c1.ca50_ref[first_p1] == pytest.approx(10.0) and c1.ca50_ref[first_p1 - 1] == pytest.approx(8.0)
    assert list(c1.fired[:2]) == [False, True] and not c1.fired[11]
    assert np.isnan(c1.ca50[11]) and np.isnan(c1.ca50[0])
    assert c1.activation_index() == 2
    assert list(c1.soi_source[:3]) == [3, 4, 0]
    assert run.pim_bar[0] == pytest.approx(1.5)


def test_unfired_cycles_ignored(tmp_path: Path, main_doc: dict) -> None:
    """An unfired event with a wild CA50 in the settled tail changes nothing."""

    def unfired_extra(log: LogBuilder, msg: can.Message, cyl: int, n: int) -> None:
        if cyl == 2 and n in (20, 60):
            log.combustion(msg.timestamp + 0.001, cyl, n, 99.0, valid=0, source=3)

    doc = score(load_run(build_run(extra=unfired_extra).write(tmp_path / "run.blf")), "case2", "adaptive")
    assert doc["rows"] == main_doc["rows"]


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log", ".csv"])
def test_formats_give_the_same_scores(tmp_path: Path, suffix: str, main_doc: dict) -> None:
    doc = score(load_run(build_run().write(tmp_path / f"run{suffix}")), "case2", "adaptive")
    for ours, ref in zip(doc["rows"], main_doc["rows"], strict=True):
        assert ours["settle_cycles"] == ref["settle_cycles"]
        assert ours["overshoot"] == pytest.approx(ref["overshoot"], abs=1e-6)
        assert ours["ss_err_min"] == pytest.approx(ref["ss_err_min"], abs=1e-6)
        assert ours["ss_err_max"] == pytest.approx(ref["ss_err_max"], abs=1e-6)


def test_e2e_corrupted_and_foreign_frames_dropped_and_counted(tmp_path: Path, main_doc: dict) -> None:
    def corrupt(log: LogBuilder, msg: can.Message, cyl: int, n: int) -> None:
        if cyl == 1 and n in (5, 30, 70):  # a corrupted copy (bad CRC) before the real frame...
            bad = bytearray(msg.data)
            bad[4] ^= 0xFF
            log.frames.append(
                can.Message(
                    arbitration_id=msg.arbitration_id,
                    is_extended_id=True,
                    data=bad,
                    timestamp=msg.timestamp - 0.0005,
                )
            )
        if cyl == 6 and n in (10, 50):  # ...and a replayed copy (repeated counter) after it
            log.frames.append(
                can.Message(
                    arbitration_id=msg.arbitration_id,
                    is_extended_id=True,
                    data=bytes(msg.data),
                    timestamp=msg.timestamp + 0.0005,
                )
            )
        if cyl == 4 and n == 15:
            log.frames.append(
                can.Message(
                    arbitration_id=0x123,
                    is_extended_id=False,
                    data=b"\x01\x02",
                    timestamp=msg.timestamp + 0.0001,
                )
            )
            log.frames.append(
                can.Message(
                    arbitration_id=0x18FFAA55,
                    is_extended_id=True,
                    data=bytes(8),
                    timestamp=msg.timestamp + 0.0002,
                )
            )
            airpath_id = log.codec.spec("AIRPATH").frame_id
            log.frames.append(
                can.Message(
                    arbitration_id=airpath_id,
                    is_extended_id=True,
                    data=bytes(4),
                    timestamp=msg.timestamp + 0.0003,
                )
            )

    doc = score(load_run(build_run(extra=corrupt).write(tmp_path / "run.blf")), "case2", "adaptive")
    assert doc["rows"] == main_doc["rows"]
    frames = doc["summary"]["frames"]
    assert frames["e2e_rejected"] == {"crc": 3, "counter_repeat": 2}
    assert frames["unknown"] == 2
    assert frames["decode_errors"] == 1
    assert frames["total"] == 960 + 8
    assert frames["per_message"]["COMBUSTION"] == 480


def test_cycle_counter_unwraps_at_65536(tmp_path: Path) -> None:
    run = load_run(build_run(n_cycles=20, change_cycle=None, first_cycle=65530).write(tmp_path / "run.blf"))
    cycles = run.cylinders[3].cycle
    assert list(cycles) == list(range(65530, 65550))
    assert np.all(np.diff(run.cylinders[1].cycle) == 1)


def test_log_without_bench_cmd_uses_default_ref(tmp_path: Path) -> None:
    path = build_run(n_cycles=40, change_cycle=None, bench=False).write(tmp_path / "run.asc")
    run = load_run(path)
    assert run.bench_time_s.size == 0
    assert np.all(run.cylinders[2].ca50_ref == 8.0)
    doc = score(run, "case1", "feedforward")
    assert [p["phase"] for p in doc["summary"]["phases"]] == [0]
    assert _row(doc, 0, 1)["settle_cycles"] == 4
    shifted = score(load_run(path, ref_default=9.0), "case1", "feedforward")
    assert _row(shifted, 0, 2)["ss_err_min"] == pytest.approx(-1.0, abs=1e-6)
    assert _row(shifted, 0, 2)["settle_cycles"] == 0


def test_never_settling_cylinder_is_null(tmp_path: Path) -> None:
    log = LogBuilder()
    for n in range(1, 31):
        log.bench(n * CYCLE_S, 0, 8.0)
        e = 3.0 if n % 7 else 0.2  # mostly outside the band, last cycle outside
        log.combustion(n * CYCLE_S + 0.01, 1, n, 8.0 + e)
    doc = score(load_run(log.write(tmp_path / "run.log")), "x", "adaptive")
    row = _row(doc, 0, 1)
    assert row["settle_cycles"] is None
    assert row["overshoot"] == pytest.approx(3.0, abs=1e-6)  # from the first in-band cycle (n=7) on
    assert doc["summary"]["phases"][0]["settle_cycles_max"] is None
    assert row["ss_err_max"] == pytest.approx(3.0, abs=1e-6)


def test_metrics_json_schema(tmp_path: Path, main_doc: dict) -> None:
    doc = json.loads(write_metrics(main_doc, tmp_path / "out").read_text())
    assert set(doc) == {"scenario", "law", "rows", "summary"}
    assert (doc["scenario"], doc["law"]) == ("case2", "adaptive")
    assert len(doc["rows"]) == 12
    for row in doc["rows"]:
        assert set(row) == {
            "phase",
            "cylinder",
            "settle_cycles",
            "ss_err_min",
            "ss_err_max",
            "overshoot",
            "err_mean",
            "err_std",
            "settle_cycles_0p5",
            "settle_cycles_0p1",
            "iae",
            "peak_err",
        }
        assert isinstance(row["phase"], int) and isinstance(row["cylinder"], int)
        for key in ("ss_err_min", "ss_err_max", "overshoot", "err_mean", "err_std", "iae", "peak_err"):
            assert row[key] == round(row[key], 4)
    assert set(doc["summary"]) >= {"phases", "whole_run_err_std", "frames", "band_cad", "tight_bands_cad"}
    assert doc["summary"]["tight_bands_cad"] == [0.5, 0.1]
    for phase in doc["summary"]["phases"]:
        assert set(phase) == {
            "phase", "settle_cycles_max", "settle_cycles_0p5_max", "settle_cycles_0p1_max", "ss_err_min",
            "ss_err_max", "overshoot_min", "overshoot_max", "err_mean_min", "err_mean_max", "iae_max",
            "peak_err_max", "err_std_max", "start_s", "end_s", "ca50_ref",
        }  # fmt: skip
    assert set(doc["summary"]["frames"]) == {
        "total",
        "per_message",
        "unknown",
        "decode_errors",
        "non_data",
        "e2e_rejected",
    }


def test_write_metrics_never_writes_nan(tmp_path: Path) -> None:
    doc = {
        "scenario": "s",
        "law": "pid",
        "rows": [{"ss_err_min": float("nan"), "overshoot": 1.234567}],
        "summary": {"x": float("inf")},
    }
    text = write_metrics(doc, tmp_path).read_text()
    assert "NaN" not in text and "Infinity" not in text
    loaded = json.loads(text)
    assert loaded["rows"][0] == {"ss_err_min": None, "overshoot": 1.2346}
    assert loaded["summary"]["x"] is None


def test_plots_written(tmp_path: Path) -> None:
    log = build_run(n_cycles=30, change_cycle=20)
    for n in range(3, 31):
        t = _event_time(n, 0, 1000.0)
        log.add(
            "SIM_TRUTH", t + 0.0001, Page=0, Cylinder=1, EGR=0.25, ResidualFraction=0.06, PIVC=2.0, TIVC=350.0
        )
        log.add("SIM_TRUTH", t + 0.0002, Page=1, Cylinder=1, SOC=-2.0 + 0.01 * n, CA50=8.0,
                EquivalenceRatio=0.7, EngineSpeed=1200.0)  # fmt: skip
        log.add("SOI_CMD", t + 0.0003, Cylinder=1, Cycle=n + 1, SOI=-6.0, Mode=1)
        log.add(
            "CTRL_STATUS", t + 0.0004, Cylinder=1, Mode=1, X1Hat=0.001, X2Hat=2.1, Faults=0, Counter=n % 16
        )
    run = load_run(log.write(tmp_path / "run.blf"))
    assert run.truth[1].x1.size == 28 and run.states[1].x2hat[0] == pytest.approx(2.1)
    assert run.truth[1].cycle[0] == 3
    paths = plot_run(run, tmp_path / "plots")
    assert sorted(p.name for p in paths) == [
        "ca50.png",
        "error.png",
        "pim.png",
        "soi_cyl1.png",
        "states_cyl1.png",
    ]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 1000


def test_plots_skipped_without_data(tmp_path: Path) -> None:
    log = LogBuilder()
    log.bench(0.0, 0, 8.0)
    assert plot_run(load_run(log.write(tmp_path / "run.blf")), tmp_path / "plots") == []
    run = load_run(build_run(n_cycles=10, change_cycle=None).write(tmp_path / "run2.blf"))
    assert sorted(p.name for p in plot_run(run, tmp_path / "plots2")) == [
        "ca50.png",
        "error.png",
        "pim.png",
        "soi_cyl1.png",
    ]


def test_truth_of_unfired_events_is_not_plotted_as_states(tmp_path: Path) -> None:
    log = build_run(n_cycles=6, change_cycle=5)
    for n in (1, 2, 3):
        t = _event_time(n, 0, 1000.0)
        no_value = n == 1  # cycle 1 is unfuelled: the no-value SOC and CA50, phi 0
        log.add("SIM_TRUTH", t + 0.0002, Page=1, Cylinder=1, SOC=455.35 if no_value else -2.0,
                CA50=455.35 if no_value else 8.0, EquivalenceRatio=0.0 if no_value else 0.7,
                EngineSpeed=1200.0)  # fmt: skip
    run = load_run(log.write(tmp_path / "run.blf"))
    assert run.truth[1].cycle.tolist() == [2, 3] and run.truth[1].ca50.tolist() == [8.0, 8.0]
    assert np.isfinite(run.truth[1].x1).all() and np.isfinite(run.truth[1].x2).all()


def _truth_log(soi: float, soc: float, ca50: float, phi: float, speed: float) -> LogBuilder:
    """One fired event of cylinder 2 (COMBUSTION then SIM_TRUTH pages 0 and 1), after one truth page
    that comes before any COMBUSTION of the cylinder."""
    log = LogBuilder()
    log.add("SIM_TRUTH", 0.9, Page=1, Cylinder=2, SOC=soc, CA50=ca50, EquivalenceRatio=phi, EngineSpeed=speed)
    log.combustion(1.0, 2, 7, ca50 + 0.3, soi=soi)  # the analyser's CA50 differs from the truth
    log.add("SIM_TRUTH", 1.0001, Page=0, Cylinder=2, EGR=0.25, ResidualFraction=0.06, PIVC=2.0, TIVC=350.0)
    log.add("SIM_TRUTH", 1.0002, Page=1, Cylinder=2, SOC=soc, CA50=ca50, EquivalenceRatio=phi,
            EngineSpeed=speed)  # fmt: skip
    return log


def test_true_states_are_formed_in_the_controller_models_coordinates(tmp_path: Path) -> None:
    """SIM_TRUTH is physical truth; x1 = (SOC - SOI)/alpha, x2 = (CA50 - SOC)/beta with the model's
    c12, c17 (Eqs. 17, 18), so CA50 = SOI + alpha x1 + beta x2 (Eq. 14) holds in every model's own
    coordinates, and the coordinates follow the model."""
    from controller.model import MODELS_DIR, alpha, beta, load_model

    soi, soc, ca50, phi, n_rpm = -4.5, -1.25, 7.75, 0.65, 1350.0
    path = _truth_log(soi, soc, ca50, phi, n_rpm).write(tmp_path / "run.blf")
    runs = {}
    for name in ("paper.yaml", "default.yaml"):
        model = load_model(MODELS_DIR / name)
        run = load_run(path, model=model)
        tr = run.truth[2]
        assert run.truth_model == model.source
        assert tr.cycle.tolist() == [-1, 7] and np.isnan(tr.soi[0]) and np.isnan(tr.x1[0])  # no SOI yet
        assert (tr.soi[1], tr.soc[1], tr.ca50[1]) == (soi, soc, ca50)
        assert tr.phi[1] == pytest.approx(phi, abs=2.5e-4) and tr.speed_rpm[1] == n_rpm
        a, b = alpha(n_rpm, tr.phi[1], model), beta(tr.phi[1], model)
        assert tr.x1[1] == pytest.approx((soc - soi) / a, rel=1e-12)
        assert tr.x2[1] == pytest.approx((ca50 - soc) / b, rel=1e-12)
        assert soi + a * tr.x1[1] + b * tr.x2[1] == pytest.approx(ca50, abs=1e-9)
        runs[name] = tr
    # the paper's c12 = 0.0756, c17 = 0.628 vs the calibrated model's: different coordinates
    assert runs["paper.yaml"].x2[1] != pytest.approx(runs["default.yaml"].x2[1], rel=1e-2)
    assert load_run(path).truth_model == load_model(None).source  # default: the controller's default
