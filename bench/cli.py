"""``hil``: the bench command line (run, score, paper, studies, compare, bench, sweep, calibrate, campaign,
fuzz-files, soak, hub).

``hil run`` starts the two nodes as processes on a bus unless ``--in-process``; ``hil paper`` and
``hil studies`` run lockstep in process unless ``--processes`` (runs only for their numbers).
Errors are one line ``error: ...`` (exit 2 for usage and input errors, otherwise the failing
process's exit code); ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from emulator.config import EngineFileError, load_engine_file
from engines import names as engine_names
from transport import (
    BusConfigError,
    TransportError,
    add_bus_arguments,
    check_log_file,
    open_bus,
    resolve_config,
)

from .buslog import LogFileError
from .nodes import LAW_NAMES, LOG_NAME
from .perf.cli import add_bench_arguments
from .run import RunError, format_table, run_scenario, score_log

ENGINE_HELP = "a shipped engine (engines/: " + ", ".join(engine_names()) + ") or an engine file"
PROCESSES_HELP = (
    "run the nodes as two processes on a bus (the bus options apply); default: lockstep in this process"
)


class UsageError(Exception):
    """Bad input; exit code 2."""


def _bus_given(args: argparse.Namespace) -> bool:
    """Bus options on the command line (``-i``, ``-c``, ``-b``, ``--fd``, ``--data-bitrate``, ``--timing``,
    ``--bus-kwargs``)."""
    keys = ("interface", "channel", "bitrate", "fd", "data_bitrate", "timing", "bus_kwargs")
    return any(getattr(args, key, None) not in (None, {}) for key in keys)


def _in_process(args: argparse.Namespace, requested: bool, option: str) -> bool:
    """Whether a command runs both nodes in this process; a bus option with it is a usage error."""
    if not requested:
        return False
    if args.mode != "lockstep":
        raise UsageError(f"--mode {args.mode}: needs the nodes as processes on a bus ({option})")
    if _bus_given(args):
        raise UsageError(
            f"bus options (-i/-c/-b/--fd/--timing/--bus-kwargs): only with the nodes as processes ({option})"
        )
    return True


def _user_bus(args: argparse.Namespace) -> dict | None:
    """The bus the user configured (CLI, environment, ~/.canrc), or None for the bench's default."""
    given = any(getattr(args, key, None) is not None for key in ("interface", "channel", "bitrate"))
    config = resolve_config(args)
    if not given and config.get("interface") == "socketcand" and config.get("channel") == "hil0":
        return None  # nothing configured anywhere: vcan0 if present, else an embedded hub
    try:
        open_bus(config, connect_timeout_s=2.0).shutdown()
    except TransportError as exc:
        raise RunError(str(exc), 1) from None
    return config


def _node_scheduling(args: argparse.Namespace, in_process: bool) -> tuple[list[str], list[str]]:
    """``hil run --rt-priority N`` and ``--busy-poll`` as the nodes' own options (emulator, controller);
    the nodes check them (one line, exit 2, before any process starts)."""
    rt = ["--rt-priority", str(args.rt_priority)] if args.rt_priority is not None else []
    busy = ["--busy-poll"] if args.busy_poll else []
    if in_process and (rt or busy):
        raise UsageError("--rt-priority, --busy-poll: only with the nodes as processes (not --in-process)")
    return rt, rt + busy


def _do_run(args: argparse.Namespace) -> int:
    log_name = _log_name(args.log)
    in_process = _in_process(args, args.in_process, "without --in-process")
    emulator_args, controller_args = _node_scheduling(args, in_process)
    result = run_scenario(
        args.scenario,
        args.law,
        args.out,
        mode=args.mode,
        bus=None if in_process else _user_bus(args),
        in_process=in_process,
        engine_file=args.engine,
        model_file=args.model,
        controller_config=args.controller_config,
        seed=args.seed,
        duration_s=args.duration,
        progress=sys.stderr,
        log_name=log_name,
        extra_emulator_args=emulator_args,
        extra_controller_args=controller_args,
    )
    sys.stdout.write(format_table(result.metrics) + "\n")
    sys.stdout.write(f"log: {result.log}\nmetrics: {result.out_dir / 'metrics.json'}\n")
    sys.stdout.write("plots: " + ", ".join(str(p) for p in result.plots) + "\n")
    return 0


def _log_name(name: str) -> str:
    """``hil run --log NAME``: a file name (no directory) python-can can write here."""
    if Path(name).name != name:
        raise UsageError(f"--log: expected a file name in --out DIR (e.g. run.mf4), but got {name}")
    try:
        check_log_file(name)
    except BusConfigError as exc:
        raise UsageError(str(exc)) from None
    return name


def score_dir(log: Path) -> Path:
    """``hil score``'s default output directory: beside the log, named after it (``out/bus.asc`` ->
    ``out/bus/``), so that scoring a log leaves its directory as it was."""
    return log.with_suffix("") if log.suffix else log.with_name(log.name + "-score")


def _do_score(args: argparse.Namespace) -> int:
    log = Path(args.log)
    if not log.is_file():
        raise UsageError(f"{log}: no such log file")
    meta_path = log.parent / "run.json"
    meta = _read_run_meta(meta_path) if meta_path.is_file() else {}
    scenario = args.scenario or meta.get("scenario", log.stem)
    law = args.law or meta.get("law", "unknown")
    out = Path(args.out) if args.out else score_dir(log)
    from controller.model import ModelFileError, load_model

    model_file = args.model or meta.get("model")
    try:
        model = load_model(model_file)
    except ModelFileError as exc:
        raise UsageError(f"{'--model' if args.model else meta_path}: {exc}") from None
    try:
        doc, plots = score_log(log, out, scenario=scenario, law=law, model=model)
    except LogFileError as exc:
        raise UsageError(str(exc)) from None
    sys.stdout.write(format_table(doc) + "\n")
    sys.stdout.write(f"metrics: {out / 'metrics.json'}\nplots: " + ", ".join(str(p) for p in plots) + "\n")
    return 0


def _read_run_meta(path: Path) -> dict:
    """The run description next to a log (``run.json``): a JSON object, else a usage error naming it."""
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, OSError) as exc:
        raise UsageError(f"{path}: not a run description: {exc}") from None
    if not isinstance(meta, dict):
        raise UsageError(f"{path}: expected a JSON object, but got {type(meta).__name__}")
    return meta


def _do_paper(args: argparse.Namespace) -> int:
    from .paper import run_paper

    if args.studies:
        _check_sweep(args)
    _check_engine(args)
    in_process = args.mode == "lockstep" and _in_process(args, not args.processes, "with --processes")
    bus = None if in_process else _user_bus(args)
    run_paper(
        args.out, mode=args.mode, bus=bus, model_file=args.model, engine_file=args.engine,
        progress=sys.stderr, in_process=in_process,
    )  # fmt: skip
    sys.stdout.write((Path(args.out) / "paper.md").read_text(encoding="utf-8"))
    if args.studies:
        from .studies import run_studies

        run_studies(args.out, sweep_dir=args.sweep, bus=bus, progress=sys.stderr, in_process=in_process,
                    engine_file=args.engine)  # fmt: skip
        sys.stdout.write("\n" + (Path(args.out) / "studies.md").read_text(encoding="utf-8"))
    sys.stdout.write(f"\npaper.json and paper.md in {args.out}\n")
    return 0


def _check_engine(args: argparse.Namespace) -> None:
    """``--engine`` must name a usable engine (checked before any run)."""
    if args.engine is None:
        return
    try:
        load_engine_file(args.engine)
    except EngineFileError as exc:
        raise UsageError(f"--engine: {exc}") from None


def _check_sweep(args: argparse.Namespace) -> None:
    """``--sweep DIR`` must hold a readable sweep (checked before any run)."""
    if getattr(args, "sweep", None) is None:
        return
    from .calibration.fit import CalibrationError
    from .calibration.table import SweepTableError, read_sweep

    try:
        read_sweep(args.sweep)
    except (CalibrationError, SweepTableError, OSError) as exc:
        raise UsageError(f"--sweep: {exc}") from None


def _do_studies(args: argparse.Namespace) -> int:
    from .studies import run_studies

    _check_sweep(args)
    _check_engine(args)
    args.mode = "lockstep"
    in_process = _in_process(args, not args.processes, "with --processes")
    bus = None if in_process else _user_bus(args)
    run_studies(args.out, sweep_dir=args.sweep, bus=bus, progress=sys.stderr, in_process=in_process,
                engine_file=args.engine)  # fmt: skip
    sys.stdout.write((Path(args.out) / "studies.md").read_text(encoding="utf-8"))
    return 0


def _do_calibrate(args: argparse.Namespace) -> int:
    from .calibration import fit

    return fit.main([args.sweep_dir, "--out", args.out_model, "--seed", str(args.seed),
                     "--holdout", str(args.holdout)], prog="hil calibrate", debug=args.debug)  # fmt: skip


def _do_sweep(args: argparse.Namespace) -> int:
    from .calibration import sweep

    return sweep.main(args.sweep_argv, prog="hil sweep", debug=args.debug)


def _do_compare(args: argparse.Namespace) -> int:
    from .compare import CompareError, compare

    labels = args.labels.split(",") if args.labels else None
    try:
        text = compare(args.runs, labels)
    except CompareError as exc:
        raise UsageError(str(exc)) from None
    sys.stdout.write(text)
    return 0


def _do_bench(args: argparse.Namespace) -> int:
    from .perf.cli import BenchUsageError, run_bench_command

    _check_engine(args)
    try:
        return run_bench_command(args)
    except BenchUsageError as exc:
        raise UsageError(str(exc)) from None


def _do_campaign(args: argparse.Namespace) -> int:
    from .campaign.cli import campaign_main
    from .campaign.spec import CampaignError
    from .executor import ExecutorError

    try:
        return campaign_main(args, stdout=sys.stdout, progress=sys.stderr)
    except (CampaignError, ExecutorError) as exc:
        raise UsageError(str(exc)) from None


def _do_fuzz_files(args: argparse.Namespace) -> int:
    from .fuzzfiles import main as fuzz_main

    return fuzz_main(args.fuzz_argv, prog="hil fuzz-files")


def _do_soak(args: argparse.Namespace) -> int:
    from .soak import Soak, format_report

    if not args.minutes > 0:
        raise UsageError(f"--minutes: expected > 0, but got {args.minutes:g}")
    if not args.period > 0:
        raise UsageError(f"--period: expected > 0 s, but got {args.period:g}")
    report = Soak(args.minutes, Path(args.out), period_s=args.period, law=args.law, seed=args.seed,
                  progress=sys.stderr).run()  # fmt: skip
    sys.stdout.write(format_report(report) + "\n")
    return 0


def _do_hub(args: argparse.Namespace) -> int:
    from transport import hub

    return hub.main(["--port", args.port] if args.port is not None else [])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hil", description="CAN-bus HIL bench for combustion-phasing control."
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario: emulator + controller on one bus, record, score, plot")
    run.add_argument("scenario", help="scenario YAML")
    run.add_argument("--law", choices=LAW_NAMES, default="adaptive", help="control law (default: adaptive)")
    run.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    run.add_argument("--out", required=True, metavar="DIR")
    run.add_argument(
        "--log", metavar="NAME", default=LOG_NAME,
        help=f"the bus log's file name in DIR; its extension picks the format (default {LOG_NAME}; "
        ".mf4 needs the extra mf4)",
    )  # fmt: skip
    run.add_argument("--engine", metavar="NAME|FILE", help=ENGINE_HELP)
    run.add_argument("--model", metavar="FILE", help="controller model YAML")
    run.add_argument("--controller-config", metavar="FILE", help="controller configuration YAML")
    run.add_argument("--seed", type=int)
    run.add_argument("--duration", type=float, metavar="S")
    run.add_argument(
        "--in-process",
        action="store_true",
        help="both nodes in this process on an in-memory bus (lockstep only; deterministic, faster)",
    )
    run.add_argument(
        "--rt-priority", type=int, metavar="N",
        help="both nodes under SCHED_FIFO priority N (root or CAP_SYS_NICE; the embedded hub stays normal)",
    )  # fmt: skip
    run.add_argument(
        "--busy-poll", action="store_true", help="the controller polls ahead of each COMBUSTION frame"
    )
    add_bus_arguments(run)
    run.set_defaults(func=_do_run)

    score = sub.add_parser("score", help="score a bus log (any python-can format) and draw the plots")
    score.add_argument("log")
    score.add_argument(
        "--out", metavar="DIR", help="where metrics.json and the plots go (default: beside the log, named "
        "after it: out/bus.asc -> out/bus/)",
    )  # fmt: skip
    score.add_argument("--scenario", help="scenario name for the report (default: run.json or the file name)")
    score.add_argument("--law", help="law name for the report (default: run.json or 'unknown')")
    score.add_argument(
        "--model", metavar="FILE",
        help="controller model YAML whose coordinates the true states x1, x2 are drawn in "
        "(default: run.json's, else the controller's default)",
    )  # fmt: skip
    score.set_defaults(func=_do_score)

    paper = sub.add_parser(
        "paper", help="the paper's four cases with every law of the controller, one table beside the paper's"
    )
    paper.add_argument("--out", required=True, metavar="DIR")
    paper.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    paper.add_argument("--model", metavar="FILE", help="controller model YAML")
    paper.add_argument("--engine", metavar="NAME|FILE", help=ENGINE_HELP)
    paper.add_argument(
        "--studies", action="store_true", help="also the paper's Tables 11 and 12 (studies.md)"
    )
    paper.add_argument(
        "--sweep", metavar="DIR", help="with --studies: a sweep for Table 11 (default: run one)"
    )
    paper.add_argument("--processes", action="store_true", help=PROCESSES_HELP)
    add_bus_arguments(paper)
    paper.set_defaults(func=_do_paper)

    studies = sub.add_parser(
        "studies", help="the paper's Tables 11 (sensor errors) and 12 (CA50 noise, every law)"
    )
    studies.add_argument("--out", required=True, metavar="DIR")
    studies.add_argument("--engine", metavar="NAME|FILE", help=ENGINE_HELP)
    studies.add_argument(
        "--sweep", metavar="DIR", help="a sweep for Table 11 (default: run one, about 1 min)"
    )
    studies.add_argument("--processes", action="store_true", help=PROCESSES_HELP)
    add_bus_arguments(studies)
    studies.set_defaults(func=_do_studies)

    sweep = sub.add_parser(
        "sweep", help="calibration sweep over Table 2 (see `hil sweep --help`)", add_help=False
    )
    sweep.add_argument("sweep_argv", nargs=argparse.REMAINDER)
    sweep.set_defaults(func=_do_sweep)

    cal = sub.add_parser("calibrate", help="fit the controller model to a sweep")
    cal.add_argument("sweep_dir")
    cal.add_argument("--out", dest="out_model", required=True, metavar="MODEL.yaml")
    cal.add_argument("--seed", type=int, default=0)
    cal.add_argument("--holdout", type=float, default=0.2)
    cal.set_defaults(func=_do_calibrate)

    cmp = sub.add_parser("compare", help="the paper's cases side by side over several `hil paper` runs")
    cmp.add_argument("runs", nargs="+", metavar="DIR", help="directories of `hil paper --out DIR` runs")
    cmp.add_argument("--labels", metavar="A,B,...", help="column headings (default: the directory names)")
    cmp.set_defaults(func=_do_compare)

    bench = sub.add_parser(
        "bench", help="latency, lateness, throughput figures: medians of repeats, JSON and a Markdown table"
    )
    add_bench_arguments(bench, ENGINE_HELP)
    bench.set_defaults(func=_do_bench)

    from .campaign.cli import add_parser as add_campaign_parser

    add_campaign_parser(sub).set_defaults(func=_do_campaign)
    fuzz = sub.add_parser(
        "fuzz-files", help="mutated input files against the nodes' checks (see `hil fuzz-files --help`)",
        add_help=False,
    )  # fmt: skip
    fuzz.add_argument("fuzz_argv", nargs=argparse.REMAINDER)
    fuzz.set_defaults(func=_do_fuzz_files)
    soak = sub.add_parser("soak", help="a realtime session with periodic faults: losses and recovery cycles")
    soak.add_argument("--minutes", type=float, required=True, metavar="N")
    soak.add_argument("--out", default="out/soak", metavar="DIR", help="logs, summaries and soak.json")
    soak.add_argument("--period", type=float, default=15.0, metavar="S", help="wall seconds between faults")
    soak.add_argument("--law", choices=LAW_NAMES, default="adaptive")
    soak.add_argument("--seed", type=int, default=0, help="seed of the flood's random frames")
    soak.set_defaults(func=_do_soak)

    hub = sub.add_parser("hub", help="serve the embedded CAN hub (socketcand rawmode on 127.0.0.1)")
    hub.add_argument("--port", help="TCP port (default: $HIL_HUB_PORT or 29536)")
    hub.set_defaults(func=_do_hub)
    return parser


def _terminate(*_: object) -> None:
    raise KeyboardInterrupt  # SIGTERM stops a run like Ctrl-C: children stopped, logs flushed


def _parse(argv: list[str]) -> argparse.Namespace:
    """The command line; ``hil [--debug] sweep ...`` keeps every argument after ``sweep`` for the
    sweep's own parser (its options and ``--help`` live in :mod:`bench.calibration.cli`)."""
    debug = argv[:1] == ["--debug"]
    if argv[int(debug) : int(debug) + 1] == ["sweep"]:
        return argparse.Namespace(debug=debug, func=_do_sweep, sweep_argv=argv[int(debug) + 1 :])
    if argv[int(debug) : int(debug) + 1] == ["fuzz-files"]:
        return argparse.Namespace(debug=debug, func=_do_fuzz_files, fuzz_argv=argv[int(debug) + 1 :])
    return build_parser().parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = _parse(list(sys.argv[1:] if argv is None else argv))
    func: Callable[[argparse.Namespace], int] = args.func
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return func(args)
    except (UsageError, BusConfigError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        if args.debug:
            raise
        return 2
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        if args.debug:
            raise
        return exc.exit_code
    except (OSError, ValueError) as exc:  # e.g. an --out that cannot be created, a corrupt run.json
        sys.stderr.write(f"error: {exc}\n")
        if args.debug:
            raise
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())
