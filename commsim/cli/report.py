"""``commsim report``: the statistical comparison report of a results folder."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from commsim.atomic import MARKER, write_json
from commsim.cli.outputs import check_folder
from commsim.config.errors import ConfigError

__all__ = ["BANDS", "DPI", "FIGURE_WORKERS", "FORMATS", "LEGACY_REPORT", "PALETTES",
           "add_figure_flags", "add_parser", "check_report_out", "load_results", "main",
           "report_options", "scenario_defaults"]

FIGURE_WORKERS = 4
"""Most processes that draw a report's figures (the command's ``--workers``, else every
core): there are about fifteen figures."""


def add_parser(sub) -> argparse.ArgumentParser:
    """Register the ``report`` subcommand.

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
    p = sub.add_parser("report", help="build the statistics report of a sweep's results",
                       description="Write report.md, report.html (self-contained), figures/ "
                                   "and tables/ (CSV and LaTeX) for a results folder: the "
                                   "headline, M, SD and 95 % CI tables, "
                                   "Kruskal-Wallis, pairwise Mann-Whitney U with Holm, "
                                   "Vargha-Delaney A12, seaborn figures, and the comparison "
                                   "with the study where a condition matches its own.")
    p.add_argument("results", metavar="RESULTS_DIR", help="results folder of a sweep")
    p.add_argument("--out", help="report folder (default: RESULTS_DIR/report)")
    p.add_argument("--title", default=None, help="report title")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    add_figure_flags(p)
    return p


FORMATS, BANDS, PALETTES, DPI = ("png", "pdf", "svg"), ("minmax", "ci", "none"), \
    ("study", "colorblind"), 110
"""The choices of :mod:`commsim.analysis.figures`, repeated here so that building the
parser does not import matplotlib (a test keeps them equal)."""


def add_figure_flags(p: argparse.ArgumentParser) -> None:
    """The report's figure flags: --format, --dpi, --band, --palette.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser (``report``, ``reproduce``, ``study``).
    """
    p.add_argument("--format", choices=FORMATS, default="png",
                   help="figure file format (default png; a PDF also gets a PNG preview for "
                        "the HTML page)")
    p.add_argument("--dpi", type=int, default=DPI, metavar="N",
                   help=f"resolution of raster figures (default {DPI})")
    p.add_argument("--band", choices=BANDS, default="minmax",
                   help="band around the mean of alpha(t): min-max over trials as in the "
                        "study's figures (default), the 95 %% CI of the mean, or none")
    p.add_argument("--palette", choices=PALETTES, default="study",
                   help="colours per approach: the study's (gray, green, yellow, purple, "
                        "red; default) or seaborn's colour-blind palette")


def report_options(args):
    """The :class:`~commsim.analysis.report.ReportOptions` of the figure flags.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line, after :func:`commsim.cli.common.setup`.

    Returns
    -------
    ReportOptions

    Raises
    ------
    ConfigError
        Naming ``--dpi`` if it is outside 20–1200.
    """
    from commsim.analysis.report import ReportOptions

    if not 20 <= args.dpi <= 1200:
        raise ConfigError("--dpi", f"must be between 20 and 1200 (got {args.dpi})")
    workers = getattr(args, "workers", None) or os.cpu_count() or 1  # figures in parallel
    return ReportOptions(fmt=args.format, dpi=args.dpi, band=args.band, palette=args.palette,
                         workers=min(workers, FIGURE_WORKERS))


def scenario_defaults(manifest: dict, keys) -> dict:
    """Values of ``keys`` (dotted) in the sweep's base scenario, for cells a sweep left open.

    Parameters
    ----------
    manifest : dict
        The sweep's manifest (:func:`commsim.experiments.store.load_manifest`).
    keys : iterable of str
        Dotted scenario keys.

    Returns
    -------
    dict
        Key -> scalar value of the resolved base scenario (the default scenario if the
        base no longer validates); keys without a scalar value are left out.
    """
    from commsim.config.scenario import Scenario

    base = (manifest.get("config") or {}).get("base") or {}
    try:
        resolved = Scenario.from_dict(base).to_dict()
    except ConfigError:
        resolved = Scenario().to_dict()
    out = {}
    for key in keys:
        d = resolved
        for part in key.split("."):
            d = d.get(part) if isinstance(d, dict) else None
        if d is not None and not isinstance(d, dict | list):
            out[key] = d
    return out


def load_results(results_dir: str | Path):
    """A :class:`commsim.analysis.results.ResultSet` from a results folder.

    The summaries, the α(t) series thinned to every 25th step, the sweep's condition keys
    and the base scenario's values of them (and of the study's keys) as defaults. Works
    on a finished, running or killed sweep.

    Parameters
    ----------
    results_dir : str or Path
        The sweep's results folder.

    Returns
    -------
    ResultSet

    Raises
    ------
    ConfigError
        Naming ``RESULTS_DIR`` if the folder is missing, a file, or holds no trials yet;
        naming the folder or file if it is not a results folder or is damaged.

    Examples
    --------
    >>> import tempfile
    >>> from commsim.experiments.config import SweepConfig
    >>> from commsim.experiments.run import run_sweep
    >>> cfg = SweepConfig(name="tiny", base={"max_ticks": 20}, axes={"robots": [2, 4]},
    ...                   conditions=[], replicates=1, out="results/tiny")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     rs = load_results(run_sweep(cfg, workers=1, progress=False, out=tmp + "/tiny"))
    >>> rs.keys, rs.conditions, len(rs.ok), len(rs.censored)
    (['robots'], ['baseline', 'robots=4'], 2, 2)
    """
    from commsim.analysis.reference import load_reference, reference_keys
    from commsim.analysis.results import ResultSet
    from commsim.experiments.store import load_alpha, load_manifest, load_summaries

    root = Path(results_dir)
    if not root.is_dir():
        raise ConfigError("RESULTS_DIR", f"no such results folder: {root}" if not root.exists()
                          else f"{root} is a file, not a results folder")
    manifest = load_manifest(root)
    summaries = load_summaries(root)
    if summaries.empty:
        raise ConfigError("RESULTS_DIR", f"{root} holds no trials yet")
    keys = [k for k in manifest.get("condition_keys", []) if k != "approach"]
    defaults = scenario_defaults(manifest, [*keys, *reference_keys(load_reference())])
    alpha = load_alpha(root, conditions=False, every=25)  # thinned as it is read
    return ResultSet(summaries, alpha, source=str(root), defaults=defaults,
                     condition_columns=keys)


def check_report_out(out: str | Path, results_dir: str | Path, flag: str = "--out") -> Path:
    """The report folder must be new, empty or an earlier report of the same results,
    and neither the results folder itself nor its ``parts`` folder.

    A report folder written before reports carried a marker is adopted (given one) when
    it is ``RESULTS_DIR/report``.

    Parameters
    ----------
    out : str or Path
        The report folder.
    results_dir : str or Path
        The results folder it reports on.
    flag : str
        The option that gave ``out``, for the error; default ``--out``.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        Naming ``flag``: the folder is inside the results folder, cannot be written, or
        holds anything but a report of these results.
    """
    from commsim.analysis.report import report_marker

    out, root = Path(out), Path(results_dir)
    resolved = out.resolve()
    if resolved == root.resolve() or (root / "parts").resolve() in [resolved,
                                                                     *resolved.parents]:
        raise ConfigError(flag, f"{out} is inside the results folder {root}; the report "
                                f"goes to {root / 'report'} or a folder of its own")
    marker = report_marker(root)
    if resolved == (root / "report").resolve() and _legacy_report(out):
        write_json(out / MARKER, marker)  # a report of these results, from before markers
    return check_folder(out, flag, marker)


LEGACY_REPORT = {"report.md", "report.html", "figures"}
"""What a report folder held before reports carried a marker."""


def _legacy_report(folder: Path) -> bool:
    """Whether ``folder`` is a report an earlier commsim wrote: no marker, exactly its
    three entries, and a Markdown file that opens with a commsim report's title."""
    if not folder.is_dir() or (folder / MARKER).exists():
        return False
    if {p.name for p in folder.iterdir()} != LEGACY_REPORT or not (folder / "figures").is_dir():
        return False
    try:
        with open(folder / "report.md", encoding="utf-8") as fh:
            return fh.readline().startswith("# commsim")
    except (OSError, UnicodeDecodeError):
        return False


def main(args) -> int:
    """Build the report and say where it is.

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
        As :func:`report_options`, :func:`load_results` and :func:`check_report_out`;
        all checked before anything is written.
    """
    from commsim.analysis.report import analyse, compact_side_by_side, write_report
    from commsim.cli.common import progress_enabled
    from commsim.experiments.progress import Progress

    options = report_options(args)
    out = Path(args.out) if args.out else Path(args.results) / "report"
    results = load_results(args.results)
    check_report_out(out, args.results, "--out" if args.out else "RESULTS_DIR/report")
    title = args.title or f"commsim report: {Path(args.results).resolve().name}"
    with Progress(3, "report: reading the results", progress_enabled(args), unit="stage",
                  failures=False) as bar:
        bar.update()  # read above, before the output folder was checked
        bar.describe(f"report: tests and intervals ({len(results.ok)} trials)")
        analysis = analyse(results)
        bar.update()
        bar.describe("report: writing the report and figures")
        write_report(results, out, title=title, analysis=analysis, options=options)
        bar.update()
    if analysis.side is not None:
        print(compact_side_by_side(analysis.side))
    print(f"{len(results.ok)} trials ok ({len(results.censored)} censored), "
          f"{len(results.failed)} failed.")
    print(f"report: {out / 'report.html'}  (Markdown: {out / 'report.md'}, "
          f"figures: {out / 'figures'})")
    return 0
