"""The ``piecewise-adaptive`` command: run, identify, list, demo, and the studies that write a report."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from piecewise_adaptive import _interrupt
from piecewise_adaptive._files import check_writable
from piecewise_adaptive.controllers import BankLaw
from piecewise_adaptive.errors import ConfigError, PiecewiseAdaptiveError, SimulationError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.scenario import bundled_scenarios, load_scenario

# The studies, matplotlib and meshcat are imported inside the commands that use them, so that
# `piecewise-adaptive list` or `run` without a plot start fast.


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; the exit status: 0, 1 for a run that had to stop, 2 for bad input, 3 for an unexpected error (a
    bug), 130 on Ctrl-C.

    Every error reaches the user as one line on stderr, never as a traceback (set
    ``PIECEWISE_ADAPTIVE_DEBUG=1`` to see the traceback of an unexpected one).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    _interrupt.install()
    try:
        status = int(args.func(args))
        _interrupt.check()  # pressed, but its KeyboardInterrupt lost in a finaliser: still an interrupted run
        return status
    except SimulationError as error:
        print(f"stopped: {_one_line(error)}", file=sys.stderr)
        return 1
    except PiecewiseAdaptiveError as error:
        print(f"error: {_one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        if os.environ.get("PIECEWISE_ADAPTIVE_DEBUG"):
            raise
        print(f"internal error: {type(error).__name__}: {error} (please report it; PIECEWISE_ADAPTIVE_DEBUG=1 "
              "shows the traceback)", file=sys.stderr)
        return 3


def _one_line(error: BaseException) -> str:
    notes = "".join(f" ({n})" for n in getattr(error, "__notes__", []))
    return " ".join(f"{error}{notes}".split())


def _parser() -> argparse.ArgumentParser:
    description = (__doc__ or "").replace("``", "")  # the module's docstring, without its rST literals
    parser = argparse.ArgumentParser(prog="piecewise-adaptive", description=description)
    sub = parser.add_subparsers(required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="simulate a scenario file (or a bundled scenario by name)")
    run.add_argument("scenario", help="path to a .toml scenario, or a bundled name (see 'list')")
    run.add_argument("--out", type=Path, help="write the Result to this .npz file")
    run.add_argument("--plot", type=Path, help="write the standard figure to this .png file")
    run.add_argument("--duration", type=float, help="override the simulated duration [s]")
    run.add_argument("--html", type=Path, help="write a self-contained HTML animation of the run")
    run.add_argument("--meshcat", action="store_true", help="play the run in a live meshcat viewer (loopback)")
    run.add_argument("--bank-in", type=Path, help="start from the estimates of this saved bank")
    run.add_argument("--bank-out", type=Path, help="save the estimates reached at the end of the run")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_run)
    ide = sub.add_parser("identify", help="an arm's parameters from its logs, one working mode a log; a bank")
    ide.add_argument("logs", nargs="+", metavar="[MODE=]LOG", help="a CSV, NPZ or ROS 2 bag per mode (MODE "
                     "defaults to the file's stem)")
    ide.add_argument("--robot", required=True, help="a bundled name (see 'list'), a .urdf or an MJCF .xml file")
    ide.add_argument("--friction", action="store_true", help="identify viscous and Coulomb friction too")
    ide.add_argument("--no-offsets", action="store_true", help="no constant torque offset per joint")
    ide.add_argument("--least-squares", action="store_true", help="base parameters by WLS, not the consistent fit")
    ide.add_argument("--cutoff", type=float, help="the zero-phase filter's cut-off [Hz] (default: from the spectrum)")
    ide.add_argument("--holdout", type=float, default=0.3, help="fraction at each log's end kept to check the fit")
    ide.add_argument("--velocity", choices=["derived", "logged"], default="derived",
                     help="q̇ from the filtered q (default) or the log's own")
    ide.add_argument("--prior-weight", type=float, default=0.01, help="the model's weight as a prior [fraction of "
                     "the data] (default 0.01)")
    ide.add_argument("--max-gap", type=int, default=50, help="longest run of missing ticks filled in (default 50)")
    ide.add_argument("--topic", help="a bag's sensor_msgs/JointState topic, where it has several")
    ide.add_argument("--bank-out", type=Path, help="save a bank with one slot per mode, and where each came from")
    ide.add_argument("--plots", type=Path, help="folder for each mode's measured-against-predicted figure")
    ide.set_defaults(func=_identify)
    lst = sub.add_parser("list", help="bundled robots and scenarios")
    lst.set_defaults(func=_list)
    demo = sub.add_parser("demo", help="thesis Case I (mode bank vs single estimate) and the UR5 cycle")
    demo.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(func=_demo)
    rep = sub.add_parser("reproduce", help="the thesis's simulation study: every case, figures and REPORT.md")
    rep.add_argument("--out", type=Path, default=Path("out/reproduction"), help="folder (default out/reproduction)")
    rep.add_argument("--report", type=Path, help="report file (default OUT/REPORT.md)")
    rep.add_argument("--quick", action="store_true", help="every case shortened to 4 s (a smoke run)")
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.set_defaults(func=_reproduce)
    cmp_ = sub.add_parser("compare", help="the four adaptive laws at matched bandwidth on the UR5 and the thesis arm")
    cmp_.add_argument("--out", type=Path, default=Path("out/comparison"), help="folder (default out/comparison)")
    cmp_.add_argument("--report", type=Path, help="report file (default OUT/COMPARISON.md)")
    cmp_.add_argument("--duration", type=float, help="shorten every run to this many seconds")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=_compare)
    _report_command(sub, "robustness", "UR5 gain sweep 0.1x-100x, warm start, drift: a report", "robustness.md",
                    _robustness, duration=200.0, duration_help="length of each sweep run [s]")
    _report_command(sub, "realtime", "the four laws in a digital loop: sampling, noise, friction, limits",
                    "realtime.md", _realtime)
    mc = _report_command(sub, "montecarlo", "the UR5 cycle with random payloads and initial estimates: a report",
                         "montecarlo.md", _montecarlo, report_help="report file (and .csv beside it)")
    mc.add_argument("--runs", type=int, default=200, help="draws (default 200), each run with both bank laws")
    _report_command(sub, "learning", "gradient vs composite vs concurrent learning for the four laws: a report",
                    "learning.md", _learning)
    fa = sub.add_parser("faults", help="faulty samples (repeated, late, dropped, outliers, NaN, lag, quantised, a "
                                       "low limit) in the real-time loop: a report")
    fa.add_argument("--report", type=Path, default=Path("out") / "faults.md", help="report file")
    fa.add_argument("--visits", type=int, help="visits per run (default 6; the figures are from the 3rd)")
    fa.add_argument("--workers", type=int, default=-1, help="runs at a time (default -1: every core)")
    fa.set_defaults(func=_faults)
    de = _report_command(sub, "detect", "modes detected, not told: told vs detected vs detected with a hint, a report",
                         "detection.md", _detect)
    de.add_argument("--out", type=Path, default=Path("out/detection"), help="directory for the figures")
    return parser


def _report_command(
    sub: Any, name: str, help_: str, report: str, func: Callable[[argparse.Namespace], int], *,  # noqa: ANN401
    report_help: str = "report file", duration: float | None = None,
    duration_help: str = "shorten every run to this many seconds",
) -> argparse.ArgumentParser:
    """A study command that writes a report: --report (default out/REPORT), --duration, --workers."""
    command: argparse.ArgumentParser = sub.add_parser(name, help=help_)
    command.add_argument("--report", type=Path, default=Path("out") / report, help=report_help)
    command.add_argument("--duration", type=float, default=duration, help=duration_help)
    command.add_argument("--workers", type=int, default=-1, help="runs at a time (default -1: every core)")
    command.set_defaults(func=func)
    return command


def _detect(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.detection import detection_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_workers(args.workers)
    print(detection_report(args.report, args.out, args.duration, args.workers).read_text())
    return 0


def _check_workers(workers: int) -> None:
    """ConfigError unless --workers is a count of runs at a time or -1 (every core)."""
    if workers == 0 or workers < -1:
        raise ConfigError("--workers", workers, "an integer >= 1, or -1 for every core")


def _learning(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.learning import learning_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_workers(args.workers)
    print(learning_report(args.report, args.duration, args.workers).read_text())
    return 0


def _faults(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.faults import faults_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_workers(args.workers)
    if args.visits is not None and args.visits < 3:
        raise ConfigError("--visits", args.visits, "an integer >= 3 (the figures are from the 3rd visit)")
    print(faults_report(args.report, args.visits, args.workers).read_text())
    return 0


def _realtime(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.sampled_loop import realtime_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_workers(args.workers)
    print(realtime_report(args.report, args.duration, args.workers).read_text())
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.montecarlo import montecarlo_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    if args.runs < 1:
        raise ConfigError("--runs", args.runs, "an integer >= 1")
    print(montecarlo_report(args.report, args.runs, workers=args.workers, duration=args.duration).read_text())
    return 0


def _robustness(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.robustness import robustness_report  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_workers(args.workers)
    path = robustness_report(args.report, args.duration, args.workers)
    print(path.read_text())
    return 0


def _compare(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.comparison import compare  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_folder(args.out, "--out")
    path = compare(args.out, args.report, duration=args.duration, progress=not args.quiet)
    print(f"wrote {path} and its figures in {args.out}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from piecewise_adaptive.studies.reproduction import reproduce  # noqa: PLC0415

    _check_parent(args.report, "--report")
    _check_folder(args.out, "--out")
    path = reproduce(args.out, args.report, quick=args.quick, progress=not args.quiet)
    print(f"wrote {path} and its figures in {args.out}")
    return 0


def _check_parent(path: Path | None, what: str) -> None:
    """A file we will write: checked before any computing (folder exists and is writable, not a folder)."""
    if path is not None:
        check_writable(path, what)


def _check_folder(path: Path, what: str) -> None:
    """A folder we will write into (created if missing): checked before any computing."""
    if path.exists() and not path.is_dir():
        raise ConfigError(what, str(path), "a folder (a file of that name exists)")
    existing = path if path.exists() else path.parent
    if not existing.is_dir():
        raise ConfigError(what, str(path), f"a folder whose parent exists ({existing} does not)")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(what, str(path), f"a folder you can write to ({existing} is not writable)")


def _run(args: argparse.Namespace) -> int:
    _check_parent(args.out, "--out")
    _check_parent(args.plot, "--plot")
    _check_parent(args.bank_out, "--bank-out")
    _check_parent(args.html, "--html")
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.replace(duration=args.duration)
    bank = ModeBank.load(args.bank_in, scenario.robot, scenario.controller_modes) if args.bank_in else None
    controller = scenario.build_controller(bank)
    if args.bank_out is not None and not isinstance(controller, BankLaw):
        raise PiecewiseAdaptiveError(f"--bank-out: controller kind {scenario.controller.kind!r} has no estimates")
    result = scenario.run(progress=not args.quiet, controller=controller)
    print(result.visits())
    if args.bank_out is not None and isinstance(controller, BankLaw):
        controller.bank.save(args.bank_out)
        print(f"wrote {args.bank_out}")
    if args.out is not None:
        result.save(args.out)
        print(f"wrote {args.out}")
    if args.plot is not None:
        from piecewise_adaptive.plotting import plot_result  # noqa: PLC0415

        plot_result(result, args.plot)
        print(f"wrote {args.plot}")
    if args.html is not None or args.meshcat:
        from piecewise_adaptive.viz import animate  # noqa: PLC0415

        animate(result, args.html, live=args.meshcat)
        if args.html is not None:
            print(f"wrote {args.html}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from piecewise_adaptive.identification import identify  # noqa: PLC0415

    _check_parent(args.bank_out, "--bank-out")
    if args.plots is not None:
        _check_folder(args.plots, "--plots")
        try:
            args.plots.mkdir(parents=True, exist_ok=True)  # before the work: a folder that cannot be made says so now
        except OSError as error:
            raise ConfigError("--plots", str(args.plots), f"a folder that can be created ({error.strerror})") from error
    logs: dict[str, Path] = {}
    for entry in args.logs:
        mode, _, path = entry.rpartition("=") if "=" in entry else ("", "", entry)
        mode = mode or Path(path).stem
        if mode in logs:
            raise ConfigError("identify: mode", mode, "one log per mode (write MODE=LOG to name them)")
        logs[mode] = Path(path)
    source = Path(args.robot)
    if source.suffix == ".urdf":
        robot = Robot.from_urdf(source, friction=args.friction)
    elif source.suffix == ".xml":
        robot = Robot.from_mjcf(source, friction=args.friction)
    else:
        robot = Robot.from_example(args.robot, friction=args.friction)
    found = {}
    for mode, path in logs.items():
        found[mode] = identify(robot, path, mode=mode, offsets=not args.no_offsets,
                               consistent=not args.least_squares, cutoff=args.cutoff, holdout=args.holdout,
                               velocity=args.velocity, prior_weight=args.prior_weight, max_gap=args.max_gap,
                               topic=args.topic)
        print(found[mode].summary())
        if args.plots is not None:
            found[mode].figure(args.plots / f"{mode}.png")
            print(f"wrote {args.plots / f'{mode}.png'}")
    if args.bank_out is not None:
        ModeBank.from_identification(found, robot).save(args.bank_out)
        print(f"wrote {args.bank_out}")
    return 0


def _list(args: argparse.Namespace) -> int:
    print("robots (Robot.from_example):")
    for name in Robot.examples():
        print(f"  {name}")
    print("scenarios (piecewise-adaptive run NAME):")
    for name in bundled_scenarios():
        print(f"  {name:<26} {load_scenario(name).description}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from piecewise_adaptive.plotting import plot_error_comparison, plot_result  # noqa: PLC0415
    from piecewise_adaptive.viz import animate  # noqa: PLC0415

    out: Path = args.out
    _check_folder(out, "demo --out")
    out.mkdir(parents=True, exist_ok=True)
    progress = not args.quiet
    runs = {}
    for label, name in (("mode bank", "thesis_case1_adaptive"), ("single estimate", "thesis_case1_existing")):
        result = load_scenario(name).run(progress=progress)
        runs[label] = result
        plot_result(result, out / f"{name}.png")
        result.save(out / f"{name}.npz")
        print(f"\n{name} ({label}):\n{result.visits()}")
    plot_error_comparison(runs, out / "thesis_case1_comparison.png", "Thesis Case I: mode bank vs single estimate")
    animate(runs["mode bank"], out / "thesis_case1_adaptive.html")
    ur5 = load_scenario("ur5_payload_cycle").run(progress=progress)
    plot_result(ur5, out / "ur5_payload_cycle.png")
    ur5.save(out / "ur5_payload_cycle.npz")
    animate(ur5, out / "ur5_payload_cycle.html")
    print(f"\nur5_payload_cycle:\n{ur5.visits()}")
    print(f"\nwrote plots and runs into {out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
