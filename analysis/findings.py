"""Findings of the communication studies, computed from the data and never written by hand.

Each function turns a table of trial summaries into (a) a tidy table of the numbers it
uses and (b) sentences that quote only those numbers: a mean with its 95 % CI and n, or a
test with its p-value. The report prints both, so every sentence can be checked against a
table row (``tests/test_findings.py`` does exactly that).

Three shapes of question cover the shipped studies:

* :func:`degradation` — a metric against a network parameter (loss, latency) per approach,
  and the first level at which a supervised approach is no better than the random walk;
* :func:`scaling` — network load (queue peak, latency, drops) and coverage against N, and
  the first N at which a node's send queue overflows;
* :func:`failure_effects` — what a UAV failure costs against the same approach without it,
  and how long the SoNS takes to re-form.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from .results import TIME_METRICS, approach_label
from .stats import describe

__all__ = ["BASELINE_APPROACH", "METRIC_NAMES", "NETWORK_BESIDE", "SHAPE_KEY", "Findings",
           "degradation", "describe_by", "failure_effects", "failure_label", "fmt", "fmt_p",
           "mean_ci", "scaling", "with_variants"]

BASELINE_APPROACH = "random_walk"
"""The approach that :func:`degradation` compares the others against."""
METRIC_NAMES = {"alpha": "completeness α (%)", "rho": "uniformity ρ", "T": "sweep time T (ticks)",
                "queue_peak": "peak send queue (messages)", "latency_mean": "mean latency (ticks)",
                "msgs_dropped_queue_overflow": "queue-overflow drops per trial",
                "msgs_dropped": "dropped messages per trial",
                "slot_error_mean": "mean slot error (m)",
                "slot_error_p95": "95th percentile slot error (m)",
                "reform_ticks": "re-formation time (ticks)",
                "fallback_robots": "robots fallen back to the random walk",
                "fallback_robot_ticks": "robot-ticks in the random walk"}
"""Summary column -> the name, with its unit, that a findings sentence uses for it."""
POSSIBLE = {"alpha": (0.0, 100.0), "rho": (-math.inf, math.inf)}
"""The values a metric can take; every other metric is a count, a time or a length (>= 0)."""
NETWORK_BESIDE = ("fallback_robots", "queue_peak", "latency_mean")
"""What a coverage finding is read beside: whether the formation held its robots, and how
loaded its network was (peak send queue, mean latency)."""


@dataclass
class Findings:
    """Sentences and the table whose numbers they quote."""

    sentences: list[str] = field(default_factory=list)
    """Finished English sentences, in the order the report prints them."""
    table: pd.DataFrame = field(default_factory=pd.DataFrame)
    """One row per quoted number (columns depend on the function that made it); empty
    when there was nothing to compare."""


def fmt(x: float, digits: int = 2) -> str:
    """A number as the findings print it (also used to match sentences to tables).

    Parameters
    ----------
    x : float or None
        The number.
    digits : int
        Digits after the decimal point; default 2.

    Returns
    -------
    str
        Fixed-point text, or ``"n/a"`` for None, NaN and infinities.

    Examples
    --------
    >>> fmt(3.14159), fmt(7, 0), fmt(float("nan"))
    ('3.14', '7', 'n/a')
    """
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}f}"


def fmt_p(p: float) -> str:
    """A p-value as the findings print it.

    Parameters
    ----------
    p : float
        The p-value.

    Returns
    -------
    str
        Three decimals, ``"< 0.001"`` below 0.001, or ``"n/a"`` if ``p`` is not finite
        (a test that could not be made, e.g. fewer than 2 trials a side).

    Examples
    --------
    >>> fmt_p(0.04567), fmt_p(0.0002), fmt_p(float("nan"))
    ('0.046', '< 0.001', 'n/a')
    """
    if not math.isfinite(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def mean_ci(row, digits: int = 2) -> str:
    """A mean with its 95 % CI and sample size, as a findings sentence quotes it.

    A t-interval from a few trials can leave the values the metric can take: a count
    below 0, α above 100. When ``row`` names its ``metric`` and holds the sample's ``min``
    and ``max``, such an interval is replaced by the observed range, which is then what
    the sentence quotes (see :data:`POSSIBLE`).

    Parameters
    ----------
    row : mapping
        Anything indexable by ``"mean"``, ``"ci_lo"``, ``"ci_hi"`` and ``"n"``: a row of
        :func:`describe_by`'s table, or a dict. Optional ``"metric"``, ``"min"`` and
        ``"max"`` enable the range.
    digits : int
        Digits after the decimal point of the numbers; default 2.

    Returns
    -------
    str
        ``"M (95 % CI lo to hi, n = k)"``, or ``"M (range min to max, n = k)"``.

    Examples
    --------
    >>> mean_ci({"mean": 80.0, "ci_lo": 75.5, "ci_hi": 84.5, "n": 10}, 1)
    '80.0 (95 % CI 75.5 to 84.5, n = 10)'
    >>> mean_ci({"metric": "fallback_robots", "mean": 1.0, "ci_lo": -3.3, "ci_hi": 5.3,
    ...          "n": 3, "min": 0.0, "max": 3.0}, 1)
    '1.0 (range 0.0 to 3.0, n = 3)'
    """
    lo, hi = POSSIBLE.get(row.get("metric"), (0.0, math.inf))
    if "min" in row and (row["ci_lo"] < lo or row["ci_hi"] > hi):
        return (f"{fmt(row['mean'], digits)} (range {fmt(row['min'], digits)} to "
                f"{fmt(row['max'], digits)}, n = {int(row['n'])})")
    return (f"{fmt(row['mean'], digits)} (95 % CI {fmt(row['ci_lo'], digits)} to "
            f"{fmt(row['ci_hi'], digits)}, n = {int(row['n'])})")


def _value_label(v) -> str:
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return str(v)


def _mwu(x: np.ndarray, y: np.ndarray) -> float:
    if len(x) < 2 or len(y) < 2:
        return float("nan")
    if np.ptp(np.r_[x, y]) == 0:
        return 1.0
    return float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)


def describe_by(df: pd.DataFrame, by: Sequence[str], metric: str) -> pd.DataFrame:
    """Mean, 95 % CI and n of ``metric`` for every group of ``by`` (ok trials only).

    Parameters
    ----------
    df : DataFrame
        Trial summaries, one row per trial. If it has a ``status`` column, only rows with
        ``status == "ok"`` count.
    by : sequence of str
        The columns to group by (e.g. ``["approach", "network.loss"]``), sorted by value.
    metric : str
        The summary column to describe; non-numeric cells count as missing. For a time
        metric (T) only finished trials count when ``df`` has a ``finished`` column: a
        censored trial's T is its cut-off, not a sweep time.

    Returns
    -------
    DataFrame
        One row per group: the ``by`` columns, ``metric`` (its name), ``n``, ``mean``,
        ``sd``, ``ci_lo`` and ``ci_hi`` (the t-based 95 % CI of
        :func:`commsim.analysis.stats.describe`). Empty, without columns, if no group has
        the metric.

    Examples
    --------
    >>> df = pd.DataFrame({"approach": ["beacons"] * 3, "alpha": [90.0, 92.0, 94.0]})
    >>> describe_by(df, ["approach"], "alpha")[["approach", "n", "mean", "sd"]]
      approach  n  mean   sd
    0  beacons  3  92.0  2.0
    """
    rows = []
    ok = df[df.get("status", "ok") == "ok"] if "status" in df else df
    if metric in TIME_METRICS and "finished" in ok:
        ok = ok[ok["finished"].astype(bool)]  # a censored trial's T is only its cut-off
    for keys, g in ok.groupby(list(by), sort=True, dropna=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        if metric not in g:
            continue
        x = pd.to_numeric(g[metric], errors="coerce")
        d = describe(x)
        rows.append({**dict(zip(by, keys, strict=True)), "metric": metric, "n": d.n,
                     "mean": d.mean, "sd": d.sd, "ci_lo": d.ci_lo, "ci_hi": d.ci_hi,
                     "min": float(x.min()), "max": float(x.max())})
    return pd.DataFrame(rows)


def degradation(df: pd.DataFrame, key: str, metric: str = "alpha",
                baseline: str = BASELINE_APPROACH, beside: Sequence[str] = ()) -> Findings:
    """A metric against ``key`` per approach, and where each falls to the baseline's level.

    An approach is "at the random-walk level" at the first ``key`` value where its mean is
    no better than the random walk's mean at that value; the two-sided Mann–Whitney U
    p-value is quoted beside it, and with fewer than 2 trials a side the sentence says
    that no test could be made. (A rule on the p-value alone would call any difference
    "the same level" at small n.) This is said for coverage (α, ρ) only: the formations
    stop at a fixed T by design, so "the random-walk level" of T means nothing.

    Parameters
    ----------
    df : DataFrame
        Trial summaries with an ``approach`` column, the ``key`` column and the ``metric``
        column; rows whose ``status`` is not ``"ok"`` are left out, and for T so are
        censored trials (``finished`` false).
    key : str
        The network parameter on the x axis, e.g. ``"network.loss"`` (a probability) or
        ``"network.latency"`` (ticks).
    metric : str
        The summary column; default ``"alpha"`` (completeness, percent). Higher is better
        for every metric except ``"T"`` (ticks), for which lower is better.
    baseline : str
        The approach to compare against; default :data:`BASELINE_APPROACH`. An approach
        name absent from ``df`` (e.g. ``""``) turns the comparison off and leaves only the
        first-and-last sentences.
    beside : sequence of str
        Further columns quoted in the same sentence at the same two ``key`` values, so
        that the metric is read next to them (e.g. :data:`NETWORK_BESIDE`: robots fallen
        back, peak send queue, mean latency); absent or all-missing ones are skipped.

    Returns
    -------
    Findings
        Per approach, a sentence with the metric (and the ``beside`` columns) at the
        lowest and highest ``key``, then (for approaches other than the baseline, and not
        for ``"T"``) where it first falls to the baseline's mean or that it never does.
        The table is :func:`describe_by` over ``approach`` and ``key`` for ``metric`` and
        each ``beside`` column, stacked, plus ``p_vs_baseline`` (NaN where no test was
        made).

    Examples
    --------
    >>> df = pd.DataFrame({
    ...     "approach": ["random_walk"] * 6 + ["beacons"] * 6,
    ...     "network.loss": [0.0, 0.0, 0.0, 0.5, 0.5, 0.5] * 2,
    ...     "alpha": [50, 52, 54, 50, 51, 52, 90, 92, 94, 49, 50, 51.0],
    ...     "queue_peak": [0.0] * 6 + [4, 4, 4, 1, 1, 1.0]})
    >>> f = degradation(df, "network.loss", beside=["queue_peak"])
    >>> len(f.sentences), f.table["n"].tolist()
    (3, [3, 3, 3, 3, 3, 3, 3, 3])
    >>> print(f.sentences[0])  # doctest: +NORMALIZE_WHITESPACE
    Decentralized with beacons: completeness α (%) is 92.00 (95 % CI 87.03 to 96.97, n = 3)
    at network.loss = 0 and 50.00 (95 % CI 47.52 to 52.48, n = 3) at network.loss = 0.5;
    beside it, peak send queue (messages) 4.00 and 1.00.
    >>> print(f.sentences[1])  # doctest: +NORMALIZE_WHITESPACE
    Decentralized with beacons falls to the random-walk level at network.loss = 0.5:
    50.00 against 51.00 (Mann–Whitney U p = 0.369).
    """
    ok = df[df["status"] == "ok"] if "status" in df else df
    table = describe_by(ok, ["approach", key], metric)
    cut = _censored_note(ok, metric)
    if table.empty:
        return Findings(cut, table)
    extra = {}  # beside column -> its table, for the columns some trial recorded
    for m in beside:
        if m in ok and m != metric:
            t = describe_by(ok[ok[m].notna()], ["approach", key], m)
            if not t.empty:
                extra[m] = t
    sentences = []
    levels = sorted(table[key].unique())
    base = {v: ok[(ok["approach"] == baseline) & (ok[key] == v)][metric].to_numpy(float)
            for v in levels}
    better_is_higher = metric != "T"
    p_vs = pd.Series(np.nan, index=table.index)
    for appr, g in table.groupby("approach", sort=False):
        g = g.sort_values(key)
        first, last = g.iloc[0], g.iloc[-1]
        label = approach_label(appr)
        said = (f"{label}: {METRIC_NAMES.get(metric, metric)} is {mean_ci(first)} at {key} = "
                f"{_value_label(first[key])} and {mean_ci(last)} at {key} = "
                f"{_value_label(last[key])}")
        near = []
        for m, t in extra.items():
            rows = t[t["approach"] == appr].set_index(key)["mean"]
            if first[key] in rows.index and last[key] in rows.index:
                near.append(f"{METRIC_NAMES.get(m, m)} {fmt(rows[first[key]])} and "
                            f"{fmt(rows[last[key]])}")
        sentences.append(said + (f"; beside it, {', '.join(near)}." if near else "."))
        if appr == baseline or metric == "T" or not any(len(b) for b in base.values()):
            continue
        reached = None
        for idx, row in g.iterrows():
            x = ok[(ok["approach"] == appr) & (ok[key] == row[key])][metric].to_numpy(float)
            b = base.get(row[key], np.array([]))
            p = _mwu(x, b)
            p_vs[idx] = p
            if not len(b):
                continue
            mb = float(np.mean(b))
            level = (np.mean(x) <= mb) if better_is_higher else (np.mean(x) >= mb)
            if reached is None and level:
                reached = (row, p, mb, len(x), len(b))
        if reached is not None:
            row, p, mb, nx, nb = reached
            test = (f"Mann–Whitney U p = {fmt_p(p)}" if np.isfinite(p) else
                    f"n = {nx} and {nb}: too few trials for a test")
            sentences.append(
                f"{label} falls to the random-walk level at {key} = {_value_label(row[key])}: "
                f"{fmt(row['mean'])} against {fmt(mb)} ({test}).")
        else:
            ps = p_vs[g.index]
            sentences.append(
                f"{label} stays above the random-walk level at every {key} tested "
                f"(largest Mann–Whitney U p = {fmt_p(float(ps.max()))}).")
    table["p_vs_baseline"] = p_vs
    if extra:
        table = pd.concat([table, *extra.values()], ignore_index=True)
    return Findings(sentences + cut, table)


def _censored_note(ok: pd.DataFrame, metric: str) -> list[str]:
    """Per approach, how many trials a time metric leaves out because they were censored."""
    if metric not in TIME_METRICS or "finished" not in ok or metric not in ok:
        return []
    out = []
    for appr, g in ok.groupby("approach", sort=False):
        cut = int((~g["finished"].astype(bool)).sum())
        if cut:
            rest = ("so no T is given" if cut == len(g) else
                    "so T is over the finished ones only")
            out.append(f"{approach_label(appr)}: {cut} of {len(g)} trials were censored (cut "
                       f"before their termination rule; their T is only a lower bound), {rest}.")
    return out


SHAPE_KEY = "options.shape"
"""The sweep column of a hierarchy shape (the hybrid's ``shape`` option)."""


def with_variants(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the hierarchy shape folded into the approach name where a trial set it
    (``hybrid_formation`` with ``options.shape = "tree"`` → ``hybrid_formation (tree)``),
    so that shapes of one approach are told apart; unchanged without that column.

    Parameters
    ----------
    df : DataFrame
        Trial summaries with an ``approach`` column and, optionally, :data:`SHAPE_KEY`.

    Returns
    -------
    DataFrame
        A copy with the shape folded into ``approach`` (or ``df`` itself when no trial
        set a shape).

    Examples
    --------
    >>> df = pd.DataFrame({"approach": ["hybrid_formation"] * 2,
    ...                    SHAPE_KEY: [None, "tree"]})
    >>> list(with_variants(df)["approach"])
    ['hybrid_formation', 'hybrid_formation (tree)']
    """
    if SHAPE_KEY not in df or df[SHAPE_KEY].isna().all():
        return df
    shape = df[SHAPE_KEY]
    label = df["approach"].astype(str).where(shape.isna(),
                                             df["approach"].astype(str) + " (" +
                                             shape.astype(str) + ")")
    return df.assign(approach=label)


def scaling(df: pd.DataFrame, key: str = "robots",
            metrics: Sequence[str] = ("queue_peak", "latency_mean",
                                      "msgs_dropped_queue_overflow", "alpha",
                                      "fallback_robots", "T")) -> Findings:
    """Load and coverage against N per approach (and hierarchy shape), where a send queue
    first overflows, and whether the formation still held its robots.

    Queue length and latency say how a topology carries its load only while its
    formation holds: a size at which robots fell back to the random walk is named beside
    them, so that a calm network is not credited for a formation that had come apart.

    Parameters
    ----------
    df : DataFrame
        Trial summaries with ``approach``, the ``key`` column and some of ``metrics``;
        optionally :data:`SHAPE_KEY`, which tells hierarchy shapes apart
        (:func:`with_variants`). Rows whose ``status`` is not ``"ok"`` are left out.
    key : str
        The size column; default ``"robots"`` (the number of ground robots N).
    metrics : sequence of str
        Columns to report from the smallest to the largest N; absent ones are skipped.
        Default: peak send queue (messages), mean latency (ticks), queue-overflow drops
        per trial, completeness α (percent), robots fallen back to the random walk, sweep
        time T (ticks).

    Returns
    -------
    Findings
        Per approach (and shape) and metric with at least two sizes, a smallest-to-largest
        sentence; the first N with queue-overflow drops, or that there is none (flagged
        when robots had fallen back); the sizes at which robots fell back. The table is
        :func:`describe_by` over ``approach`` and ``key`` for every metric, stacked.

    Examples
    --------
    >>> rows = [{"approach": "hybrid_formation", "robots": n, "queue_peak": 0.0,
    ...          "latency_mean": 1.0, "msgs_dropped_queue_overflow": 0.0, "alpha": a,
    ...          "fallback_robots": fb, "T": 4101.0}
    ...         for n, a, fb in [(8, 100.0, 0.0), (8, 100.0, 0.0), (128, 90.0, 30.0),
    ...                          (128, 92.0, 26.0)]]
    >>> said = scaling(pd.DataFrame(rows)).sentences
    >>> [s for s in said if "to the random walk at" in s]  # doctest: +ELLIPSIS
    ['Hybrid formation lost robots to the random walk at N = 128 (28.00 ...']
    """
    ok = df[df["status"] == "ok"] if "status" in df else df
    ok = with_variants(ok)
    parts = [describe_by(ok, ["approach", key], m) for m in metrics if m in ok]
    table = pd.concat([p for p in parts if not p.empty], ignore_index=True) if parts else \
        pd.DataFrame()
    sentences = []
    if table.empty:
        return Findings(sentences, table)
    for appr in table["approach"].unique():
        base, _, shape = str(appr).partition(" (")
        label = approach_label(base) + (f" ({shape}" if shape else "")
        for m in metrics:
            g = table[(table["approach"] == appr) & (table["metric"] == m)].sort_values(key)
            if len(g) < 2:
                continue
            a, b = g.iloc[0], g.iloc[-1]
            sentences.append(f"{label}: {METRIC_NAMES.get(m, m)} goes from {mean_ci(a)} at "
                             f"N = {_value_label(a[key])} to {mean_ci(b)} at "
                             f"N = {_value_label(b[key])}.")
        over = table[(table["approach"] == appr)
                     & (table["metric"] == "msgs_dropped_queue_overflow")].sort_values(key)
        sat = over[over["mean"] > 0]
        fell = table[(table["approach"] == appr) & (table["metric"] == "fallback_robots")
                     & (table["mean"] > 0)].sort_values(key)
        if len(over) and len(sat):
            row = sat.iloc[0]
            sentences.append(f"{label} saturates at N = {_value_label(row[key])}: the first size "
                             f"with queue-overflow drops, {mean_ci(row)} per trial.")
        elif len(over):
            held = "" if fell.empty else (", but robots of its formation fell back to the "
                                          "random walk (below)")
            sentences.append(f"{label} never overflows a send queue up to "
                             f"N = {_value_label(over[key].max())}{held}.")
        if len(fell):
            sizes = ", ".join(f"N = {_value_label(r[key])} ({mean_ci(r)} per trial)"
                              for _, r in fell.iterrows())
            sentences.append(f"{label} lost robots to the random walk at {sizes} (robots "
                             f"ever fallen back): at those sizes its queue length and latency "
                             f"describe a formation that did not keep all its robots.")
    if "T" in metrics:
        sentences += _censored_note(ok, "T")
    return Findings(sentences, table)


def failure_label(value) -> str:
    """Readable label of a ``faults.uav`` cell (a list of failures, or JSON of one).

    Parameters
    ----------
    value : list of dict, str, float or None
        The cell: a list of failures, each a dict with ``role`` or ``id`` and ``step``
        (the tick the UAV fails at); the same list as JSON text; or None, NaN or an
        empty list for no failure. A string that is not JSON is returned as it is.

    Returns
    -------
    str
        ``"<role or id> at step <step>"`` for each failure, joined by ``"; "``, or
        ``"none"``.

    Examples
    --------
    >>> failure_label([{"role": "brain", "step": 300}])
    'brain at step 300'
    >>> failure_label('[{"id": "u1", "step": 50}, {"id": "u2", "step": 80}]')
    'u1 at step 50; u2 at step 80'
    >>> failure_label(None)
    'none'
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "none"
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            return value
    if not value:
        return "none"
    parts = []
    for f in value:
        who = f.get("role") or f.get("id")
        parts.append(f"{who} at step {f.get('step')}")
    return "; ".join(parts)


def _failure_order(label: str):
    """Sort failure labels by who fails, then numerically by step."""
    parts = []
    for part in label.split("; "):
        who, _, step = part.partition(" at step ")
        parts.append((who, int(step) if step.isdigit() else 0))
    return parts


def failure_effects(df: pd.DataFrame, metrics: Sequence[str] = ("alpha", "rho"),
                    group: Sequence[str] = ()) -> Findings:
    """What each UAV failure costs against the same approach (and ``group``) without one.

    The difference of means comes with Welch's 95 % CI; the Mann–Whitney U p-value tests
    the two samples. Re-formation time and fallback counts are summarised where recorded.

    Trials in which the planned failure never fired (``uav_failures`` is 0: the trial
    ended first) are left out, and a sentence says how many.

    Parameters
    ----------
    df : DataFrame
        Trial summaries with ``approach``, ``faults.uav`` (see :func:`failure_label`), the
        ``metrics`` columns and any ``group`` columns; optionally ``uav_failures``,
        ``reform_ticks``, ``fallback_robots`` and ``fallback_robot_ticks`` (negative
        values mean "not recorded"). Rows whose ``status`` is not ``"ok"`` are left out.
    metrics : sequence of str
        The metrics to compare with and without the failure; default completeness α
        (percent) and uniformity ρ. Columns absent from ``df`` are skipped.
    group : sequence of str
        Further condition columns to compare within, e.g. ``("network.loss",)``; default
        none (within approach only).

    Returns
    -------
    Findings
        A sentence per failure, group and metric (failure mean, reference mean,
        difference with its Welch 95 % CI, both n, Mann–Whitney U p), and per recorded
        recovery metric a mean with its CI. Table columns: ``approach``, the ``group``
        columns, ``failure``, ``metric``, ``n_fail``, ``mean_fail``, ``ci_lo``,
        ``ci_hi`` and, for the compared metrics, ``n_ref``, ``mean_ref``, ``diff`` and
        ``p``. Empty if ``df`` has no ``faults.uav`` column; a comparison needs at least
        2 trials on each side.

    Examples
    --------
    >>> brain = [{"role": "brain", "step": 300}]
    >>> df = pd.DataFrame({"approach": ["hybrid_formation"] * 4,
    ...                    "faults.uav": [None, None, brain, brain],
    ...                    "alpha": [95.0, 97.0, 80.0, 84.0]})
    >>> print(failure_effects(df, metrics=("alpha",)).sentences[0])
    ... # doctest: +NORMALIZE_WHITESPACE
    Hybrid formation, brain at step 300: completeness α (%) 82.00 against 96.00 without the
    failure (difference -14.00, 95 % CI -27.84 to -0.16, n = 2 and 2;
    Mann–Whitney U p = 0.333).
    """
    ok = (df[df["status"] == "ok"] if "status" in df else df).copy()
    if "faults.uav" not in ok:
        return Findings([], pd.DataFrame())
    ok["failure"] = [failure_label(v) for v in ok["faults.uav"]]
    rows, sentences = [], []
    keys = ["approach", *group]
    for gkey, g in ok.groupby(keys, sort=True):
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        ctx = dict(zip(keys, gkey, strict=True))
        ref = g[g["failure"] == "none"]
        where = "".join(f", {k} = {_value_label(v)}" for k, v in ctx.items() if k != "approach")
        failing = g[g["failure"] != "none"]
        for fail in sorted(failing["failure"].unique(), key=_failure_order):
            f = failing[failing["failure"] == fail]
            if "uav_failures" in f:
                fired = pd.to_numeric(f["uav_failures"], errors="coerce").fillna(0) > 0
                if not fired.all():
                    sentences.append(
                        f"{approach_label(ctx['approach'])}{where}, {fail}: the failure did not "
                        f"happen in {int((~fired).sum())} of {len(f)} trials (they ended "
                        "first); those trials are left out.")
                f = f[fired]
            for m in metrics:
                if m not in f:
                    continue
                x, y = f[m].to_numpy(float), ref[m].to_numpy(float)
                if len(x) < 2 or len(y) < 2:
                    continue
                diff = float(np.mean(x) - np.mean(y))
                if np.ptp(np.r_[x, y]) == 0:
                    lo = hi = diff
                else:
                    ci = stats.ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
                    lo, hi = float(ci.low), float(ci.high)
                p = _mwu(x, y)
                rows.append({**ctx, "failure": fail, "metric": m, "n_fail": len(x),
                             "n_ref": len(y), "mean_fail": float(np.mean(x)),
                             "mean_ref": float(np.mean(y)), "diff": diff, "ci_lo": lo,
                             "ci_hi": hi, "p": p})
                sentences.append(
                    f"{approach_label(ctx['approach'])}{where}, {fail}: "
                    f"{METRIC_NAMES.get(m, m)} {fmt(np.mean(x))} against {fmt(np.mean(y))} "
                    f"without the failure (difference {fmt(diff)}, 95 % CI {fmt(lo)} to "
                    f"{fmt(hi)}, n = {len(x)} and {len(y)}; Mann–Whitney U p = {fmt_p(p)}).")
            for m in ("reform_ticks", "fallback_robots", "fallback_robot_ticks"):
                if m not in f:
                    continue
                vals = pd.to_numeric(f[m], errors="coerce")
                vals = vals[vals >= 0]
                if len(vals) == 0:
                    continue
                d = describe(vals)
                row = {"metric": m, "mean": d.mean, "ci_lo": d.ci_lo, "ci_hi": d.ci_hi,
                       "n": d.n, "min": float(vals.min()), "max": float(vals.max())}
                rows.append({**ctx, "failure": fail, "metric": m, "n_fail": d.n,
                             "mean_fail": d.mean, "ci_lo": d.ci_lo, "ci_hi": d.ci_hi,
                             "min": row["min"], "max": row["max"]})
                sentences.append(f"{approach_label(ctx['approach'])}{where}, {fail}: "
                                 f"{METRIC_NAMES.get(m, m)} {mean_ci(row, 1)}.")
    return Findings(sentences, pd.DataFrame(rows))
