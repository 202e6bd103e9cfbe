"""The plant as the bus shows it (issue 13's "done when"), from in-process lockstep runs of the paper's
cases: per-cylinder residual and T_IVC differ, the intake O2 reading lags the true EGR change, IMEP and
peak pressure stay plausible."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from bench.buslog import decode_frames, read_log, relative_time
from bench.run import run_scenario
from bench.score import load_run

REPO = Path(__file__).resolve().parents[2]


def _run(tmp_path_factory: pytest.TempPathFactory, case: str, law: str) -> Path:
    out = tmp_path_factory.mktemp(f"{case}-{law}")
    return run_scenario(REPO / "scenarios" / f"{case}.yaml", law, out, in_process=True).log


@pytest.fixture(scope="module")
def case2_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(tmp_path_factory, "case2", "adaptive")


@pytest.fixture(scope="module")
def case4_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(tmp_path_factory, "case4", "adaptive")


def _truth_page0(log: Path, t_from_s: float, t_to_s: float) -> dict[int, list[dict[str, float]]]:
    rows: dict[int, list[dict[str, float]]] = defaultdict(list)
    for frame in decode_frames(relative_time(read_log(log)), names={"SIM_TRUTH"}):
        s = frame.signals
        if s["Page"] == 0 and t_from_s <= frame.timestamp <= t_to_s:
            rows[int(s["Cylinder"])].append(s)
    return rows


def test_case2_residual_fraction_differs_between_cylinders(case2_log: Path) -> None:
    rows = _truth_page0(case2_log, 3.0, 5.0)
    mean_xr = [sum(r["ResidualFraction"] for r in rows[c]) / len(rows[c]) for c in range(1, 7)]
    assert max(mean_xr) - min(mean_xr) >= 0.001  # five resolution steps of the frame (0.0002)
    assert all(0.02 <= x <= 0.12 for x in mean_xr)


def test_case2_t_ivc_differs_between_cylinders(case2_log: Path) -> None:
    rows = _truth_page0(case2_log, 3.0, 5.0)
    mean_t = [sum(r["TIVC"] for r in rows[c]) / len(rows[c]) for c in range(1, 7)]
    assert max(mean_t) - min(mean_t) >= 0.5  # ten resolution steps (0.05 K)


def _half_time(samples: list[tuple[float, float]], t0_s: float) -> float:
    """First time after ``t0_s`` at which a signal has moved half-way from its value at t0 to its
    value at the end."""
    before = [v for t, v in samples if t <= t0_s][-1]
    after = samples[-1][1]
    half = 0.5 * (before + after)
    rising = after > before
    for t, v in samples:
        if t > t0_s and ((v >= half) if rising else (v <= half)):
            return t
    raise AssertionError("signal never crossed half-way")


def test_case4_intake_o2_on_the_bus_lags_the_true_egr_step(case4_log: Path) -> None:
    o2: list[tuple[float, float]] = []
    egr: list[tuple[float, float]] = []
    for frame in decode_frames(relative_time(read_log(case4_log)), names={"AIRPATH", "SIM_TRUTH"}):
        if frame.name == "AIRPATH":
            o2.append((frame.timestamp, frame.signals["IntakeO2Fraction"]))
        elif frame.signals["Page"] == 0:
            egr.append((frame.timestamp, frame.signals["EGR"]))
    t_truth = _half_time(egr, 10.0)
    t_sensor = _half_time(o2, 10.0)
    # measured 0.14 s: the UEGO's t63 (0.15 s) plus its transport delay, less the runners' own delay
    assert t_sensor - t_truth >= 0.1


def test_peak_pressure_and_imep_stay_plausible_at_the_paper_points(case2_log: Path, case4_log: Path) -> None:
    for log in (case2_log, case4_log):
        fired = [
            f.signals
            for f in decode_frames(relative_time(read_log(log)), names={"COMBUSTION_DETAIL"})
            if f.timestamp > 1.0
        ]
        assert fired
        assert max(s["PMax"] for s in fired) < 200.0
        assert all(5.0 <= s["IMEP"] <= 30.0 for s in fired)


def test_case2_truth_gives_true_states_in_the_controllers_coordinates(case2_log: Path) -> None:
    """SIM_TRUTH page 1 (true SOC, CA50, the charge's phi, speed) with the COMBUSTION SOI of the same event
    gives x1, x2 in the controller model's coordinates: CA50 = SOI + alpha x1 + beta x2 to the frame
    quantisation, phi near the air path's, and the run records the model it used."""
    from controller.model import alpha, beta, load_model

    model = load_model(json.loads((case2_log.parent / "run.json").read_text())["model"])
    assert model.source == load_model(None).source  # case 2 ran the controller's default model
    run = load_run(case2_log, model=model)
    for cyl, tr in run.truth.items():
        ok = np.isfinite(tr.x1)
        assert ok.sum() >= 0.9 * tr.x1.size and tr.cycle[ok].min() >= 1
        a, b = alpha(1200.0, tr.phi[ok], model), beta(tr.phi[ok], model)
        np.testing.assert_allclose(tr.soi[ok] + a * tr.x1[ok] + b * tr.x2[ok], tr.ca50[ok], atol=1e-9)
        assert np.all(tr.speed_rpm == 1200.0) and np.all(tr.soc[ok] > tr.soi[ok])
        late = tr.time_s > tr.time_s[-1] - 2.0
        # each cylinder's own charge: near phi 0.7 (measured 0.72..0.75: the gas exchange traps ~6 % less
        # fresh charge than the air path's W_ei, and the injector drift is +-2.5 %)
        assert np.all(np.abs(tr.phi[late] / 0.7 - 1.0) < 0.1), cyl
    phis = [float(np.median(tr.phi)) for tr in run.truth.values()]
    assert max(phis) - min(phis) > 0.005  # injector and breathing spread shows per cylinder
