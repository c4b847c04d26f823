"""Figures of a sweep: α(t), distributions, fault tolerance, scale, test heat-maps.

Every function returns a :class:`matplotlib.figure.Figure` on its own Agg canvas, built
without pyplot, so importing this module changes no matplotlib state (a notebook keeps its
backend and style); the figures' style is applied only while they are drawn.
:func:`save` writes one as PNG, PDF or SVG.

An approach looks the same in every figure: the study's colour (random walk gray, beacons
green, hybrid formation yellow, centralized formation purple, predetermined red), and a
marker and line style of its own, so that the figures also read in black and white.
Where the study published a value, figures overlay its mean and 95 % CI as hollow markers
beside ours (filled).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from scipy import stats

from commsim.atomic import atomic_path

from .results import APPROACH_ORDER, METRIC_LABELS, approach_label
from .tables import n_text

__all__ = ["BANDS", "DPI", "FORMATS", "KEY_LABELS", "LINESTYLES", "MARKERS", "PALETTES",
           "SHORT_LABELS", "STUDY_COLORS", "TICKS_PER_SECOND", "Style", "alpha_envelope",
           "alpha_over_time", "approach_colors", "approach_styles", "distributions",
           "effect_plot", "figure_path", "key_label", "new_figure", "pairwise_heatmaps", "save",
           "short_label"]

DPI = 110
"""Default resolution of raster figures, in dots per inch."""
FORMATS = ("png", "pdf", "svg")
"""The file formats :func:`save` writes."""
BANDS = ("minmax", "ci", "none")
"""α(t) bands: min–max over trials (the study's figures), the t-based 95 % CI of the
mean, or none."""
TICKS_PER_SECOND = 25
"""Simulation ticks per second, for the time axis label."""
SHORT_LABELS = {"random_walk": "Random walk", "beacons": "Beacons",
                "hybrid_formation": "Hybrid", "centralized_formation": "Centralized",
                "predetermined": "Predetermined"}
"""Compact approach names for crowded axes (:func:`short_label`)."""
KEY_LABELS = {"faults.ground": "failed ground robots (count)",
              "robots": "ground robots (count)",
              "obstacles": "obstacles (count)",
              "network.loss": "message loss probability"}
"""Axis labels of condition keys, with their units (:func:`key_label`)."""

STUDY_COLORS = {"random_walk": "#7f7f7f", "beacons": "#2ca02c",
                "hybrid_formation": "#e0a800", "centralized_formation": "#7b3fa0",
                "predetermined": "#d62728"}
"""The study's colour per approach (gray, green, yellow, purple, red)."""
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<", ">")
"""Marker per approach, in :data:`~commsim.analysis.results.APPROACH_ORDER` and then sorted."""
LINESTYLES = (":", "-.", "--", (0, (5, 1.5, 1, 1.5, 1, 1.5)), "-", (0, (1, 1)),
              (0, (3, 1, 1, 1)), (0, (6, 2)), (0, (2, 2)))
"""Line style per approach, in the same order as :data:`MARKERS`."""
PALETTES = ("study", "colorblind")
"""Colour choices: the study's colours, or seaborn's colour-blind palette."""

_RC = {**sns.axes_style("whitegrid"), **sns.plotting_context("notebook"),
       "svg.fonttype": "none", "pdf.fonttype": 42}


@contextmanager
def _style() -> Iterator[None]:
    """The figures' style (seaborn's whitegrid, notebook sizes), for one figure only."""
    with matplotlib.rc_context(_RC):
        yield


@dataclass(frozen=True)
class Style:
    """How one approach is drawn."""

    color: object
    """A matplotlib colour (hex string or RGB tuple)."""
    marker: str
    """A matplotlib marker."""
    linestyle: object
    """A matplotlib line style (name or dash tuple)."""


def _cap(text: str) -> str:
    """First letter upper case, the rest untouched (``sweep time T`` stays T)."""
    return text[:1].upper() + text[1:]


def short_label(name: str) -> str:
    """A compact approach name for crowded axes.

    Parameters
    ----------
    name : str
        An approach name.

    Returns
    -------
    str
        From :data:`SHORT_LABELS`, else
        :func:`~commsim.analysis.results.approach_label`.

    Examples
    --------
    >>> short_label("hybrid_formation"), short_label("my_plugin")
    ('Hybrid', 'My plugin')
    """
    return SHORT_LABELS.get(name, approach_label(name))


def key_label(key: str) -> str:
    """Axis label for a condition key.

    Parameters
    ----------
    key : str
        A condition key column (``robots``, ``faults.ground``...).

    Returns
    -------
    str
        From :data:`KEY_LABELS`, else the key itself.

    Examples
    --------
    >>> key_label("faults.ground"), key_label("layout")
    ('failed ground robots (count)', 'layout')
    """
    return KEY_LABELS.get(key, key)


def approach_styles(approaches: Sequence[str], palette: str = "study") -> dict[str, Style]:
    """A fixed colour, marker and line style per approach: the study's five first.

    Parameters
    ----------
    approaches : sequence of str
        Approaches beyond the study's five get the next styles, in sorted order.
    palette : {"study", "colorblind"}
        The study's colours, or seaborn's colour-blind palette.

    Returns
    -------
    dict of str to Style
        One entry for each of the study's five approaches and each one of ``approaches``.

    Raises
    ------
    ValueError
        If ``palette`` is not one of :data:`PALETTES`.

    Examples
    --------
    >>> s = approach_styles(["predetermined"])["predetermined"]
    >>> s.color, s.marker, s.linestyle
    ('#d62728', 'v', '-')
    """
    if palette not in PALETTES:
        raise ValueError(f"palette must be one of {', '.join(PALETTES)} (got {palette!r})")
    names = list(APPROACH_ORDER) + sorted(a for a in set(approaches) if a not in APPROACH_ORDER)
    blind = sns.color_palette("colorblind", max(len(names), 10))
    out = {}
    for i, a in enumerate(names):
        color = STUDY_COLORS.get(a) if palette == "study" else None
        out[a] = Style(color or blind[i % len(blind)], MARKERS[i % len(MARKERS)],
                       LINESTYLES[i % len(LINESTYLES)])
    return out


def approach_colors(approaches: Sequence[str], palette: str = "study") -> dict[str, object]:
    """The colour of each approach (see :func:`approach_styles`).

    Parameters
    ----------
    approaches : sequence of str
        As for :func:`approach_styles`.
    palette : {"study", "colorblind"}
        As for :func:`approach_styles`.

    Returns
    -------
    dict of str to color

    Raises
    ------
    ValueError
        If ``palette`` is not one of :data:`PALETTES`.
    """
    return {a: s.color for a, s in approach_styles(approaches, palette).items()}


def new_figure(width: float, height: float) -> Figure:
    """A figure on its own Agg canvas, outside pyplot (nothing global is touched).

    Parameters
    ----------
    width, height : float
        Size in inches.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def figure_path(path: str | Path, fmt: str | None = None) -> Path:
    """The file :func:`save` writes for ``path`` and ``fmt``.

    Parameters
    ----------
    path : path
        Target file; a format suffix is replaced by ``fmt`` when given, any other name
        gets ``.fmt`` appended.
    fmt : {"png", "pdf", "svg"}, optional
        Format; default: the suffix of ``path``, else PNG.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If ``fmt`` is not one of :data:`FORMATS`.

    Examples
    --------
    >>> figure_path("figures/box_alpha").name, figure_path("a.svg", "pdf").name
    ('box_alpha.png', 'a.pdf')
    """
    path = Path(path)
    suffix = path.suffix.lstrip(".").lower()
    fmt = (fmt or (suffix if suffix in FORMATS else "png")).lower()
    if fmt not in FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FORMATS)} (got {fmt!r})")
    return (path.with_suffix(f".{fmt}") if suffix in FORMATS
            else path.with_name(f"{path.name}.{fmt}"))


def save(fig: Figure, path: str | Path, fmt: str | None = None, dpi: int | None = None) -> Path:
    """Write ``fig`` atomically as PNG, PDF or SVG and release it.

    Parameters
    ----------
    fig : Figure
        The figure (a pyplot figure is closed afterwards).
    path : path
        Target file; a format suffix is replaced by ``fmt`` when given, any other name
        gets ``.fmt`` appended.
    fmt : {"png", "pdf", "svg"}, optional
        Format; default: the suffix of ``path``.
    dpi : int, optional
        Resolution of raster output (default :data:`DPI`).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        If ``fmt`` is not one of :data:`FORMATS`.
    """
    path = figure_path(path, fmt)
    fmt = path.suffix[1:]
    with _style(), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi or DPI, bbox_inches="tight",
                    metadata={"Creator": "commsim"} if fmt == "png" else None)
    if getattr(fig.canvas, "manager", None) is not None:  # made by pyplot: release it
        import matplotlib.pyplot as plt

        plt.close(fig)
    return path


def _legend_handles(approaches: Sequence[str], styles: Mapping[str, Style],
                    study: bool = False) -> tuple[list, list]:
    handles = [Line2D([], [], color=styles[a].color, marker=styles[a].marker,
                      linestyle=styles[a].linestyle, linewidth=1.6) for a in approaches]
    labels = [approach_label(a) for a in approaches]
    if study:
        handles += [Line2D([], [], color="#444", marker="o", linestyle="none"),
                    Line2D([], [], color="#444", marker="o", markerfacecolor="white",
                           linestyle="none")]
        labels += ["ours (filled)", "the study (hollow)"]
    return handles, labels


# ------------------------------------------------------------------------------ α(t)

def alpha_envelope(series: pd.DataFrame, stride: int = 25) -> pd.DataFrame:
    """Mean, min, max and the t-based 95 % CI of α(t) across the trials of each cell.

    A finished trial keeps its final α (coverage never decreases), so trials of different
    lengths are compared on the full time axis. Steps are sampled every ``stride`` ticks.

    Parameters
    ----------
    series : DataFrame
        ``trial_id``, ``step``, ``alpha``, ``approach``, ``condition``.
    stride : int
        Sampling interval in ticks; default 25.

    Returns
    -------
    DataFrame
        ``condition``, ``approach``, ``step``, ``mean``, ``min``, ``max``, ``ci_lo``,
        ``ci_hi``, ``n`` (the CI is NaN with a single trial).
    """
    frames = []
    for (cond, appr), g in series.groupby(["condition", "approach"], observed=True, sort=False):
        last = int(g["step"].max())
        grid = np.arange(0, last + stride, stride)
        grid[-1] = min(grid[-1], last)
        wide = g.pivot_table(index="step", columns="trial_id", values="alpha", aggfunc="last")
        wide = wide.reindex(wide.index.union(grid)).ffill().fillna(0.0).loc[grid]
        n = wide.shape[1]
        mean = wide.mean(axis=1).to_numpy()
        if n > 1:
            half = stats.t.ppf(0.975, n - 1) * wide.std(axis=1, ddof=1).to_numpy() / math.sqrt(n)
        else:
            half = np.full(len(grid), np.nan)
        frames.append(pd.DataFrame({"condition": cond, "approach": appr, "step": grid,
                                    "mean": mean, "min": wide.min(axis=1).to_numpy(),
                                    "max": wide.max(axis=1).to_numpy(),
                                    "ci_lo": mean - half, "ci_hi": mean + half, "n": n}))
    cols = ["condition", "approach", "step", "mean", "min", "max", "ci_lo", "ci_hi", "n"]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=cols)


def alpha_over_time(series: pd.DataFrame, approaches: Sequence[str],
                    conditions: Sequence[str], stride: int = 25, band: str = "minmax",
                    palette: str = "study") -> Figure:
    """Completeness α(t) per approach: mean line and a band, one panel per condition.

    Parameters
    ----------
    series : DataFrame
        Long α(t): ``trial_id``, ``step``, ``alpha``, ``approach``, ``condition``.
    approaches, conditions : sequence of str
        Legend and panel order.
    stride : int
        Sampling interval in ticks; default 25.
    band : {"minmax", "ci", "none"}
        The shaded band: min–max over the trials (as in the study's figures), the 95 % CI
        of the mean, or nothing.
    palette : {"study", "colorblind"}
        Colours (:func:`approach_styles`).

    Returns
    -------
    matplotlib.figure.Figure
        Up to three panels a row; time in ticks, α in percent.

    Raises
    ------
    ValueError
        If ``band`` is not one of :data:`BANDS` or ``palette`` not one of
        :data:`PALETTES`.
    """
    if band not in BANDS:
        raise ValueError(f"band must be one of {', '.join(BANDS)} (got {band!r})")
    env = alpha_envelope(series, stride)
    conditions = [c for c in conditions if c in set(env["condition"])]
    ncols = min(3, max(len(conditions), 1))
    nrows = int(np.ceil(max(len(conditions), 1) / ncols))
    styles = approach_styles(approaches, palette)
    band_text = {"minmax": "min–max over trials (band)", "ci": "95 % CI of the mean (band)",
                 "none": ""}[band]
    with _style():
        fig = new_figure(5.2 * ncols, 3.8 * nrows + 0.6)
        axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
        for ax, cond in zip(axes.flat, conditions, strict=False):
            sub = env[env["condition"] == cond]
            for appr in approaches:
                a = sub[sub["approach"] == appr]
                if a.empty:
                    continue
                st = styles[appr]
                if band != "none":
                    lo, hi = (a["min"], a["max"]) if band == "minmax" else (a["ci_lo"], a["ci_hi"])
                    ax.fill_between(a["step"], lo, hi, color=st.color, alpha=0.18, linewidth=0)
                ax.plot(a["step"], a["mean"], color=st.color, linestyle=st.linestyle,
                        linewidth=1.8, marker=st.marker, markevery=max(len(a) // 6, 1),
                        markersize=5)
            ax.set_title(f"{cond} ({n_text(sub.groupby('approach')['n'].first())} trials "
                         "per approach)", fontsize="medium")
            ax.set_xlabel(f"time (ticks, {TICKS_PER_SECOND} per second)")
            ax.set_ylabel("completeness α (%)")
            ax.set_ylim(0, 102)
        for ax in list(axes.flat)[len(conditions):]:
            ax.set_visible(False)
        shown = [a for a in approaches if a in set(env["approach"])]
        handles, labels = _legend_handles(shown, styles)
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5),
                   bbox_to_anchor=(0.5, 0.0), frameon=False)
        fig.suptitle("Coverage completeness over time: mean over trials (line)"
                     + (f", {band_text}" if band_text else ""))
        fig.tight_layout(rect=(0, 0.06 / nrows + 0.03, 1, 1))
    return fig


# ---------------------------------------------------------------------- distributions

def distributions(ok: pd.DataFrame, metric: str, approaches: Sequence[str],
                  conditions: Sequence[str], study: pd.DataFrame | None = None,
                  palette: str = "study") -> Figure:
    """Box plots of one metric per approach and condition, with the study's mean and CI.

    Parameters
    ----------
    ok : DataFrame
        Trials with ``approach``, ``condition`` and the metric column (NaN values, e.g.
        the T of censored trials, are left out).
    metric : str
        The metric column.
    approaches, conditions : sequence of str
        Box order within a condition, and condition order.
    study : DataFrame, optional
        The study's values: ``condition``, ``approach``, ``metric``, ``study_mean``,
        ``study_ci_lo``, ``study_ci_hi`` (the side-by-side table); drawn as hollow
        markers with CI bars beside each box.
    palette : {"study", "colorblind"}
        Colours (:func:`approach_styles`).

    Returns
    -------
    matplotlib.figure.Figure
        One axis; the title states the n per box.

    Raises
    ------
    ValueError
        If ``palette`` is not one of :data:`PALETTES`.
    """
    styles = approach_styles(approaches, palette)
    data = ok[ok["approach"].isin(approaches)]
    cond_text = data["condition"].astype(str)
    k = max(len(approaches), 1)
    width = 0.8 / k
    counts = []
    overlay = None
    if study is not None and len(study):
        overlay = study[study["metric"] == metric].assign(
            condition=lambda d: d["condition"].astype(str)).set_index(["condition", "approach"])
    with _style():
        # rotated condition labels need room below the axis, about 0.032 in per character
        longest = max((len(str(c)) for c in conditions), default=0) if len(conditions) > 3 else 0
        fig = new_figure(min(max(7.0, 1.1 + 0.5 * k * len(conditions)), 18.0),
                         4.8 + min(0.032 * longest, 6.0))
        ax = fig.subplots()
        for ci, cond in enumerate(conditions):
            for ai, appr in enumerate(approaches):
                vals = data.loc[(cond_text == cond) & (data["approach"] == appr), metric]
                vals = pd.to_numeric(vals, errors="coerce").dropna().to_numpy()
                x = ci - 0.4 + width * (ai + 0.5)
                st = styles[appr]
                if len(vals):
                    counts.append(len(vals))
                    bp = ax.boxplot(vals, positions=[x], widths=width * 0.62, patch_artist=True,
                                    manage_ticks=False, flierprops={"marker": st.marker,
                                                                    "markersize": 3,
                                                                    "markeredgecolor": st.color})
                    for box in bp["boxes"]:
                        box.set(facecolor=st.color, alpha=0.55, edgecolor="#333")
                    for part in ("medians", "whiskers", "caps"):
                        for line in bp[part]:
                            line.set(color="#333", linewidth=1)
                if overlay is not None and (cond, appr) in overlay.index:
                    r = overlay.loc[(cond, appr)]
                    if isinstance(r, pd.DataFrame):
                        r = r.iloc[0]
                    if pd.notna(r["study_mean"]):
                        lo, hi = r["study_ci_lo"], r["study_ci_hi"]
                        yerr = None if pd.isna(lo) else [[r["study_mean"] - lo],
                                                         [hi - r["study_mean"]]]
                        ax.errorbar([x + width * 0.36], [r["study_mean"]], yerr=yerr,
                                    marker=st.marker, markersize=6, markerfacecolor="white",
                                    markeredgecolor=st.color, color=st.color, capsize=2,
                                    linestyle="none", zorder=5)
        ax.set_xticks(range(len(conditions)), list(conditions))
        ax.set_xlim(-0.6, len(conditions) - 0.4)
        ax.set_xlabel("condition")
        ax.set_ylabel(METRIC_LABELS.get(metric, metric))
        n_note = n_text(pd.Series(counts)) if counts else "n = 0"
        ax.set_title(f"{_cap(METRIC_LABELS.get(metric, metric))} per approach and condition "
                     f"({n_note} trials per box)")
        handles, labels = _legend_handles(approaches, styles, study=overlay is not None)
        ax.legend(handles, labels, title="approach", bbox_to_anchor=(1.01, 1),
                  loc="upper left", fontsize="small")
        if len(conditions) > 3:
            ax.tick_params(axis="x", labelrotation=25)
            for label in ax.get_xticklabels():
                label.set_horizontalalignment("right")
        fig.tight_layout()
    return fig


# ------------------------------------------------------------------------ effect plot

def effect_plot(summary: pd.DataFrame, key: str, approaches: Sequence[str],
                metrics: Sequence[str] = ("alpha", "rho", "T"), title: str = "",
                study: pd.DataFrame | None = None, palette: str = "study") -> Figure:
    """Metric means against one condition key, one line per approach, 95 % CI error bars.

    Parameters
    ----------
    summary : DataFrame
        :func:`commsim.analysis.stats.summarize` output restricted to the slice where every
        other condition key is at its baseline value; must have ``key``, ``approach``,
        ``metric``, ``mean``, ``ci_lo``, ``ci_hi``, ``n``.
    key : str
        The condition key on the x axis (``faults.ground``, ``robots``...).
    approaches : sequence of str
        Approaches to draw, in legend order.
    metrics : sequence of str
        One panel per metric; default α, ρ and T.
    title : str
        Figure title prefix (default: the key's label).
    study : DataFrame, optional
        The study's values on the same slice: ``key``, ``approach``, ``metric``, ``mean``,
        ``ci_lo``, ``ci_hi``; drawn as hollow markers beside ours.
    palette : {"study", "colorblind"}
        Colours (:func:`approach_styles`).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If ``palette`` is not one of :data:`PALETTES`.
    """
    styles = approach_styles(approaches, palette)
    levels = set(float(x) for x in summary[key].unique())
    if study is not None and len(study):
        levels |= set(float(x) for x in study[key].unique())
    xs = sorted(levels)
    if np.isfinite(xs).all():
        at = {x: x for x in xs}
    else:  # an infinite level (wheel_friction = inf) has no place on a number line
        at = {x: float(i) for i, x in enumerate(xs)}
    ticks = list(at.values())
    spread = (max(ticks) - min(ticks)) if len(xs) > 1 else 1.0
    with _style():
        fig = new_figure(5.0 * len(metrics), 4.4)
        axes = fig.subplots(1, len(metrics), squeeze=False)
        for ax, metric in zip(axes.flat, metrics, strict=True):
            sub = summary[summary["metric"] == metric]
            ref = study[study["metric"] == metric] if study is not None else None
            for i, appr in enumerate(approaches):
                st = styles[appr]
                # dodge the approaches sideways so that equal values stay visible
                dx = (i - (len(approaches) - 1) / 2) * 0.014 * spread
                a = sub[sub["approach"] == appr].sort_values(key)
                if len(a):
                    yerr = np.nan_to_num(np.vstack([a["mean"] - a["ci_lo"],
                                                    a["ci_hi"] - a["mean"]]), nan=0.0)
                    ax.errorbar(a[key].astype(float).map(at) + dx, a["mean"], yerr=yerr,
                                color=st.color, marker=st.marker, markersize=5, capsize=3,
                                linewidth=1.6, linestyle=st.linestyle)
                if ref is not None:
                    r = ref[ref["approach"] == appr].sort_values(key)
                    if len(r):
                        yerr = np.nan_to_num(np.vstack([r["mean"] - r["ci_lo"],
                                                        r["ci_hi"] - r["mean"]]), nan=0.0)
                        ax.errorbar(r[key].astype(float).map(at) + dx + 0.007 * spread,
                                    r["mean"], yerr=yerr, color=st.color, marker=st.marker,
                                    markersize=6, markerfacecolor="white", capsize=2,
                                    linestyle="none", elinewidth=1, zorder=5)
            if ticks == xs:
                ax.set_xticks(xs)
            else:
                ax.set_xticks(ticks, ["∞" if x == np.inf else "−∞" if x == -np.inf else f"{x:g}"
                                      for x in xs])
            if len(xs) > 4:  # uneven levels (0, 0.05, 0.1, ...) crowd their labels
                ax.tick_params(axis="x", labelrotation=60, labelsize="small")
            ax.set_xlabel(key_label(key))
            ax.set_ylabel(f"mean {METRIC_LABELS.get(metric, metric)}")
            ax.set_title(_cap(METRIC_LABELS.get(metric, metric)))
        shown = [a for a in approaches if a in set(summary["approach"])]
        handles, labels = _legend_handles(shown, styles, study=study is not None and len(study))
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4),
                   bbox_to_anchor=(0.5, -0.02), frameon=False)
        fig.suptitle(f"{title or _cap(key_label(key))}: mean with 95 % CI "
                     f"({n_text(summary['n'])} trials per point)")
        rows = math.ceil(len(labels) / 4)
        fig.tight_layout(rect=(0, 0.05 + 0.045 * rows, 1, 1))
    return fig


# ------------------------------------------------------------------------- heat maps

def _format_p(p: float) -> str:
    if not np.isfinite(p):
        return ""
    return "<0.001" if p < 0.001 else f"{p:.3f}"


def _matrix(ax, values: np.ndarray, text: np.ndarray, labels: Sequence[str], cmap: str,
            norm, cbar: str | None) -> None:
    """An annotated square heat-map (plain imshow: seaborn's is slow for many panels)."""
    cm = sns.color_palette(cmap, as_cmap=True)
    im = ax.imshow(np.ma.masked_invalid(values), cmap=cm, norm=norm)
    k = len(labels)
    for i in range(k):
        for m in range(k):
            if text[i, m]:
                rgba = cm(norm(values[i, m]))
                light = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2] > 0.5
                ax.text(m, i, text[i, m], ha="center", va="center", fontsize=8,
                        color="black" if light else "white")
    ax.set_xticks(range(k), labels, rotation=40, ha="right")
    ax.set_yticks(range(k), labels)
    ax.grid(False)
    if cbar:
        ax.figure.colorbar(im, ax=ax, label=cbar, fraction=0.046, pad=0.04)


def pairwise_heatmaps(pairs: pd.DataFrame, approaches: Sequence[str],
                      metrics: Sequence[str] = ("alpha", "rho", "T"),
                      title: str = "") -> Figure:
    """Holm-adjusted Mann–Whitney p-values (top) and A12 effect sizes (bottom) per metric.

    Parameters
    ----------
    pairs : DataFrame
        :func:`commsim.analysis.stats.mann_whitney_pairs` rows of one condition, with
        ``metric``; pairs without a p-value (too few trials) are left blank.
    approaches : sequence of str
        Row and column order.
    metrics : sequence of str
        One column of panels per metric; default α, ρ and T.
    title : str
        Figure title; empty: a generic one.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows of square panels: p (log colour scale) above, A12 of row over column
        below.
    """
    labels = [short_label(a) for a in approaches]
    k = len(approaches)
    size = 1.0 + 0.85 * k
    index = {a: i for i, a in enumerate(approaches)}
    with _style():
        fig = new_figure(size * len(metrics) + 1.5, 2 * size + 1)
        axes = fig.subplots(2, len(metrics), squeeze=False)
        for j, metric in enumerate(metrics):
            sub = pairs[pairs["metric"] == metric]
            pm = np.full((k, k), np.nan)
            am = np.full((k, k), np.nan)
            np.fill_diagonal(am, 0.5)
            for r in sub.itertuples(index=False):
                if r.a in index and r.b in index and pd.notna(r.p_holm):
                    i, m = index[r.a], index[r.b]
                    pm[i, m] = pm[m, i] = r.p_holm
                    am[i, m], am[m, i] = r.A12, 1.0 - r.A12
            p_text = np.vectorize(_format_p, otypes=[object])(pm)
            _matrix(axes[0, j], np.clip(pm, 1e-6, 1.0), p_text, labels,
                    cmap="rocket", norm=LogNorm(1e-6, 1.0),
                    cbar="Holm-adjusted p (log scale)" if j == len(metrics) - 1 else None)
            axes[0, j].set_title(f"{METRIC_LABELS.get(metric, metric)}: p (Holm)")
            a_text = np.vectorize(lambda v: "" if np.isnan(v) else f"{v:.2f}",
                                  otypes=[object])(am)
            _matrix(axes[1, j], am, a_text, labels, cmap="vlag", norm=Normalize(0.0, 1.0),
                    cbar="A12 = P(row > column)" if j == len(metrics) - 1 else None)
            axes[1, j].set_title(f"{METRIC_LABELS.get(metric, metric)}: A12 (row over column)")
        fig.suptitle(title or "Pairwise Mann–Whitney U tests (Holm) and Vargha–Delaney A12")
        fig.tight_layout()
    return fig
