"""The command line of ``ti-encircle sweep``: its options, and the run that validates every case,
runs the unfinished ones on the chosen executor and says what it wrote (Ctrl-C or SIGTERM ends with
the finished cases on disk; a rerun resumes).
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

from ..studies.resume import read_json
from ..studies.sweep import RESULTS_JSON, build_cases, load_experiment, run_sweep

__all__ = ["add_sweep_arguments", "run_sweep_cli"]


def add_sweep_arguments(p) -> None:
    """Add the arguments of ``ti-encircle sweep`` to an argparse parser."""
    p.description = ("Run a parameter study from an experiment file (a base scenario and axes or "
                     "cases, optionally repeated over seeds); one row per run in results.csv and "
                     "results.json, figures at the end. Resumable: a rerun skips finished cases.")
    p.add_argument("experiment", help="experiment YAML file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a config key of every case, after the experiment's base overrides, "
                        "e.g. --set integration.t_final=5 (repeatable; value parsed as YAML; not a "
                        "swept or seeded key)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default: the experiment's output.dir, else "
                        "out/sweep/<file stem>)")
    p.add_argument("--force", action="store_true",
                   help="write into a directory that holds another experiment's results (or "
                        "other files), discarding the previous sweep files and starting over")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no per-case lines")
    from ..plots.style import add_figure_arguments

    add_figure_arguments(p)
    from ..studies.executors import add_executor_arguments

    add_executor_arguments(p, "cases")


def _sigterm_as_interrupt(signum, frame):  # pragma: no cover - exercised by a real kill
    raise KeyboardInterrupt


def run_sweep_cli(args) -> int:
    """``ti-encircle sweep``: validate every case, run the unfinished ones, write the files."""
    from ..plots.style import figure_options

    fig_opts = figure_options(args)
    exp = load_experiment(args.experiment)
    cases = build_cases(exp, args.experiment, list(args.set or []))
    stem = Path(args.experiment).stem
    out = Path(args.out or exp.output.dir or Path("out/sweep") / stem)
    from ..studies.executors import InProcessExecutor, executor_from_args

    executor = executor_from_args(args)
    if not args.quiet and not isinstance(executor, InProcessExecutor):
        print(f"ti-encircle sweep: running the cases on a {executor.description}", file=sys.stderr)
    old = None
    try:  # kill (SIGTERM) ends like Ctrl-C: the finished cases are on disk, temp files removed
        old = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    except ValueError:  # not the main thread
        pass
    try:
        with executor:
            result = run_sweep(exp, args.experiment, cases, out, force=args.force,
                               quiet=args.quiet, figures=not args.no_figures, **fig_opts,
                               executor=executor)
    except KeyboardInterrupt:
        done = read_json(out / RESULTS_JSON)
        done = done if isinstance(done, dict) else {}
        print(f"ti-encircle sweep: interrupted; {done.get('n_rows', 0)} of {len(cases)} cases are "
              f"saved in {out}/; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    print(f"{len(cases)} cases: ran {result['ran']}, skipped {result['skipped']} (finished before)"
          + (f", {len(result['failed'])} failed" if result["failed"] else ""))
    print(f"wrote {out}/: " + ", ".join(sorted(p.name for p in result["written"])))
    if result["failed"]:
        print("ti-encircle sweep: error: failed runs (recorded with status 'failed'; a rerun tries "
              "them again):\n" + "\n".join(f"  - {f}" for f in result["failed"]), file=sys.stderr)
        return 2
    return 0
