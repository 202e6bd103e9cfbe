"""``hil bench``'s method: medians of repeats with min and max, ratios to the reference operations, the
goals' verdicts, the options of a full and of a ``--quick`` run, and the table (no timing is asserted)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from bench.cli import _parse, main
from bench.perf import MIN_REPEATS, BenchOptions, markdown, options_for
from bench.perf.figures import FigureDef, collect, definitions
from bench.perf.stats import cost_in_reference_ops, meets, summarise

ROOT = Path(__file__).resolve().parents[2]


def _bench_plant():
    spec = importlib.util.spec_from_file_location("bench_plant", ROOT / "benchmarks" / "bench_plant.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_summary_of_repeats_is_their_median_min_and_max() -> None:
    s = summarise([0.9, 0.5, 0.7, 1.4, 0.6])
    assert (s["median"], s["min"], s["max"], s["n"]) == (0.7, 0.5, 1.4, 5)
    assert s["repeats"] == [0.9, 0.5, 0.7, 1.4, 0.6]  # every repeat kept, in order


def test_median_of_an_even_number_of_repeats_is_the_mean_of_the_middle_two() -> None:
    assert summarise([4.0, 1.0, 3.0, 2.0])["median"] == 2.5


def test_repeats_without_a_value_are_kept_but_not_counted() -> None:
    s = summarise([None, 2.0, 6.0, None, 4.0])
    assert (s["median"], s["min"], s["max"], s["n"]) == (4.0, 2.0, 6.0, 3)
    assert s["repeats"][0] is None


def test_summary_of_no_values_has_no_median() -> None:
    assert summarise([None, None])["median"] is None


def test_a_latency_in_reference_operations_is_its_time_over_the_reference_time() -> None:
    assert cost_in_reference_ops(0.5, "time_ms", 10.0) == pytest.approx(50.0)  # 500 us / 10 us


def test_a_speed_in_reference_operations_is_its_wall_time_per_unit_over_the_reference_time() -> None:
    # 50x real time: 20 ms of wall per simulated second = 2000 operations of 10 us
    assert cost_in_reference_ops(50.0, "rate", 10.0) == pytest.approx(2000.0)


def test_ratio_does_not_change_when_the_machine_is_twice_as_fast() -> None:
    slow = cost_in_reference_ops(25.0, "rate", 20.0)
    fast = cost_in_reference_ops(50.0, "rate", 10.0)
    assert slow == pytest.approx(fast)
    slow_ms = cost_in_reference_ops(2.0, "time_ms", 20.0)
    fast_ms = cost_in_reference_ops(1.0, "time_ms", 10.0)
    assert slow_ms == pytest.approx(fast_ms)


def test_no_ratio_without_a_value_or_a_reference() -> None:
    assert cost_in_reference_ops(None, "time_ms", 10.0) is None
    assert cost_in_reference_ops(1.0, "rate", None) is None


def test_goal_verdicts_follow_the_goal_direction() -> None:
    assert meets(0.4, 0.5, "<=") is True and meets(0.6, 0.5, "<=") is False
    assert meets(60.0, 50.0, ">=") is True and meets(40.0, 50.0, ">=") is False
    assert meets(1.0, None, "<=") is None


def test_a_figure_is_the_median_of_its_rounds_and_its_ratio_the_median_of_per_round_ratios() -> None:
    defn = FigureDef("lat", "latency", "m", "p99_ms", "ms", "time_ms", "virtual_bus", 0.5, "<=")
    records = [{"p99_ms": v} for v in (0.4, 0.6, 0.45, 0.9, 0.3)]
    refs = [{"virtual_bus": {"us": 99.0, "cpu_us": us}} for us in (10.0, 10.0, 5.0, 10.0, 10.0)]
    fig = collect(defn, records, refs)
    assert (fig["median"], fig["min"], fig["max"]) == (0.45, 0.3, 0.9)
    assert fig["ratio"]["repeats"] == pytest.approx([40.0, 60.0, 90.0, 90.0, 30.0])
    assert fig["ratio"]["median"] == pytest.approx(60.0)
    assert fig["met"] is True


def test_a_figure_in_microseconds_gets_its_ratio_in_the_same_units() -> None:
    defn = FigureDef("x", "per event", "m", "us_per_event", "us", "time_ms", "cantools_codec")
    fig = collect(defn, [{"us_per_event": 20.0}], [{"cantools_codec": {"us": 30.0, "cpu_us": 10.0}}])
    assert fig["ratio"]["median"] == pytest.approx(2.0)


def test_ratios_are_taken_against_the_reference_cpu_time_not_its_wall_time() -> None:
    defn = FigureDef("c", "latency", "m", "p99_ms", "ms", "time_ms", "virtual_bus")
    fig = collect(defn, [{"p99_ms": 1.0}], [{"virtual_bus": {"us": 40.0, "cpu_us": 10.0}}])  # a loaded round
    assert fig["ratio"]["median"] == pytest.approx(100.0)


def test_quick_run_has_the_same_repeats_and_shorter_runs() -> None:
    full, quick = options_for(), options_for(quick=True)
    assert full.repeats == quick.repeats == MIN_REPEATS
    assert quick.quick and not full.quick
    for name in ("realtime_s", "lockstep_s", "in_process_s", "plant_s", "plant_split_s", "reference_s",
                 "bracket_s"):  # fmt: skip
        assert getattr(quick, name) < getattr(full, name), name
    assert full.speeds_rpm == quick.speeds_rpm == (1200.0, 1500.0, 2100.0)


def test_a_full_realtime_repeat_takes_its_p99_over_at_least_1000_combustion_events_at_1200_rpm() -> None:
    events_per_s = 1200.0 / 120.0 * 6  # one COMBUSTION frame per cylinder per cycle (720 CAD)
    assert options_for().realtime_s * events_per_s >= 1000


def test_given_options_override_the_quick_ones() -> None:
    opts = options_for(quick=True, repeats=7, transports=("hub",), engine_file=None)
    assert opts.repeats == 7 and opts.realtime_s == options_for(quick=True).realtime_s


def test_fewer_than_five_repeats_are_refused() -> None:
    with pytest.raises(ValueError, match="--repeats: expected at least 5, but got 3"):
        options_for(repeats=3)


def test_command_line_quick_and_scheduling_options_parse() -> None:
    args = _parse(["bench", "--quick", "--out", "b.json", "--affinity", "1,0", "--rt-priority", "10"])
    assert args.quick and args.affinity == (0, 1) and args.rt_priority == 10
    assert not _parse(["bench", "--out", "b.json"]).quick


def test_command_line_refuses_fewer_repeats_with_one_line_and_exit_code_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--repeats", "2", "--out", str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: --repeats: expected at least 5, but got 2"


def test_command_line_refuses_a_cpu_the_machine_does_not_have(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--affinity", "4096", "--out", str(tmp_path / "b.json")]) == 2
    assert "--affinity: expected CPUs of" in capsys.readouterr().err


def test_table_shows_goal_median_range_ratio_and_verdict() -> None:
    defn = FigureDef("lat", "loop latency p99, hub, 1200 rpm", "m", "v", "ms", "time_ms", "virtual_bus", 0.5)
    fig = collect(
        defn, [{"v": 0.4}, {"v": 0.6}, {"v": 0.5}], [{"virtual_bus": {"us": 12.0, "cpu_us": 10.0}}] * 3
    )
    doc = {
        "command": "hil bench --quick", "started": "2026-01-01 00:00 UTC", "options": {"repeats": 5},
        "machine": {"cpus": 2}, "load": {"min": 0.1, "max": 2.5},
        "reference": {"virtual_bus": summarise([10.0, 11.0, 9.0])}, "figures": {"lat": fig},
    }  # fmt: skip
    table = markdown(doc)
    assert "`hil bench --quick` — 5 repeats per figure, 2 CPUs, load average (1 min) 0.10..2.50" in table
    row = "| loop latency p99, hub, 1200 rpm | <= 0.500 | 0.500 ms | 0.400..0.600 | 50 (virtual_bus) | yes |"
    assert row in table


def test_default_options_describe_a_full_run() -> None:
    assert BenchOptions().quick is False and BenchOptions().transports == ("hub",)


def test_every_goal_of_the_issue_has_a_figure_at_every_speed() -> None:
    goals = {
        d.id: (d.goal, d.op) for d in definitions(["hub"], [1200.0, 1500.0, 2100.0]) if d.goal is not None
    }
    assert goals["loop_latency_p99/hub/1200"] == (0.5, "<=") and goals["loop_latency_p99/hub/2100"] == (
        1.0,
        "<=",
    )
    for speed in ("1200", "1500", "2100"):
        assert goals[f"lateness_cyclic_p99/hub/{speed}"] == (0.5, "<=")
        assert goals[f"lateness_combustion_p99/hub/{speed}"] == (0.5, "<=")
    assert goals["lockstep_speedup/hub/1200"] == (50.0, ">=") and goals["plant_speedup/1200"] == (200.0, ">=")
    assert "lockstep_speedup/hub/2100" not in goals  # the lockstep and plant goals are set at 1200 rpm only
    assert goals["controller_p99/hybrid"] == (0.2, "<=")


def test_plant_split_of_a_pass_at_two_machine_speeds_is_their_mean_not_either_level() -> None:
    # 30 us per event for the first 40 % of the pass, 20 us after (a VM's two speed levels), one spike
    per_event = np.array([30.0] * 400 + [20.0] * 600)[:, None]
    per_event[10, 0] = 5000.0
    cost = _bench_plant().phase_mean(per_event, chunk=100)
    assert cost[0] == pytest.approx(0.4 * 30.0 + 0.6 * 20.0)  # a median over the pass would say 20


def test_plant_split_of_a_pass_shorter_than_two_chunks_is_its_median() -> None:
    per_event = np.array([[1.0, 10.0], [2.0, 20.0], [9.0, 90.0]])
    assert list(_bench_plant().phase_mean(per_event, chunk=2)) == [2.0, 20.0]


def test_plant_split_of_a_pass_of_exactly_two_chunks_is_the_mean_of_their_medians() -> None:
    per_event = np.array([[1.0], [1.0], [3.0], [3.0]])
    assert list(_bench_plant().phase_mean(per_event, chunk=2)) == [2.0]


def test_plant_split_of_an_empty_pass_is_refused() -> None:
    with pytest.raises(ValueError, match="a pass without events"):
        _bench_plant().phase_mean(np.empty((0, 5)), chunk=10)


def test_a_figure_with_its_own_bracketing_reference_is_divided_by_that_not_the_rounds() -> None:
    defn = FigureDef("c", "latency", "m", "p99_ms", "ms", "time_ms", "virtual_bus")
    own = {"virtual_bus": {"cpu_us": 15.0, "before": 10.0, "after": 20.0}}
    fig = collect(defn, [{"p99_ms": 1.5, "reference": own}], [{"virtual_bus": {"us": 10.0, "cpu_us": 10.0}}])
    assert fig["ratio"]["median"] == pytest.approx(100.0)  # 1.5 ms / 15 us, not / the round's 10 us


def test_bracketed_measurement_keeps_its_record_and_gains_the_mean_of_the_references_around_it() -> None:
    from bench.perf.reference import REFERENCES, bracketed

    rec = bracketed(0.01, lambda x: {"figure": x}, 7.0)
    assert rec["figure"] == 7.0
    for name in REFERENCES:
        ref = rec["reference"][name]
        assert ref["before"] > 0 and ref["after"] > 0
        assert ref["cpu_us"] == pytest.approx((ref["before"] + ref["after"]) / 2.0, abs=1e-4)


def _fake_round_runs(monkeypatch, measure) -> None:
    """Every measurement of a round replaced by a fake record; ``measure`` stands for the references."""
    from bench.perf import reference, runs

    monkeypatch.setattr(reference, "measure", measure)
    emu = {"sim_time_s": 2.0, "wall_time_s": 1.0, "engine_cycles": 20, "frames_sent": {"EEC1": 10},
           "frames_received": {}, "loop_latency_ms": None,
           "lateness_ms": {"cyclic": None, "combustion": None}}  # fmt: skip
    meter = {"wall_s": 1.0, "cpu_s": 1.0, "children_cpu_s": 1.0, "load1_before": 0.0, "load1_after": 0.0}
    node_run = {"emulator": emu, "controller": {}, "meter": meter}
    monkeypatch.setattr(runs, "bus_run", lambda *a, **k: dict(node_run))
    monkeypatch.setattr(runs, "in_process_run", lambda *a: dict(node_run))
    monkeypatch.setattr(runs, "plant_repeat", lambda *a: {"speedup": 1.0, "meter": meter})
    monkeypatch.setattr(runs, "controller_repeat", lambda *a: {"adaptive_p99_ms": 0.1, "meter": meter})
    monkeypatch.setattr(runs, "campaign_repeat", lambda *a: {"runs_per_s": 1.0, "meter": meter})


def test_every_measurement_of_a_round_carries_the_reference_measured_around_it(monkeypatch, tmp_path) -> None:
    import bench.perf as perf
    from bench.perf import reference

    speeds = iter(range(1, 1000))  # each reference repeat one machine speed: before and after differ
    _fake_round_runs(monkeypatch, lambda s: {n: {"us": 1.0, "cpu_us": float(next(speeds))}
                                             for n in reference.REFERENCES})  # fmt: skip
    out: dict[str, list] = {"reference": []}
    perf._round(0, options_for(quick=True, speeds_rpm=(1200.0,)), tmp_path, ["hub"], out, lambda t: None)
    measured = {key: recs[0] for key, recs in out.items() if key not in ("reference", "bus_load")}
    assert set(measured) == {"realtime/hub/1200", "lockstep/hub/1200", "in_process/1200", "plant/1200",
                             "controller", "campaign"}  # fmt: skip
    for key, rec in measured.items():
        ref = rec["reference"]["virtual_bus"]
        assert ref["after"] > ref["before"] and ref["cpu_us"] == (ref["before"] + ref["after"]) / 2, key


def test_with_rt_priority_only_the_realtime_runs_are_fifo_not_the_references_around_them(
    monkeypatch, tmp_path
) -> None:
    import contextlib

    import bench.perf as perf
    from bench.perf import reference, runs

    fifo_now: list[bool] = [False]
    policy_seen: dict[str, list[bool]] = {"reference": [], "realtime run": []}

    @contextlib.contextmanager
    def fake_fifo(priority, hub):
        fifo_now[0] = priority is not None
        try:
            yield
        finally:
            fifo_now[0] = False

    def measure(seconds):
        policy_seen["reference"].append(fifo_now[0])
        return {n: {"us": 1.0, "cpu_us": 1.0} for n in reference.REFERENCES}

    _fake_round_runs(monkeypatch, measure)
    fake_bus_run = runs.bus_run

    def bus_run(*args, **kwargs):
        if args[2] == "realtime":
            policy_seen["realtime run"].append(fifo_now[0])
        return fake_bus_run(*args, **kwargs)

    monkeypatch.setattr(runs, "bus_run", bus_run)
    monkeypatch.setattr(perf, "fifo", fake_fifo)
    opts = options_for(quick=True, speeds_rpm=(1200.0, 2100.0), rt_priority=20)
    perf._round(0, opts, tmp_path, ["hub"], {"reference": []}, lambda t: None)
    assert policy_seen["realtime run"] == [True, True]
    assert policy_seen["reference"] and not any(policy_seen["reference"])
