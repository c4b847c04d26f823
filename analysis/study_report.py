"""Reports of the communication studies: computed findings first, then figures and tables.

A study report is the general report (:mod:`commsim.analysis.report`) with a findings section in
front and the figures that answer the study's question: degradation curves with CI bands,
queue and latency against N, recovery-time distributions. Every findings sentence comes
from :mod:`commsim.analysis.findings` and quotes a row of the table printed beneath it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from . import figures
from .document import Figure, Heading, Table, Text
from .findings import NETWORK_BESIDE, Findings, degradation, failure_effects, fmt, fmt_p, scaling
from .report import analyse, build_blocks, write_document
from .results import ResultSet, approach_label, approach_order

__all__ = ["FAILURE_METRICS", "STUDY_KIND", "build_study_blocks", "study_findings",
           "write_study_report"]

STUDY_KIND = {"loss": "network.loss", "latency": "network.latency", "bottleneck": "robots",
              "uav_failure": "faults.uav", "combined": "faults.uav"}
"""Study name -> the condition column its findings are taken against."""
FAILURE_METRICS = ("alpha", "rho", "queue_peak", "latency_mean")
"""What a UAV failure is measured by: coverage, and beside it the network's load (robots
fallen back are summarised by :func:`~commsim.analysis.findings.failure_effects` itself)."""


def study_findings(results: ResultSet, study: str) -> list[tuple[str, Findings]]:
    """The findings of ``study`` as (title, Findings) pairs.

    ``loss`` and ``latency``: :func:`~commsim.analysis.findings.degradation` of α, ρ and
    T against the network parameter, once per loss (or latency) kind, α beside the robots
    fallen back, the peak send queue and the mean latency
    (:data:`~commsim.analysis.findings.NETWORK_BESIDE`); Gilbert–Elliott loss is taken
    at its stationary mean loss rate. ``latency`` adds the formations'
    slot error (metres) where recorded. ``bottleneck``:
    :func:`~commsim.analysis.findings.scaling` against the number of robots.
    ``uav_failure``: :func:`~commsim.analysis.findings.failure_effects` of
    :data:`FAILURE_METRICS`; ``combined``: the same within each ``network.loss``.

    Parameters
    ----------
    results : ResultSet
        The study's trials; only the successful ones (``results.ok``) are used.
    study : str
        One of the keys of :data:`STUDY_KIND`.

    Returns
    -------
    list of (str, Findings)
        A title naming the metric and x axis, and its findings, in report order. Empty
        for a study name not in :data:`STUDY_KIND`.

    Examples
    --------
    >>> df = pd.DataFrame({"approach": ["centralized_formation"] * 4,
    ...                    "robots": [4, 4, 16, 16], "queue_peak": [3, 5, 12, 14],
    ...                    "msgs_dropped_queue_overflow": [0, 0, 2, 4]})
    >>> [(title, len(f.sentences)) for title, f in study_findings(ResultSet(df), "bottleneck")]
    [('load and coverage against N', 3)]
    """
    df = results.ok
    out: list[tuple[str, Findings]] = []
    if study in ("loss", "latency"):
        key = STUDY_KIND[study]
        kind_col = "network.loss_kind" if study == "loss" else "network.latency_kind"
        kinds = df[kind_col].dropna().unique() if kind_col in df else ["all"]
        for kind in kinds:
            sub = df[df[kind_col] == kind] if kind_col in df else df
            k = key
            if study == "loss" and kind == "gilbert_elliott":
                k = "gilbert_elliott_mean_loss"  # bursty loss at its stationary mean rate
                sub = sub.assign(**{k: _ge_rate(sub)})
            for metric in ("alpha", "rho", "T"):
                near = NETWORK_BESIDE if metric == "alpha" else ()
                out.append((f"{metric} against {k} ({kind})",
                            degradation(sub, k, metric, beside=near)))
        if study == "latency" and "slot_error_mean" in df:
            for metric in ("slot_error_mean", "slot_error_p95"):
                sub = df[df[metric].notna()] if metric in df else df
                out.append((f"formation keeping: {metric}", degradation(sub, key, metric,
                                                                      baseline="")))
    elif study == "bottleneck":
        out.append(("load and coverage against N", scaling(df, "robots")))
    elif study == "uav_failure":
        out.append(("cost of a UAV failure", failure_effects(df, metrics=FAILURE_METRICS)))
    elif study == "combined":
        out.append(("UAV failure under loss", failure_effects(df, metrics=FAILURE_METRICS,
                                                              group=("network.loss",))))
    return out


def _ge_rate(df: pd.DataFrame) -> pd.Series:
    """Stationary Gilbert–Elliott loss rate of each row (the matched mean rate)."""
    gb, bg = df["network.ge_p_good_bad"].astype(float), df["network.ge_p_bad_good"].astype(float)
    lg = df.get("network.ge_loss_good", pd.Series(0.0, index=df.index)).astype(float)
    lb = df.get("network.ge_loss_bad", pd.Series(1.0, index=df.index)).astype(float)
    pb = gb / (gb + bg)
    return (pb * lb + (1 - pb) * lg).round(4)


def _table_block(title: str, f: Findings) -> Table:
    t = f.table.copy()
    for c in t.columns:
        if c.startswith("p"):
            t[c] = [fmt_p(v) if isinstance(v, float) else v for v in t[c]]
        elif t[c].dtype.kind == "f":
            t[c] = [fmt(v) for v in t[c]]
    if "approach" in t:
        t["approach"] = [approach_label(a) for a in t["approach"]]
    n = int(f.table["n"].sum()) if "n" in f.table else int(f.table.get("n_fail", pd.Series(
        [0])).sum())
    return Table(t, f"{title} (numbers quoted above; {n} trials in all)")


def _curves(f: Findings, key: str, fig_dir: Path, name: str, title: str) -> Figure | None:
    t = f.table
    if t.empty or key not in t or t[key].nunique() < 2:
        return None
    approaches = approach_order(t["approach"])
    metrics = list(dict.fromkeys(t["metric"]))
    fig = figures.effect_plot(t, key, approaches, metrics=metrics, title=title)
    path = figures.save(fig, fig_dir / f"{name}.png")
    return Figure(path, f"{fig_dir.name}/{path.name}", f"{title}: mean with 95 % CI bars.")


def _recovery(df: pd.DataFrame, fig_dir: Path) -> Figure | None:
    if "reform_ticks" not in df or "faults.uav" not in df:
        return None
    from .findings import failure_label

    d = df.assign(failure=[failure_label(v) for v in df["faults.uav"]])
    d = d[(d["failure"] != "none") & (pd.to_numeric(d["reform_ticks"], errors="coerce") >= 0)]
    if d.empty:
        return None
    fig, ax = plt.subplots(figsize=(8, 4))
    sns.stripplot(data=d, x="failure", y="reform_ticks", hue="approach", ax=ax, dodge=True)
    sns.boxplot(data=d, x="failure", y="reform_ticks", hue="approach", ax=ax,
                fill=False, legend=False)
    ax.set_xlabel("UAV failure")
    ax.set_ylabel("ticks until the SoNS re-formed")
    ax.set_title(f"Recovery time after a UAV failure (n = {len(d)} trials)")
    fig.tight_layout()
    path = figures.save(fig, fig_dir / "recovery.png")
    return Figure(path, f"{fig_dir.name}/{path.name}", "Ticks from the failure until a new "
                  "brain leads every surviving UAV, per trial.")


def build_study_blocks(results: ResultSet, study: str, fig_dir: Path, title: str) -> list:
    """Findings, study figures, then the general report's sections.

    Parameters
    ----------
    results : ResultSet
        The study's trials.
    study : str
        One of the keys of :data:`STUDY_KIND` (see :func:`study_findings`).
    fig_dir : Path
        Folder for the figures (PNG); created if missing.
    title : str
        The report's top heading.

    Returns
    -------
    list
        Document blocks (:mod:`commsim.analysis.document`): the findings sentences, one
        figure per x axis with a panel per metric, the recovery-time figure where
        re-formation times are recorded, the findings tables, then the sections of
        :func:`commsim.analysis.report.build_blocks` without their title.
    """
    fig_dir.mkdir(parents=True, exist_ok=True)
    found = study_findings(results, study)
    blocks: list = [Heading(title, 1), Heading("Findings")]
    blocks.append(Text("Every sentence below is generated from the trial records: a mean with "
                       "its 95 % CI and n, or a test with its p-value. Where a t-interval "
                       "from a few trials would leave the values a metric can take (a count "
                       "below 0, α above 100), the sentence gives the range over the trials "
                       "instead. The tables after them hold the same numbers."))
    for _, f in found:
        for s in f.sentences:
            blocks.append(Text(f"- {s}"))
    if not any(f.sentences for _, f in found):
        blocks.append(Text("No findings: the study has no successful trials to compare."))
    blocks.append(Heading("Study figures"))
    key = STUDY_KIND.get(study, "")
    # one figure per x axis, a panel per metric
    groups: dict[str, list[tuple[str, Findings]]] = {}
    for name, f in found:
        if f.table.empty:
            continue
        x = next((c for c in (key, "gilbert_elliott_mean_loss", "robots") if c in f.table), key)
        kind = name.split("(")[-1].rstrip(")") if "(" in name else ""
        groups.setdefault(f"{x}|{kind}", []).append((name, f))
    for i, (gkey, members) in enumerate(groups.items()):
        x, kind = gkey.split("|")
        merged = Findings([], pd.concat([f.table for _, f in members], ignore_index=True))
        title = f"Against {x}" + (f" ({kind})" if kind else "")
        fig = _curves(merged, x, fig_dir, f"study_{i}", title)
        if fig is not None:
            blocks.append(fig)
    rec = _recovery(results.ok, fig_dir)
    if rec is not None:
        blocks.append(rec)
    blocks.append(Heading("Findings tables"))
    for name, f in found:
        if not f.table.empty:
            blocks.append(_table_block(name, f))
    general = build_blocks(analyse(results, None, False), fig_dir, title)
    return blocks + general[1:]


def write_study_report(results: ResultSet, study: str, out: str | Path,
                       title: str | None = None) -> Path:
    """Write ``report.md``, ``report.html`` and ``figures/`` for a study, atomically.

    Parameters
    ----------
    results : ResultSet
        The study's trials.
    study : str
        One of the keys of :data:`STUDY_KIND` (see :func:`study_findings`).
    out : str or Path
        The report folder: new, empty, or an earlier report.
    title : str, optional
        Heading and HTML title; default ``"commsim study: <study>"``.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    commsim.atomic.ForeignFolderError
        If ``out`` holds files the report did not write (see
        :func:`commsim.analysis.report.write_document`).
    """
    title = title or f"commsim study: {study}"
    return write_document(out, title,
                          lambda fig_dir: build_study_blocks(results, study, fig_dir, title))
