"""The statistical comparison report of a sweep, in Markdown and self-contained HTML.

:func:`analyse` turns a :class:`~commsim.analysis.results.ResultSet` into tables: M, SD
and 95 % CI per condition and approach; Kruskal–Wallis; pairwise Mann–Whitney U with Holm
and A12; and, where a condition is one the study ran, the side-by-side comparison with the
study's published cells and a verdict per cell (:mod:`commsim.analysis.agreement`).
:func:`write_report` writes ``report.md``, ``report.html``, ``figures/`` and ``tables/``
(every table as CSV and LaTeX) into a folder, atomically: everything is built in a
temporary sibling folder whose files are published into the target only when complete,
and only into a new folder or an earlier report of the same results.

The report reads top down: contents, the headline (how many published cells agree, which
do not, censored and failed trials), the figures, the comparison per condition, then the
trial counts, the descriptive tables and the tests.

Failed trials (the simulation raised) are counted and listed but never enter the
statistics. Censored trials (cut at ``max_ticks``) are counted in every table; their T is
left out of every T statistic, while their α and ρ are kept. No test or effect size is
computed for a group of fewer than :data:`~commsim.analysis.agreement.MIN_N` trials.
"""

from __future__ import annotations

import datetime as _dt
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from commsim.atomic import atomic_dir

from . import figures
from .agreement import LEVEL, MIN_N, add_verdicts, headline
from .document import Contents, Figure, Heading, Text, to_html, to_markdown, write_tables
from .figure_jobs import FigureJobs
from .reference import NOT_IN_STUDY, load_reference, side_by_side
from .results import (
    METRIC_LABELS,
    TIME_METRICS,
    ResultSet,
    approach_label,
    format_value,
)
from .stats import METRICS, holm, summarize, tests_by_condition
from .tables import (
    CENSOR_NOTE,
    bootstrap_table,
    comparison_table,
    counts_table,
    descriptive_table,
    fmt,
    fmt_ci,
    fmt_p,
    kruskal_table,
    mean_sd,
    pairs_table,
    ratio_text,
    slug,
    symbol,
    trial_list,
)

EFFECT_FIGURES = {"faults.ground": ("fault_tolerance", "Fault tolerance"),
                  "robots": ("scalability", "Scalability"),
                  "obstacles": ("obstacle_density", "Obstacle density")}
"""File stem and title of the effect figure of each of the study's condition keys."""

@dataclass(frozen=True)
class ReportOptions:
    """How the report draws its figures.

    Attributes
    ----------
    fmt : {"png", "pdf", "svg"}
        Figure file format (a PDF also gets a PNG preview for the HTML page).
    dpi : int
        Resolution of raster figures.
    band : {"minmax", "ci", "none"}
        The band around the mean of α(t).
    palette : {"study", "colorblind"}
        Colours per approach.
    workers : int
        Processes that draw the figures (:class:`~.figure_jobs.FigureJobs`); the files are
        the same whatever the number.

    Raises
    ------
    ValueError
        If a field is outside its choices, ``dpi`` outside 20–1200 or ``workers`` below 1.
    """

    fmt: str = "png"
    dpi: int = figures.DPI
    band: str = "minmax"
    palette: str = "study"
    workers: int = 1

    def __post_init__(self):
        if self.fmt not in figures.FORMATS:
            raise ValueError(f"format must be one of {', '.join(figures.FORMATS)}")
        if self.band not in figures.BANDS:
            raise ValueError(f"band must be one of {', '.join(figures.BANDS)}")
        if self.palette not in figures.PALETTES:
            raise ValueError(f"palette must be one of {', '.join(figures.PALETTES)}")
        if int(self.workers) < 1:
            raise ValueError("workers must be at least 1")
        if not 20 <= self.dpi <= 1200:
            raise ValueError("dpi must be between 20 and 1200")


@dataclass
class Analysis:
    """Every table of a report, unformatted (numbers, not strings); see :func:`analyse`."""

    results: ResultSet
    """The trials the tables were computed from."""
    summary: pd.DataFrame
    """Long: condition, keys, approach, metric, n, n_censored, mean, sd, ci_lo, ci_hi,
    shapiro_p, boot_*. For T, ``n`` counts finished trials only."""
    kruskal: pd.DataFrame
    """Kruskal–Wallis per condition and metric: condition, metric, H, df, p, n, note."""
    pairs: pd.DataFrame
    """Pairwise Mann–Whitney U per condition and metric (see :func:`gate_tests`)."""
    side: pd.DataFrame | None
    """Side-by-side with the study and its verdicts, or None when no condition matches."""


def _order(df: pd.DataFrame, results: ResultSet) -> pd.DataFrame:
    """Sort rows by condition (baseline first), approach (study order) and metric."""
    if df.empty:
        return df
    keys = {"condition": {c: i for i, c in enumerate(results.conditions)},
            "approach": {a: i for i, a in enumerate(results.approaches)},
            "metric": {m: i for i, m in enumerate(METRICS)}}
    cols = [c for c in keys if c in df.columns]
    return df.sort_values(cols, key=lambda s: s.astype(object).map(keys[s.name]).fillna(99),
                          kind="stable").reset_index(drop=True)


def _censored_counts(results: ResultSet, by: list[str]) -> pd.DataFrame:
    ok = results.ok.assign(n_censored=lambda d: (~d["finished"].astype(bool)).astype(int))
    return ok.groupby(by, sort=False, dropna=False, observed=True)["n_censored"].sum() \
        .reset_index()


def gate_tests(kw: pd.DataFrame, pairs: pd.DataFrame, stat: pd.DataFrame,
               min_n: int = MIN_N) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Blank every test and effect size that involves a group of fewer than ``min_n``.

    Kruskal–Wallis rows get H = p = NaN and a note; pairwise rows lose U, p, A12 and the
    effect label, and Holm is recomputed over the pairs still tested.

    Parameters
    ----------
    kw, pairs : DataFrame
        From :func:`commsim.analysis.stats.tests_by_condition` grouped by ``condition``.
    stat : DataFrame
        The trials the tests were computed from (:attr:`ResultSet.for_stats`): a group's
        size is its number of non-NaN values of the metric.
    min_n : int
        Smallest group that is tested; default :data:`~commsim.analysis.agreement.MIN_N`.

    Returns
    -------
    (DataFrame, DataFrame)
        Copies of ``kw`` and ``pairs``; ``pairs`` gains a ``note`` column and its
        ``significant`` is recomputed at :data:`~commsim.analysis.agreement.LEVEL`.
    """
    kw, pairs = kw.copy(), pairs.copy()
    if len(kw):
        smallest = {}
        for (cond, _appr), g in stat.groupby(["condition", "approach"], observed=True):
            for m in METRICS:
                if m in g:
                    smallest[(str(cond), m)] = min(smallest.get((str(cond), m), 1 << 30),
                                                   int(g[m].notna().sum()))
        small = [smallest.get((str(c), m), 0) < min_n
                 for c, m in zip(kw["condition"], kw["metric"], strict=True)]
        small = np.array(small, dtype=bool)
        kw.loc[small, ["H", "p"]] = np.nan
        kw.loc[small, "note"] = f"not tested: a group has fewer than {min_n} trials"
    if len(pairs):
        small = (pairs["n_a"] < min_n) | (pairs["n_b"] < min_n)
        pairs.loc[small, ["U", "p", "p_holm", "A12"]] = np.nan
        pairs.loc[small, "magnitude"] = ""
        pairs["note"] = np.where(small, f"not tested: fewer than {min_n} trials", "")
        for _, idx in pairs.groupby(["condition", "metric"], observed=True).groups.items():
            sub = pairs.loc[idx]
            pairs.loc[idx, "p_holm"] = holm(sub["p"].to_numpy())
        pairs["significant"] = (pairs["p_holm"] < LEVEL).where(pairs["p_holm"].notna(), False)
    return kw, pairs


def analyse(results: ResultSet, reference: pd.DataFrame | None = None,
            compare: bool | None = None) -> Analysis:
    """Compute the report's tables.

    Parameters
    ----------
    results : ResultSet
        The trials; only successful ones enter the statistics, and the T of censored ones
        never does (:attr:`ResultSet.for_stats`).
    reference : DataFrame, optional
        The study's values (default: the packaged tables, :func:`load_reference`).
    compare : bool, optional
        Include the side-by-side comparison. ``None``: only if some condition of ours
        matches one the study published.

    Returns
    -------
    Analysis
        The summary (every condition × approach × metric), the gated tests and the
        side-by-side table with verdicts (None when not compared).

    Raises
    ------
    ValueError
        If the packaged reference table cannot be read in either layout.

    Examples
    --------
    Condition columns missing from the records count as the study's baseline, so ten
    trials are enough to be compared with the study:

    >>> from commsim.analysis.results import ResultSet
    >>> rows = pd.DataFrame({
    ...     "approach": ["beacons"] * 5 + ["predetermined"] * 5, "seed": [1, 2, 3, 4, 5] * 2,
    ...     "alpha": [91.0, 93.5, 90.2, 94.1, 92.7, 99.0, 99.5, 98.8, 99.9, 99.2],
    ...     "rho": [-3.1, -2.9, -3.4, -3.0, -2.8, -1.2, -1.1, -1.3, -1.0, -1.2],
    ...     "T": [4210, 3990, 4400, 4105, 4320, 3380, 3402, 3391, 3377, 3410]})
    >>> a = analyse(ResultSet(rows))
    >>> a.summary[["approach", "metric", "n", "mean"]].head(3)
      approach metric  n     mean
    0  beacons  alpha  5    92.30
    1  beacons    rho  5    -3.04
    2  beacons      T  5  4205.00
    >>> a.side[["approach", "metric", "study_mean", "verdict"]].tail(2)
            approach metric  study_mean  verdict
    4  predetermined    rho       -2.93  differs
    5  predetermined      T     3391.60   agrees
    >>> analyse(ResultSet(rows), compare=False).side is None
    True
    """
    stat = results.for_stats
    by = ["condition", *results.all_keys, "approach"]
    summary = summarize(stat, by)
    summary = summary.merge(_censored_counts(results, by), on=by, how="left")
    summary["n_censored"] = summary["n_censored"].fillna(0).astype(int)
    summary = _order(summary, results)
    kw, pairs = tests_by_condition(stat, ["condition"])
    kw, pairs = gate_tests(kw, pairs, stat)
    side = None
    if compare is not False:
        reference = load_reference() if reference is None else reference
        side = side_by_side(summary, reference, results.all_keys, results.defaults)
        side = _order(add_verdicts(side), results)
        if compare is None and (side.empty or (side["source"] == NOT_IN_STUDY).all()):
            side = None
    return Analysis(results, summary, _order(kw, results), _order(pairs, results), side)


# ---------------------------------------------------------------------------- formatting


RULE_TEXT = (
    f"**Verdict rule.** *Mean:* Welch's t-test of our trials against the study's published M, "
    f"SD and n = 50, two-sided; the cell **agrees** when p ≥ {LEVEL} (no evidence of a "
    "difference). Where the study prints no SD (T at 4 and 16 robots) its mean is taken as "
    "exact and a one-sample t-test is used; where both SDs are 0 the means must be equal to "
    "the study's printed precision (test *exact*). *Spread:* the SD ratio ours / study's "
    f"with the two-sided F-test at {LEVEL}; both SDs 0 agree, exactly one SD of 0 differs. "
    f"Cells with fewer than {MIN_N} of our trials are not tested. The study prints no CI "
    "for T; the T CIs marked * are derived from its M, SD and n (t-based).")
"""The verdict rules in a paragraph, as the report prints them."""


def headline_blocks(analysis: Analysis) -> list:
    """The headline: agreement with the study, cells that differ, censored and failed.

    Parameters
    ----------
    analysis : Analysis
        The report's tables.

    Returns
    -------
    list
        :class:`~commsim.analysis.document.Text` blocks; the agreement part only when
        ``analysis.side`` is not None.
    """
    res = analysis.results
    blocks: list = []
    if analysis.side is not None:
        h = headline(analysis.side)
        blocks.append(Text(f"**{h.sentence()}**"))
        if len(h.differing):
            lines = []
            for r in h.differing.itertuples(index=False):
                lines.append(f"- {r.condition}, {approach_label(r.approach)}, {symbol(r.metric)}: "
                             f"ours {mean_sd(r.mean, r.sd, r.metric)} against "
                             f"{mean_sd(r.study_mean, r.study_sd, r.metric)} "
                             f"({_test_text(r)})")
            blocks.append(Text("Cells whose mean differs from the study's:"))
            blocks.append(Text("\n".join(lines)))
        blocks.append(Text(RULE_TEXT))
    n_cens, n_fail = len(res.censored), len(res.failed)
    text = (f"{len(res.summaries)} trials: {len(res.ok)} successful, {n_fail} failed, "
            f"{n_cens} censored (successful but cut at max_ticks).")
    if n_cens:
        text += " " + CENSOR_NOTE
    blocks.append(Text(text))
    return blocks


def _test_text(r) -> str:
    """``Welch t, p = 0.03``; ``p < 1e-16`` below double resolution; the bare test name
    where there is no p (an exact comparison)."""
    if pd.isna(r.p):
        return str(r.test)
    p = fmt_p(r.p)
    return f"{r.test}, p < {p[1:]}" if p.startswith("<") else f"{r.test}, p = {p}"


def compact_side_by_side(side: pd.DataFrame | None) -> str:
    """The comparison with the study for a terminal: every published cell, the headline
    and the cells that differ.

    One line per condition, approach and metric: n (censored), our M (SD) and CI, the
    study's M (SD) and CI, the difference, the p-value, the verdict on the mean, and the
    SD ratio with its verdict. Rows of conditions the study did not run are counted in
    one closing line.

    Parameters
    ----------
    side : DataFrame or None
        :attr:`Analysis.side`.

    Returns
    -------
    str
        Lines without trailing blanks and without a final newline; a one-line pointer to
        the report when ``side`` is None or empty.
    """
    if side is None or side.empty:
        return "No condition matches one the study published; see the report."
    pub = side[side["study_mean"].notna()]
    lines = []
    if len(pub):
        aw = max(len(approach_label(a)) for a in pub["approach"])
        cw = max(len(str(c)) for c in pub["condition"])
        head = (f"{'condition':<{cw}} {'approach':<{aw}} {'':1} {'n(c)':>6} "
                f"{'ours M (SD)':>17} {'ours 95% CI':>20} {'study M (SD)':>17} "
                f"{'study 95% CI':>20} {'diff':>8} {'p':>8} {'mean':<10} {'SD ratio':>8} "
                "spread")
        lines += ["The study against ours, every published cell (n(c): our trials "
                  "(censored); T over finished trials):", head, "-" * len(head)]
        for r in pub.itertuples(index=False):
            m = r.metric
            nc = f"{int(r.n)}({int(r.n_censored)})"
            ratio = ratio_text(r.sd_ratio)
            lines.append(
                f"{str(r.condition):<{cw}} {approach_label(r.approach):<{aw}} {symbol(m):1} "
                f"{nc:>6} {mean_sd(r.mean, r.sd, m):>17} {fmt_ci(r.ci_lo, r.ci_hi, m):>20} "
                f"{mean_sd(r.study_mean, r.study_sd, m):>17} "
                f"{fmt_ci(r.study_ci_lo, r.study_ci_hi, m):>20} {fmt(r.diff, m):>8} "
                f"{fmt_p(r.p):>8} {r.verdict:<10} {ratio:>8} {r.spread}")
        h = headline(side)
        lines += ["", *textwrap.wrap(h.sentence(), width=100)]
        if len(h.differing):
            lines.append("Cells that differ in mean:")
            for r in h.differing.itertuples(index=False):
                lines.append(f"  {r.condition} / {approach_label(r.approach)} / "
                             f"{symbol(r.metric)}: "
                             f"ours {fmt(r.mean, r.metric)}, study {fmt(r.study_mean, r.metric)}"
                             f" ({_test_text(r)})")
    rest = side[side["study_mean"].isna()]
    if len(rest):
        conds = list(dict.fromkeys(str(c) for c in rest["condition"]))
        lines += textwrap.wrap(f"{len(conds)} more condition(s) ran ({', '.join(conds)}) that "
                               "the study did not: see the report.", width=100)
    return "\n".join(line.rstrip() for line in lines)


def censored_lines(results: ResultSet) -> list[str]:
    """One line per censored trial, for a terminal.

    Parameters
    ----------
    results : ResultSet
        The trials.

    Returns
    -------
    list of str
        Condition, approach, seed, trial id and the cut-off T of each censored trial.
    """
    out = []
    for r in results.censored.itertuples(index=False):
        rec = r._asdict()
        out.append(f"  censored: {rec.get('condition')} / {approach_label(rec['approach'])} "
                   f"seed {rec.get('seed', '')} (trial {rec.get('trial_id', '')}): cut at "
                   f"T = {fmt(rec.get('T'), 'T')}")
    return out


# ---------------------------------------------------------------------------- assembly

def effect_slices(analysis: Analysis) -> dict[str, pd.DataFrame]:
    """For each varying condition key, the summary rows with every other key at baseline.

    Parameters
    ----------
    analysis : Analysis
        The report's tables.

    Returns
    -------
    dict of str to DataFrame
        Only keys with at least two numeric values in their slice (one effect figure
        each).
    """
    res = analysis.results
    out = {}
    for key in res.keys:
        mask = pd.Series(True, index=analysis.summary.index)
        for other in res.keys:
            if other != key:
                mask &= analysis.summary[other] == res.baseline[other]
        sub = analysis.summary[mask]
        # a line plot needs a numeric axis (not, say, a list of UAV failures)
        numeric = pd.to_numeric(sub[key], errors="coerce").notna().all()
        if sub[key].nunique() >= 2 and numeric:
            out[key] = sub
    return out


def _study_points(side: pd.DataFrame | None, sub: pd.DataFrame, key: str) -> pd.DataFrame | None:
    """The study's values at the cells of an effect slice, for the hollow markers."""
    if side is None:
        return None
    cols = ["condition", "approach", "metric"]
    pts = sub[[*cols, key]].merge(side[[*cols, "study_mean", "study_ci_lo", "study_ci_hi"]],
                                  on=cols, how="inner")
    pts = pts[pts["study_mean"].notna()]
    if pts.empty:
        return None
    return pts.rename(columns={"study_mean": "mean", "study_ci_lo": "ci_lo",
                               "study_ci_hi": "ci_hi"})


def build_blocks(analysis: Analysis, fig_dir: Path, title: str,
                 options: ReportOptions | None = None) -> list:
    """The report as a list of document blocks; writes the figures into ``fig_dir``.

    Parameters
    ----------
    analysis : Analysis
        The report's tables.
    fig_dir : Path
        Folder for the figure files; created if needed.
    title : str
        The first heading.
    options : ReportOptions, optional
        Figure format, resolution, band and palette; default :class:`ReportOptions()`.

    Returns
    -------
    list
        Blocks for :func:`~commsim.analysis.document.to_markdown` and
        :func:`~commsim.analysis.document.to_html`.
    """
    opts = options or ReportOptions()
    fig_dir.mkdir(parents=True, exist_ok=True)
    with FigureJobs(opts.workers) as jobs:
        blocks = _blocks(analysis, fig_dir, title, opts, jobs)
        jobs.wait()  # every figure written before anything reads it
    return blocks


def _blocks(analysis: Analysis, fig_dir: Path, title: str, opts: ReportOptions,
            jobs: FigureJobs) -> list:
    res = analysis.results
    df, ok = res.summaries, res.ok
    stat = res.for_stats
    approaches = [a for a in res.approaches if a in set(ok["approach"])] or res.approaches
    conditions = [c for c in res.conditions if c in set(ok["condition"].astype(str))]
    side = analysis.side

    def figure(draw, args: tuple, kwargs: dict, name: str, caption: str) -> Figure:
        path, preview = jobs.submit(draw, args, kwargs, fig_dir / name, opts.fmt, opts.dpi)
        return Figure(path, f"{fig_dir.name}/{path.name}", caption, preview)

    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    base = (f" (baseline: {', '.join(f'{k}={format_value(v)}' for k, v in res.baseline.items())})"
            if res.baseline else "")
    blocks: list = [Heading(title, 1), Text(
        f"Results: `{res.source or 'in-memory records'}`. Generated {now}. "
        f"Approaches: {', '.join(approach_label(a) for a in approaches)}. Conditions: "
        f"{', '.join(conditions) or 'none'}{base}."),
        Text("Metrics: **α** = coverage completeness, the percentage of the field's cells of "
             "0.25 m visited (higher is better); **ρ** = coverage uniformity, "
             "−√(Σ|v − median v| / visited cells) in √ticks (closer to 0 is more uniform); "
             "**T** = sweep time in ticks of 1/25 s (lower is faster)."),
        Contents(), Heading("Headline"), *headline_blocks(analysis)]

    blocks.append(Heading("Figures"))
    if side is not None:
        blocks.append(Text("Filled markers and boxes are ours; hollow markers with bars are "
                           "the study's published means and 95 % CIs."))
    for key, sub in effect_slices(analysis).items():
        name, label = EFFECT_FIGURES.get(key, (f"effect_{slug(key)}", f"Effect of {key}"))
        blocks.append(figure(figures.effect_plot, (sub, key, approaches),
                             {"title": label, "study": _study_points(side, sub, key),
                              "palette": opts.palette}, name,
                             f"{label}: mean of each metric against {key}, other condition "
                             "keys at baseline; error bars are t-based 95 % CIs (T over "
                             "finished trials)."))
    for metric in METRICS:
        if metric in stat.columns and len(stat):
            blocks.append(figure(figures.distributions, (stat, metric, approaches, conditions),
                                 {"study": side, "palette": opts.palette}, f"box_{metric}",
                                 f"Distribution of {METRIC_LABELS[metric]} per approach and "
                                 "condition (box: quartiles; whiskers: 1.5 IQR)"
                                 + (" over finished trials" if metric in TIME_METRICS else "")
                                 + "."))
    series = res.alpha_series()
    if series is not None and not series.empty:
        band = {"minmax": "min–max band", "ci": "95 % CI band of the mean",
                "none": "no band"}[opts.band]
        blocks.append(figure(figures.alpha_over_time, (series, approaches, conditions),
                             {"band": opts.band, "palette": opts.palette}, "alpha_over_time",
                             f"Coverage completeness α(t) per approach: "
                             f"mean over trials, {band}; a finished trial keeps its final α."))

    if side is not None:
        blocks.append(Heading("Comparison with the study"))
        blocks.append(Text(RULE_TEXT))
        for cond in [c for c in conditions if c in set(side["condition"].astype(str))]:
            if side[(side["condition"] == cond) & side["study_mean"].notna()].empty:
                continue
            blocks.append(Heading(f"Comparison: {cond}", 3))
            blocks.append(comparison_table(side, cond))
        rest = side[side["study_mean"].isna()]
        if len(rest):
            conds = ", ".join(dict.fromkeys(str(c) for c in rest["condition"]))
            blocks.append(Text(f"Conditions the study did not run: {conds}."))

    blocks += [Heading("Trials"), counts_table(df, res.approaches, res.conditions)]
    blocks.append(Heading("Censored trials", 3))
    if res.censored.empty:
        blocks.append(Text("No trial was censored: every successful trial met its "
                           "termination rule before max_ticks."))
    else:
        blocks.append(Text(CENSOR_NOTE))
        blocks.append(trial_list(res.censored, "censored",
                                  f"{len(res.censored)} censored trials (cut at max_ticks; "
                                  "T is the cut-off)", ("T", "alpha", "rho")))
    blocks.append(Heading("Failed trials", 3))
    if res.failed.empty:
        blocks.append(Text("No trial failed."))
    else:
        blocks.append(trial_list(res.failed, "failed", f"{len(res.failed)} failed trials "
                                  "(excluded from the statistics)", ("error",)))

    blocks.append(Heading("Descriptive statistics"))
    blocks.append(Text("M = mean, SD = standard deviation (n − 1), 95 % CI = t-based confidence "
                       "interval of the mean, as in the study. † marks samples whose normality "
                       f"Shapiro–Wilk rejects (p < 0.05; tested from n = {MIN_N}); their "
                       "bootstrap CIs follow. " + CENSOR_NOTE))
    for cond in conditions:
        blocks.append(descriptive_table(analysis.summary, cond))
    boot = bootstrap_table(analysis.summary)
    if boot is not None:
        blocks.append(boot)

    blocks.append(Heading("Tests"))
    blocks.append(Text("Kruskal–Wallis across approaches per condition and metric; then "
                       "two-sided Mann–Whitney U for each pair of approaches, Holm-corrected "
                       "within each condition and metric. A12 (Vargha–Delaney) = P(A > B) + "
                       "½ P(A = B): 0.5 means no effect; |A12 − 0.5| < 0.06 negligible, < 0.14 "
                       "small, < 0.21 medium, else large. If all values are identical, the "
                       f"tests report p = 1. No test or effect size is computed for a group of "
                       f"fewer than {MIN_N} trials; those cells are empty and say so. T uses "
                       "finished trials only."))
    if len(approaches) < 2:
        blocks.append(Text("Only one approach has successful trials: nothing to compare."))
    else:
        blocks.append(kruskal_table(analysis.kruskal))
    for cond in conditions:
        if len(approaches) < 2:
            break
        blocks.append(Heading(f"Pairwise tests: {cond}", 3))
        blocks.append(pairs_table(analysis.pairs, cond))
        sub = analysis.pairs[analysis.pairs["condition"] == cond]
        if len(sub) and sub["p"].notna().any():
            blocks.append(figure(
                figures.pairwise_heatmaps, (sub, approaches),
                {"title": f"Pairwise tests, condition {cond}"}, f"pairwise_{slug(cond)}",
                f"Condition {cond}: Holm-adjusted Mann–Whitney p-values (top) and A12 of row "
                "over column (bottom)."))
        elif len(sub):
            blocks.append(Text(f"No heat map: every pair has fewer than {MIN_N} trials in a "
                               "group."))
    return blocks


def write_report(results: ResultSet, out: str | Path, title: str = "commsim report",
                 reference: pd.DataFrame | None = None, compare: bool | None = None,
                 analysis: Analysis | None = None,
                 options: ReportOptions | None = None) -> Path:
    """Write ``report.md``, ``report.html``, ``figures/`` and ``tables/`` into ``out``.

    Parameters
    ----------
    results : ResultSet
        The trials.
    out : path
        Target directory: new, empty or an earlier report of the same results; its
        files are replaced once the new report is complete.
    title : str
        First heading and HTML title.
    reference, compare
        Passed to :func:`analyse` (ignored when ``analysis`` is given).
    analysis : Analysis, optional
        Precomputed tables.
    options : ReportOptions, optional
        Figure format, resolution, α(t) band and palette.

    Returns
    -------
    Path
        The report directory.

    Raises
    ------
    commsim.atomic.ForeignFolderError
        If ``out`` holds files that are not an earlier report of the same results.
    """
    analysis = analysis or analyse(results, reference, compare)
    return write_document(out, title,
                          lambda fig_dir: build_blocks(analysis, fig_dir, title, options),
                          source=results.source or None)


def report_marker(source: str | Path | None = None) -> dict:
    """The marker of a report folder (:data:`commsim.atomic.MARKER`): its kind and the
    results folder it reports on, if known.

    Parameters
    ----------
    source : str or Path, optional
        The results folder; stored as an absolute path.

    Returns
    -------
    dict
        ``{"kind": "report"}``, plus ``"results"`` when ``source`` is given.

    Examples
    --------
    >>> report_marker()
    {'kind': 'report'}
    """
    marker = {"kind": "report"}
    if source is not None:
        marker["results"] = str(Path(source).resolve())
    return marker


def write_document(out: str | Path, title: str, build, source: str | Path | None = None) -> Path:
    """Build blocks with ``build(fig_dir)`` and write them as ``report.md``,
    ``report.html`` and ``tables/`` into ``out``; nothing is published there until all
    is written.

    ``out`` must be new, empty or an earlier report of the same results (``source``):
    a report never replaces files it did not write.

    Parameters
    ----------
    out : str or Path
        The report folder.
    title : str
        The HTML title.
    build : callable
        ``build(fig_dir) -> list`` of blocks; it writes its figures into ``fig_dir``.
    source : str or Path, optional
        The results folder the report is on (see :func:`report_marker`).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    commsim.atomic.ForeignFolderError
        If ``out`` holds anything else.
    """
    out = Path(out)
    with atomic_dir(out, marker=report_marker(source)) as tmp:
        blocks = build(tmp / "figures")
        write_tables(blocks, tmp / "tables")
        (tmp / "report.md").write_text(to_markdown(blocks), encoding="utf-8")
        (tmp / "report.html").write_text(to_html(blocks, title), encoding="utf-8")
    return out


__all__ = ["EFFECT_FIGURES", "RULE_TEXT", "Analysis", "ReportOptions", "analyse",
           "build_blocks", "censored_lines", "compact_side_by_side", "effect_slices", "gate_tests",
           "headline_blocks", "report_marker", "write_document", "write_report"]

