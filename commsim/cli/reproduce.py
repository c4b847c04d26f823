"""``commsim reproduce``: run the study's design and report it side by side with the study.

The design (five approaches × the study's conditions) ships as package data
(:mod:`commsim.experiments.catalog`). Approaches not
registered yet are skipped with a note, so the command works at every stage of the project.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from commsim.config.errors import ConfigError

__all__ = ["DEFAULT_OUT", "DEFAULT_TRIALS", "add_parser", "load_design", "main",
           "registered_only"]

DEFAULT_TRIALS = 3
"""Trials per cell without ``--trials`` (the study ran 50)."""
DEFAULT_OUT = "results/reproduce"
"""Results folder without ``--out``."""


def add_parser(sub) -> argparse.ArgumentParser:
    """Register the ``reproduce`` subcommand.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``add_subparsers()`` object of the ``commsim`` parser.

    Returns
    -------
    argparse.ArgumentParser
        The command's parser (:func:`commsim.cli.main.build_parser` adds the common
        flags).
    """
    p = sub.add_parser("reproduce", help="run the study's design and compare with the study",
                       description="Run the study's experimental design (5 approaches; "
                                   "baseline, 200 and 300 obstacles, 2/4/6 ground-robot "
                                   "failures, 4 and 16 robots), write the report with the "
                                   "side-by-side comparison, and print a summary.")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, metavar="N",
                   help=f"trials per approach and condition (default {DEFAULT_TRIALS}; "
                        "the study used 50)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786), or 'local' "
                        "(needs the dask extra: pip install 'commsim[dask]')")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"results folder (default ./{DEFAULT_OUT}); the report goes to "
                        "OUT/report")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in OUT, running only missing trials")
    p.add_argument("--design", metavar="TOML",
                   help="another design file in the sweep format (default: the study's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--viewer", action="store_true",
                   help="also replay one example trial per approach (commsim view), linked "
                        "from the report")
    from commsim.cli.report import add_figure_flags

    add_figure_flags(p)
    return p


def load_design(path: str | Path | None = None):
    """The study's design as a :class:`~commsim.experiments.config.SweepConfig`, or the
    design in ``path``.

    Parameters
    ----------
    path : str or Path, optional
        A sweep TOML file; default the shipped design
        (:func:`~commsim.experiments.catalog.design_path`).

    Returns
    -------
    SweepConfig

    Raises
    ------
    ConfigError
        Naming the file or the bad key.

    Examples
    --------
    >>> cfg = load_design()
    >>> cfg.axes["approach"][:2], len(cfg.conditions)
    (['random_walk', 'beacons'], 8)
    """
    from commsim.config.scenario import load_toml
    from commsim.experiments.catalog import design_path
    from commsim.experiments.config import SweepConfig

    if path is not None:
        return SweepConfig.from_dict(load_toml(path))
    return SweepConfig.from_dict(load_toml(design_path()))


def registered_only(config):
    """The design restricted to registered approaches, and the names it skipped.

    Parameters
    ----------
    config : SweepConfig
        A design with an ``approach`` axis (a design without one is returned as it is).

    Returns
    -------
    (SweepConfig, list of str)
        The config with only registered approaches on its axis, and the others.

    Raises
    ------
    ConfigError
        Naming ``approach``, if none of the design's approaches is registered.
    """
    from commsim.engine import registry

    known = set(registry.names())
    wanted = config.axes.get("approach", [])
    keep = [a for a in wanted if a in known]
    skipped = [a for a in wanted if a not in known]
    if wanted and not keep:
        raise ConfigError("approach", f"none of the design's approaches is registered "
                                      f"({', '.join(wanted)})")
    axes = dict(config.axes)
    if wanted:
        axes["approach"] = keep
    return dataclasses.replace(config, axes=axes), skipped


def main(args) -> int:
    """Run the design, write the report and print the comparison.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line, after :func:`commsim.cli.common.setup`.

    Returns
    -------
    int
        0.

    Raises
    ------
    ConfigError
        Naming the flag (``--trials``, ``--workers``, ``--dpi``, ``--scheduler``,
        ``--out``, ``--out/report``) or the design's bad key; all checked before any trial
        runs.
    SweepInterrupted
        On Ctrl-C or SIGTERM; finished trials are kept (:func:`commsim.cli.main.main`
        prints how to resume).
    """
    from commsim.analysis.report import (
        analyse,
        censored_lines,
        compact_side_by_side,
        write_report,
    )
    from commsim.analysis.results import approach_label
    from commsim.cli.common import progress_enabled
    from commsim.cli.outputs import check_results
    from commsim.cli.report import check_report_out, load_results, report_options
    from commsim.config.limits import check_workers
    from commsim.experiments.config import check_count
    from commsim.experiments.plan import expand
    from commsim.experiments.run import require_dask, run_sweep

    check_count(args.trials, "--trials")
    if args.workers is not None:
        check_count(args.workers, "--workers")
        check_workers(args.workers)
    options = report_options(args)
    if args.scheduler is not None:
        require_dask("--scheduler")
    config, skipped = registered_only(load_design(args.design))
    config = dataclasses.replace(config, replicates=args.trials, out=str(args.out),
                                 plugins=[*config.plugins, *args.plugin])
    trials = expand(config)  # validates every condition before anything is written
    check_results(args.out, "--out")
    check_report_out(Path(args.out) / "report", args.out, "--out/report")
    n_cond = len(config.conditions or [{}])
    approaches = config.axes.get("approach", [])
    if skipped:
        print(f"note: skipping approaches not implemented yet: "
              f"{', '.join(approach_label(a) for a in skipped)}")
    print(f"reproducing {config.name}: {len(approaches)} approach(es) × {n_cond} conditions "
          f"× {args.trials} trials = {len(trials)} trials → {args.out}"
          + ("" if args.trials >= 50 else "  (the study used 50 trials; --trials 50)"))
    start = time.perf_counter()
    # interrupted, it raises SweepInterrupted: commsim.cli.main says how to resume
    out = run_sweep(config, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, progress=progress_enabled(args), out=args.out)
    elapsed = time.perf_counter() - start
    results = load_results(out)
    analysis = analyse(results, compare=True)
    report_dir = write_report(results, Path(out) / "report", analysis=analysis,
                              title=f"commsim reproduce: {config.name} "
                                    f"({args.trials} trials per cell)", options=options)
    if args.viewer:
        from commsim.cli.view import add_viewers

        add_viewers(config, report_dir)
    print()
    print(compact_side_by_side(analysis.side))
    n_failed = len(results.failed)
    print()
    print(f"{len(results.ok)} trials ok ({len(results.censored)} of them censored: cut at "
          f"max_ticks, left out of T), {n_failed} failed, in {elapsed:.0f} s.")
    for line in censored_lines(results):
        print(line)
    print(f"report: {report_dir / 'report.html'}")
    print(f"        {report_dir / 'report.md'} (figures in {report_dir / 'figures'})")
    return 0
