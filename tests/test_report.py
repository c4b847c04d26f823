"""Reports from synthetic result sets, the report and reproduce commands end to end."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from commsim import cli
from commsim.analysis.report import analyse, compact_side_by_side, write_report
from commsim.analysis.results import ResultSet
from commsim.atomic import ForeignFolderError

APPROACHES = {"random_walk": (93.5, -11.5, 7600), "hybrid_formation": (100.0, -6.4, 4101),
              "predetermined": (100.0, -2.9, 3390)}
CONDITIONS = [{}, {"faults.ground": 2}, {"robots": 4}, {"robots": 16}]
REPS = 6
FAILED = ["t0003", "t0040"]
CENSORED = "t0067"  # predetermined, robots=16, replicate 1: cut at max_ticks


def synthetic(reps=REPS):
    """Study-like records: deterministic formations, noisy others, two failed trials."""
    rng = np.random.default_rng(7)
    rows, series = [], []
    for c, cond in enumerate(CONDITIONS):
        for appr, (alpha, rho, t) in APPROACHES.items():
            for rep in range(reps):
                tid = f"t{len(rows):04d}"
                fixed = appr == "hybrid_formation"
                a = min(100.0, alpha - 3 * cond.get("faults.ground", 0)
                        + (0 if fixed else rng.normal(0, 2)))
                T = t if fixed else int(t + rng.normal(0, 100))
                rows.append({"trial_id": tid, "condition_id": f"c{c}", "replicate": rep,
                             "seed": rep, "approach": appr, "robots": cond.get("robots", 8),
                             "faults.ground": cond.get("faults.ground", 0),
                             "alpha": a, "rho": rho + rng.normal(0, 0.2), "T": T,
                             "status": "ok", "error": ""})
                steps = np.arange(25, T + 1, 25)
                series.append(pd.DataFrame({"trial_id": tid, "step": steps,
                                            "alpha": a * (1 - np.exp(-steps / 900.0))}))
    df = pd.DataFrame(rows)
    df["finished"] = True
    cut = (df.approach == "predetermined") & (df.robots == 16) & (df.replicate == 1)
    df.loc[cut, ["T", "finished"]] = [30000, False]
    bad = df.trial_id.isin(FAILED)
    df.loc[bad, ["alpha", "rho", "T"]] = np.nan
    df.loc[bad, "status"] = "failed"
    df.loc[bad, "error"] = "RuntimeError: synthetic failure"
    return df, pd.concat(series, ignore_index=True)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    df, alpha = synthetic()
    results = ResultSet(df, alpha, source="synthetic")
    analysis = analyse(results)
    out = tmp_path_factory.mktemp("rep") / "report"
    write_report(results, out, analysis=analysis, title="synthetic report")
    return results, analysis, out


def test_report_files_and_headings(built):
    _, _, out = built
    md = (out / "report.md").read_text()
    order = ["# synthetic report", "**Contents**", "## Headline", "## Figures",
             "## Comparison with the study", "### Comparison: baseline", "## Trials",
             "### Censored trials", "### Failed trials", "## Descriptive statistics",
             "## Tests", "### Pairwise tests: baseline"]
    at = [md.find(f"\n{h}\n") if not h.startswith("#") or h != order[0] else 0 for h in order]
    assert all(i >= 0 for i in at) and at == sorted(at), list(zip(order, at, strict=True))
    for cond in ("baseline", "faults.ground=2", "robots=4", "robots=16"):
        assert f"Condition {cond}: M, SD and t-based 95 % CI" in md
        assert f"- [Comparison: {cond}](#comparison-" in md  # table of contents
    html = (out / "report.html").read_text()
    assert '<nav class="toc">' in html and 'id="headline"' in html
    assert '<a href="#comparison-with-the-study">' in html
    # the headline and the figures come before the first table
    assert html.find('id="figures"') < html.find("<table>")


def test_every_table_states_its_n(built):
    _, _, out = built
    lines = [ln for ln in (out / "report.md").read_text().splitlines() if ln.strip()]
    captions = [lines[i] for i in range(len(lines) - 1)
                if lines[i].startswith("*") and lines[i + 1].startswith("| ")]
    assert len(captions) >= 10
    for caption in captions:
        # count tables say "Successful / total trials"; all others state n explicitly
        assert re.search(r"\bn\b|total trials|failed trials|censored trials", caption), caption


def test_every_table_also_as_csv_and_latex(built):
    _, _, out = built
    md = (out / "report.md").read_text()
    names = re.findall(r"\(also as `tables/([^`]+)\.csv`", md)
    assert len(names) >= 10 and "comparison_baseline" in names and "trials" in names
    for name in names:
        csv = pd.read_csv(out / "tables" / f"{name}.csv")
        assert len(csv.columns) >= 2
        tex = (out / "tables" / f"{name}.tex").read_text()
        assert tex.startswith("\\begin{table}") and "\\toprule" in tex
        assert tex.rstrip().endswith("\\end{table}")
    raw = pd.read_csv(out / "tables" / "comparison_baseline.csv")
    assert {"mean", "sd", "study_mean", "study_sd", "p", "verdict", "sd_ratio"} <= set(raw)


def test_figures_written_and_embedded(built):
    _, _, out = built
    names = {p.name for p in (out / "figures").glob("*.png")}
    expected = {"alpha_over_time.png", "box_alpha.png", "box_rho.png", "box_T.png",
                "fault_tolerance.png", "scalability.png", "pairwise_baseline.png",
                "pairwise_faults_ground_2.png", "pairwise_robots_4.png",
                "pairwise_robots_16.png"}
    assert expected <= names
    md = (out / "report.md").read_text()
    linked = set(re.findall(r"\]\(figures/([^)]+\.png)\)", md))
    assert linked == names
    html = (out / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == len(names)
    assert 'src="figures/' not in html and "<style>" in html
    for png in (out / "figures").glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("fmt, magic", [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_figures_in_the_chosen_format(tmp_path, fmt, magic):
    from commsim.analysis.report import ReportOptions

    df, alpha = synthetic(reps=5)
    out = write_report(ResultSet(df, alpha), tmp_path / "r",
                       options=ReportOptions(fmt=fmt, dpi=60, band="ci"))
    figs = sorted((out / "figures").glob(f"*.{fmt}"))
    assert {"box_T", "scalability", "alpha_over_time"} <= {p.stem for p in figs}
    assert all(p.read_bytes()[:5].startswith(magic[:4]) for p in figs)
    md = (out / "report.md").read_text()
    assert f"](figures/scalability.{fmt})" in md
    html = (out / "report.html").read_text()
    if fmt == "svg":
        assert html.count("data:image/svg+xml;base64,") == len(figs)
        assert not list((out / "figures").glob("*.png"))
    else:  # a PDF is linked, and HTML shows its PNG preview
        assert html.count('href="figures/') == len(figs)
        assert len(list((out / "figures").glob("*.preview.png"))) == len(figs)
    assert "95 % CI band of the mean" in md


@pytest.mark.parametrize("fmt", ["png", "pdf"])
def test_figures_drawn_by_two_workers_are_the_same_files(tmp_path, fmt):
    """Figures drawn in worker processes are byte for byte those one process draws, under
    the same names, and the report's text does not change."""
    from commsim.analysis.report import ReportOptions

    df, alpha = synthetic(reps=5)
    outs = [write_report(ResultSet(df, alpha, source="s"), tmp_path / f"w{w}",
                         options=ReportOptions(fmt=fmt, dpi=40, workers=w))
            for w in (1, 2)]
    one, two = ({p.name: p.read_bytes() for p in (o / "figures").iterdir()} for o in outs)
    assert one.keys() == two.keys() and len(one) >= 8
    if fmt == "png":  # PDFs carry their creation time
        assert one == two
    strip = [re.sub(r"Generated [^.]*\.", "", (o / "report.md").read_text()) for o in outs]
    assert strip[0] == strip[1]


def test_a_figure_that_fails_in_a_worker_fails_the_report(tmp_path):
    from commsim.analysis.figure_jobs import FigureJobs

    with pytest.raises(ValueError, match="negative dimensions"), FigureJobs(2) as jobs:
        path, _ = jobs.submit(np.zeros, (-1,), {}, tmp_path / "x")  # raises in the worker
        assert path.name == "x.png"
        jobs.wait()
    assert not (tmp_path / "x.png").exists()


def test_figures_touch_no_global_matplotlib_state(tmp_path):
    import matplotlib

    from commsim.analysis import figures

    backend, rc = matplotlib.get_backend(), dict(matplotlib.rcParams)
    df, alpha = synthetic(reps=3)
    res = ResultSet(df, alpha)
    fig = figures.distributions(res.for_stats, "T", res.approaches, res.conditions)
    assert fig.canvas.__class__.__name__ == "FigureCanvasAgg"
    figures.save(fig, tmp_path / "x.png")
    assert matplotlib.get_backend() == backend
    assert dict(matplotlib.rcParams) == rc


def test_failed_trials_listed_and_excluded(built):
    results, analysis, out = built
    md = (out / "report.md").read_text()
    assert "2 failed trials (excluded from the statistics)" in md
    for tid in FAILED:
        assert tid in md
    s = analysis.summary
    n = s[(s.condition == "baseline") & (s.approach == "random_walk") & (s.metric == "alpha")]
    assert int(n.n.iloc[0]) == REPS - 1  # t0003 is a failed baseline random walk
    assert "| baseline | 5/6 | 6/6 | 6/6 |" in md


def test_a_censored_trial_is_kept_out_of_T_and_counted(built):
    results, analysis, out = built
    assert results.censored.trial_id.tolist() == [CENSORED]
    s = analysis.summary
    cell = s[(s.condition == "robots=16") & (s.approach == "predetermined")].set_index("metric")
    assert cell.loc["T", "n"] == REPS - 1 and cell.loc["alpha", "n"] == REPS
    assert (cell["n_censored"] == 1).all()
    assert cell.loc["T", "mean"] < 5000  # the 30000-tick cut is not averaged in
    md = (out / "report.md").read_text()
    assert "| robots=16 | 6/6 | 6/6 | 6/6 (1 censored) |" in md
    assert "1 censored trials (cut at max_ticks" in md and CENSORED in md
    assert "1 censored (successful but cut at max_ticks)" in md
    # the descriptive and comparison tables carry the count beside the statistic
    desc = pd.read_csv(out / "tables" / "descriptive_robots_16.csv")
    assert desc[desc.approach == "predetermined"].n_censored.eq(1).all()
    comp = pd.read_csv(out / "tables" / "comparison_robots_16.csv")
    row = comp[(comp.approach == "predetermined") & (comp.metric == "T")].iloc[0]
    assert (row.n, row.n_censored) == (REPS - 1, 1)
    pairs = analysis.pairs
    t = pairs[(pairs.condition == "robots=16") & (pairs.metric == "T")
              & ((pairs.a == "predetermined") | (pairs.b == "predetermined"))]
    assert set(t.n_a.where(t.a == "predetermined", t.n_b)) == {REPS - 1}


def test_side_by_side_in_report_and_terminal(built):
    _, analysis, out = built
    side = analysis.side
    assert side.study_mean.notna().all() and len(side) == 4 * 3 * 3
    base = side[side.condition == "baseline"]
    hyb_t = base[(base.approach == "hybrid_formation") & (base.metric == "T")].iloc[0]
    assert bool(hyb_t.study_in_ci) and hyb_t["diff"] == 0 and hyb_t.verdict == "agrees"
    assert hyb_t.test == "exact"
    md = (out / "report.md").read_text()
    assert "not available" not in md and "**Verdict rule.**" in md
    assert re.search(r"\*\*\d+ of 36 published cells agree", md)
    text = compact_side_by_side(side)
    assert "Hybrid formation" in text and "agrees" in text and "study M (SD)" in text
    assert len([ln for ln in text.splitlines() if "Hybrid formation" in ln
                and ("agrees" in ln or "differs" in ln)]) >= 12
    assert "published cells agree" in text and "Cells that differ in mean:" in text


def test_T_is_printed_as_an_integer(built):
    _, _, out = built
    md = (out / "report.md").read_text()
    row = next(ln for ln in md.splitlines() if ln.startswith("| Hybrid formation | T |"))
    assert "| 4101 (0) |" in row and "4101.00" not in row


def test_no_test_below_the_minimum_n(tmp_path):
    df, alpha = synthetic(reps=3)
    res = ResultSet(df, alpha)
    analysis = analyse(res)
    assert analysis.pairs["p"].isna().all() and analysis.pairs["A12"].isna().all()
    assert analysis.kruskal["p"].isna().all()
    assert (analysis.side.verdict == "not tested").all()
    out = write_report(res, tmp_path / "r", analysis=analysis)
    md = (out / "report.md").read_text()
    assert "not tested: fewer than 5 trials" in md
    assert "None of the 36 published cells is tested" in md
    assert "No heat map: every pair has fewer than 5 trials" in md
    assert not list((out / "figures").glob("pairwise_*"))
    assert "| large |" not in md.split("## Tests")[1]


def test_tests_tables_content(built):
    _, analysis, _ = built
    kw = analysis.kruskal
    assert len(kw) == len(CONDITIONS) * 3
    pairs = analysis.pairs
    assert len(pairs) == len(CONDITIONS) * 3 * 3  # 3 pairs of 3 approaches, 3 metrics
    t = pairs[(pairs.condition == "baseline") & (pairs.metric == "T")]
    assert t.A12.between(0, 1).all()


def test_write_report_publishes_atomically_and_deletes_nothing(tmp_path):
    df, alpha = synthetic(reps=3)
    base = df[(df.approach != "predetermined") & (df.robots.isin([8, 4]))
              & (df["faults.ground"] == 0)].copy()
    base.loc[base.robots == 4, "status"] = "failed"  # a condition with no successful trial
    results = ResultSet(base, None)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    with pytest.raises(ForeignFolderError):  # a folder commsim did not write is refused
        write_report(results, mine, compare=False)
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    out = tmp_path / "r"
    write_report(results, out, compare=False)
    (out / "stale.txt").write_text("old")
    write_report(results, out, compare=False)  # an earlier report is updated in place
    assert (out / "stale.txt").read_text() == "old" and (out / "report.html").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "r"]  # no temp dirs left
    md = (out / "report.md").read_text()
    assert "## Comparison with the study" not in md
    assert "| robots=4 | 0/3 | 0/3 |" in md and "7 failed trials" in md  # + t0003


# ------------------------------------------------------------------ commands


def test_report_command_errors(tmp_path, capsys):
    assert cli.main(["report", str(tmp_path / "missing")]) == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["report", str(empty)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("commsim: error:") for line in err)
    assert not (empty / "report").exists()


TINY = """
name = "tiny"
replicates = 2
out = "unused"
[base]
approach = "random_walk"
max_ticks = 300
[axes]
approach = ["random_walk", "not_an_approach_yet"]
[[conditions]]
[[conditions]]
robots = 4
"""


def test_sweep_then_report_end_to_end(tmp_path, capsys):
    from commsim.experiments.config import SweepConfig
    from commsim.experiments.run import run_sweep

    config = SweepConfig(name="e2e", base={"approach": "random_walk", "max_ticks": 300},
                         axes={"robots": [4, 8]}, conditions=[], replicates=2,
                         out=str(tmp_path / "res"))
    out = run_sweep(config, workers=1, progress=False)
    assert cli.main(["report", str(out)]) == 0
    rep = Path(out) / "report"
    md = (rep / "report.md").read_text()
    # 300 steps are too few for the random walk's k3 rule: every trial hits the guard
    assert "4 trials: 4 successful, 0 failed, 4 censored" in md
    assert "| robots=4 | 2/2 (2 censored) |" in md and "4 censored trials (cut at" in md
    assert "Condition robots=4" in md and (rep / "figures" / "alpha_over_time.png").is_file()
    printed = capsys.readouterr().out
    assert "report.html" in printed and "(4 censored)" in printed
    from commsim.experiments.store import load_summaries

    assert (~load_summaries(out)["finished"].astype(bool)).all()
    summ = pd.read_csv(rep / "tables" / "descriptive_robots_4.csv")
    t = summ[summ.metric == "T"].iloc[0]
    assert t.n == 0 and t.n_censored == 2 and np.isnan(t["mean"])  # never averaged


def test_report_with_an_infinite_axis_level(tmp_path):
    """wheel_friction = inf (ideal wheels) is a valid level; its effect plot puts the
    levels side by side and labels the last one with the infinity sign."""
    from commsim.analysis import figures
    from commsim.experiments.config import SweepConfig
    from commsim.experiments.run import run_sweep

    config = SweepConfig(name="inf", base={"approach": "random_walk", "max_ticks": 200},
                         axes={"wheel_friction": [0.5, float("inf")]}, conditions=[],
                         replicates=2, out=str(tmp_path / "res"))
    out = run_sweep(config, workers=1, progress=False)
    assert cli.main(["report", str(out)]) == 0
    md = (Path(out) / "report" / "report.md").read_text()
    assert "Condition wheel_friction=inf" in md
    from commsim.cli.report import load_results

    sub = analyse(load_results(out)).summary
    fig = figures.effect_plot(sub, "wheel_friction", ["random_walk"])
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels == ["0.5", "∞"]


def test_reproduce_skips_unregistered_and_reports(tmp_path, capsys):
    design = tmp_path / "tiny.toml"
    design.write_text(TINY)
    out = tmp_path / "repro"
    code = cli.main(["reproduce", "--design", str(design), "--trials", "2", "--workers", "1",
                     "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0
    assert "skipping approaches not implemented yet: Not an approach yet" in text
    assert "every published cell" in text and "Random walk" in text
    # 2 trials per cell: below the minimum n, so the headline says no cell is tested
    assert "published cells is tested" in text
    assert f"report: {out / 'report' / 'report.html'}" in text
    assert "## Comparison with the study" in (out / "report" / "report.md").read_text()
    # a second run without --resume refuses, with one line and exit 2
    assert cli.main(["reproduce", "--design", str(design), "--trials", "2", "--workers",
                     "1", "--out", str(out), "--no-progress"]) == 2


def test_reproduce_rejects_bad_counts(capsys):
    assert cli.main(["reproduce", "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err


def test_packaged_design_is_the_study():
    from commsim.cli.reproduce import load_design

    cfg = load_design()
    assert cfg.replicates == 50
    assert cfg.axes["approach"] == ["random_walk", "beacons", "hybrid_formation",
                                    "centralized_formation", "predetermined"]
    assert cfg.conditions == [{}, {"obstacles": 200}, {"obstacles": 300},
                              {"faults.ground": 2}, {"faults.ground": 4},
                              {"faults.ground": 6}, {"robots": 4}, {"robots": 16}]


def test_cli_figure_choices_are_the_analysis_ones(tmp_path, capsys):
    from commsim.analysis import figures
    from commsim.cli import report as reproduce

    assert (reproduce.FORMATS, reproduce.BANDS, reproduce.PALETTES, reproduce.DPI) == \
        (figures.FORMATS, figures.BANDS, figures.PALETTES, figures.DPI)
    assert cli.main(["reproduce", "--trials", "1", "--dpi", "5"]) == 2
    assert "--dpi" in capsys.readouterr().err
