import re

import numpy as np
import pandas as pd

from commsim.analysis.findings import degradation, failure_effects, fmt, scaling


def synthetic_loss(seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for p in (0.0, 0.1, 0.3, 0.5):
        for _ in range(8):
            rows.append({"approach": "random_walk", "network.loss": p, "status": "ok",
                         "alpha": 93 + rng.normal(0, 1), "rho": -11.5, "T": 7600.0})
            # a supervised approach that degrades linearly to the random-walk level at 0.5
            rows.append({"approach": "centralized_formation", "network.loss": p,
                         "status": "ok", "alpha": 100 - 14 * p + rng.normal(0, 0.5),
                         "rho": -6 - 10 * p, "T": 4101.0})
    return pd.DataFrame(rows)


def test_degradation_sentences_quote_the_table():
    f = degradation(synthetic_loss(), "network.loss", "alpha")
    assert f.sentences
    cells = {fmt(v) for c in ("mean", "ci_lo", "ci_hi", "min", "max") for v in f.table[c]}
    levels = {str(v) for v in f.table["network.loss"]}
    for s in f.sentences:
        s = s.split("p = ")[0]  # p-values are checked by their own tests
        for x in re.findall(r"-?\d+\.\d+", s):
            assert x in cells or x in levels, (x, s)


def test_degradation_finds_where_the_approach_reaches_the_random_walk():
    f = degradation(synthetic_loss(), "network.loss", "alpha")
    reach = [s for s in f.sentences if "falls to the random-walk level" in s]
    assert len(reach) == 1 and "network.loss = 0.5" in reach[0]


def test_degradation_without_a_drop_says_it_stays_above():
    df = synthetic_loss()
    df = df[df["network.loss"] < 0.4]
    f = degradation(df, "network.loss", "alpha")
    assert any("stays above the random-walk level" in s for s in f.sentences)


def test_scaling_reports_saturation():
    rows = []
    for n in (8, 64, 512):
        for r in range(4):
            rows.append({"approach": "centralized_formation", "robots": n, "status": "ok",
                         "queue_peak": float(max(0, n - 64)), "latency_mean": 1 + n / 64,
                         "msgs_dropped_queue_overflow": float(100 * (n > 64) * (1 + r)),
                         "alpha": 100.0, "T": 4101.0})
    f = scaling(pd.DataFrame(rows))
    sat = [s for s in f.sentences if "saturates" in s]
    assert len(sat) == 1 and "N = 512" in sat[0]


def test_scaling_tells_shapes_apart_and_names_lost_robots():
    rows = []
    for n in (8, 128):
        for shape, lost in (("caterpillar", 20.0), ("tree", 0.0)):
            for _ in range(3):
                rows.append({"approach": "hybrid_formation", "options.shape": shape,
                             "robots": n, "status": "ok", "queue_peak": 0.0,
                             "latency_mean": 1.0, "msgs_dropped_queue_overflow": 0.0,
                             "alpha": 100.0, "fallback_robots": lost * (n > 8), "T": 4101.0})
        rows.append({"approach": "centralized_formation", "robots": n, "status": "ok",
                     "queue_peak": 0.0, "latency_mean": 1.0,
                     "msgs_dropped_queue_overflow": 0.0, "alpha": 100.0,
                     "fallback_robots": 0.0, "T": 4101.0})
    f = scaling(pd.DataFrame(rows))
    assert set(f.table["approach"]) == {"hybrid_formation (caterpillar)",
                                        "hybrid_formation (tree)", "centralized_formation"}
    lost = [s for s in f.sentences if "lost robots to the random walk" in s]
    assert len(lost) == 1 and lost[0].startswith("Hybrid formation (caterpillar)")
    assert "N = 128" in lost[0]
    calm = [s for s in f.sentences if "never overflows" in s]
    assert len(calm) == 3 and sum("fell back to the random walk" in s for s in calm) == 1


def test_failure_effects_difference_and_ci():
    rows = []
    rng = np.random.default_rng(1)
    for r in range(10):
        rows.append({"approach": "hybrid_formation", "faults.uav": "[]", "status": "ok",
                     "alpha": 100 - abs(rng.normal(0, 0.2)), "rho": -6.4})
        rows.append({"approach": "hybrid_formation", "faults.uav":
                     '[{"step": 2000, "role": "brain"}]', "status": "ok",
                     "alpha": 95 + rng.normal(0, 1), "rho": -7.5, "reform_ticks": 40.0 + r})
    f = failure_effects(pd.DataFrame(rows))
    a = f.table[(f.table["metric"] == "alpha")].iloc[0]
    assert a["ci_lo"] < a["diff"] < a["ci_hi"] < 0
    assert any("brain at step 2000" in s and fmt(a["diff"]) in s for s in f.sentences)
    assert any("re-formation time" in s for s in f.sentences)


def test_alpha_is_quoted_beside_queue_latency_and_lost_robots():
    df = synthetic_loss().assign(
        queue_peak=lambda d: 10 * d["network.loss"], latency_mean=1.0,
        fallback_robots=lambda d: (d["network.loss"] * 8).where(
            d["approach"] != "random_walk"))
    f = degradation(df, "network.loss", "alpha",
                    beside=("fallback_robots", "queue_peak", "latency_mean"))
    central = next(s for s in f.sentences if s.startswith("Centralized formation: "))
    assert ("beside it, robots fallen back to the random walk 0.00 and 4.00, peak send queue "
            "(messages) 0.00 and 5.00, mean latency (ticks) 1.00 and 1.00.") in central
    walk = next(s for s in f.sentences if s.startswith("Random walk: "))
    assert "robots fallen back" not in walk  # the random walk has no formation to hold
    assert set(f.table["metric"]) == {"alpha", "fallback_robots", "queue_peak", "latency_mean"}
    cells = {fmt(v) for c in ("mean", "ci_lo", "ci_hi", "min", "max") for v in f.table[c]}
    for s in f.sentences:
        for x in re.findall(r"-?\d+\.\d+", s.split("p = ")[0]):
            assert x in cells or x in {str(v) for v in f.table["network.loss"]}, (x, s)


def test_a_level_without_enough_trials_is_not_tested():
    df = synthetic_loss().groupby(["approach", "network.loss"]).head(1)
    f = degradation(df, "network.loss", "alpha")
    reach = [s for s in f.sentences if "random-walk level" in s]
    assert reach and all("too few trials for a test" in s for s in reach)
    assert not any("p = n/a" in s for s in f.sentences)


def test_sweep_time_leaves_censored_trials_out_and_says_so():
    df = synthetic_loss().assign(finished=True)
    cut = (df["approach"] == "centralized_formation") & (df["network.loss"] == 0.5)
    df.loc[cut, "finished"] = False
    df.loc[cut, "T"] = 400.0  # the cut-off, not a sweep time
    f = degradation(df, "network.loss", "T")
    t = f.table[f.table["approach"] == "centralized_formation"]
    assert 0.5 not in set(t["network.loss"]) and set(t["mean"]) == {4101.0}
    assert any(s.startswith("Centralized formation: 8 of 32 trials were censored")
               and "over the finished ones only" in s for s in f.sentences)


def test_a_uav_failure_is_read_beside_the_network_load():
    from commsim.analysis.study_report import FAILURE_METRICS

    brain = '[{"step": 2000, "role": "brain"}]'
    df = pd.DataFrame([{"approach": "hybrid_formation", "faults.uav": fu, "status": "ok",
                        "alpha": a, "rho": -6.4, "queue_peak": q, "latency_mean": 1.0}
                       for fu, a, q in [("[]", 100.0, 2.0), ("[]", 99.0, 2.0),
                                        (brain, 90.0, 9.0), (brain, 92.0, 11.0)]])
    f = failure_effects(df, metrics=FAILURE_METRICS)
    assert set(f.table["metric"]) == {"alpha", "rho", "queue_peak", "latency_mean"}
    assert any("peak send queue (messages) 10.00 against 2.00" in s for s in f.sentences)


def test_a_count_whose_interval_would_go_below_zero_is_quoted_as_its_range():
    # three trials that lost 33, 48 and 190 robots: the t-interval's lower end is -124.89
    rows = [{"approach": "hybrid_formation", "robots": n, "status": "ok", "queue_peak": 0.0,
             "latency_mean": 1.0, "msgs_dropped_queue_overflow": 0.0, "alpha": 100.0,
             "fallback_robots": lost * (n > 8), "T": 4101.0}
            for n in (8, 512) for lost in (33.0, 48.0, 190.0)]
    f = scaling(pd.DataFrame(rows))
    said = " ".join(f.sentences)
    assert "90.33 (range 33.00 to 190.00, n = 3)" in said
    assert "-124.89" not in said
