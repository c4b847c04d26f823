"""Hybrid formation (reference 5.3): start state, sweep, quirks, sizes, CLI, calibration."""

import json
import math
import statistics

import numpy as np
import pytest

from commsim import Scenario, run_trial
from commsim.engine.simulation import Simulation
from tests.conftest import strip_wall

TARGET_RHO = -6.40
RHO_BAND = 0.5
"""Calibration targets (reference 11): mean rho within +-0.5 of -6.40, T = 4101."""


def scenario(**kw) -> Scenario:
    base = dict(approach="hybrid_formation", robots=8, obstacles=100, seed=1)
    base.update(kw)
    return Scenario.from_dict(base)


def test_start_state_matches_the_reference():
    sim = Simulation(scenario(seed=3, max_ticks=1))
    u, r = sim.world.uavs, sim.world.robots
    assert u.pos.tolist() == [[1.0, -2.08], [1.5, -2.11], [0.8, -2.11]]
    assert np.allclose(u.yaw, math.pi / 2) and np.allclose(u.z, 0.3)
    assert (r.pos[:, 0] >= 0.1).all() and (r.pos[:, 0] <= 1.9).all()
    assert (r.pos[:, 1] >= -2.5).all() and (r.pos[:, 1] <= -1.9).all()
    d = np.hypot(*(r.pos[:, None] - r.pos[None]).transpose(2, 0, 1))
    assert d[np.triu_indices(8, 1)].min() >= 0.10
    ob = sim.layout.xy
    assert np.hypot(*(r.pos[:, None] - ob[None]).transpose(2, 0, 1)).min() >= 0.10
    assert sim.warmup == 1000 and sim.world.ray_length == 0.03


def test_formation_is_built_in_the_warm_up_one_robot_per_column():
    sim = Simulation(scenario(seed=3, obstacles=0, max_ticks=1))
    sim.run()
    x = np.sort(sim.world.robots.pos[:, 0])
    cols = np.ceil((x + 2.0) / 0.25).astype(int) - 1
    assert cols.tolist() == list(range(8, 16))  # reference 5.3.3


def test_no_obstacle_sweep_covers_everything_and_keeps_the_caterpillar():
    sim = Simulation(scenario(seed=2, obstacles=0))
    sim.observers.append(lambda s: s.approach.sons.check_invariants())  # every tick
    s = sim.run().summary
    assert s["alpha"] == 100.0 and s["T"] == 4101
    assert s["fallback_robots"] == 0 and s["slot_error_mean_m"] < 0.05


def test_determinism():
    a = run_trial(scenario(seed=9, max_ticks=400))
    b = run_trial(scenario(seed=9, max_ticks=400))
    assert strip_wall(a.summary) == strip_wall(b.summary)
    assert (a.cell_time == b.cell_time).all()


def _traffic_messages(fix: bool, node: str, brain: bool, direction: int) -> list[str]:
    """avoid/avoid2 that ``node`` sends for two close robots, one its child."""
    sim = Simulation(scenario(seed=4, max_ticks=1, options={"fix_traffic_rule_south": fix}))
    sim.run()
    app = sim.approach
    child = next(c for c, ch in app.sons.uav[node].children.items() if ch.kind == "robot")
    other = next(r for r in app.rnodes if r != child)
    app.sons.seen[node] = {child: (0.0, 0.0, 0.0), other: (0.03 * direction, 0.0, 0.0)}
    app.close_pair = True
    sent = []
    sim.network.send = lambda a, b, kind, payload=None, size=16: sent.append((kind, b))
    app._traffic(app.uindex[node], node, brain, direction)
    return sent


def test_traffic_rule_bug_south_and_its_fix():
    # reference 10.2 item 10: child UAVs issue no avoid/avoid2 going south
    assert _traffic_messages(False, "u1", brain=False, direction=-1) == []
    north = _traffic_messages(False, "u1", brain=False, direction=1)
    assert sorted(k for k, _ in north) == ["avoid", "avoid2"]
    fixed = _traffic_messages(True, "u1", brain=False, direction=-1)
    assert sorted(k for k, _ in fixed) == ["avoid", "avoid2"]
    assert len(_traffic_messages(False, "u0", brain=True, direction=-1)) == 2


@pytest.mark.parametrize("n,uavs,passes", [(4, 1, 4), (8, 3, 2), (16, 7, 1)])
def test_sizes_build_their_caterpillar_and_lanes(n, uavs, passes):
    sim = Simulation(scenario(robots=n, seed=5, max_ticks=5))
    sim.run()
    app = sim.approach
    assert len(sim.world.uavs) == uavs and app.sweep0.passes == passes
    assert app.sons.brains() == ["u0"]
    assert app.sons.members("u0") == set(app.sons.uav) | set(app.sons.robot)
    assert app.width == pytest.approx(min(n * 0.25, 4.0))


def test_sixteen_robots_single_pass_ends_after_the_hover():
    s = run_trial(scenario(robots=16, seed=2, obstacles=0)).summary
    assert s["alpha"] == 100.0
    assert 1600 < s["T"] < 1700  # one 4 m pass at 0.07 m/s, then 200 ticks of hover


def test_larger_field_and_more_robots():
    s = run_trial(scenario(robots=24, seed=1, obstacles=0, field_width=6.0, field_height=4.0,
                           max_ticks=600)).summary
    assert s["uavs"] == 11 and s["alpha"] > 20


def test_uav_roles():
    sim = Simulation(scenario(seed=1, max_ticks=1))
    sim.run()
    assert sim.approach.uav_for_role("brain") == "u0"
    assert sim.approach.uav_for_role("inner") == "u1"
    assert sim.approach.uav_for_role("hub") is None


def test_extra_results_keys():
    s = run_trial(scenario(seed=1, max_ticks=50)).summary
    for key in ("slot_error_mean_m", "slot_error_p95_m", "fallback_robots",
                "fallback_robot_ticks", "reform_ticks", "brain_changes"):
        assert key in s
    assert s["reform_ticks"] == -1 and s["brain_changes"] == 0


def test_cli_json(cli):
    p = cli("run", "--approach", "hybrid_formation", "--seed", "1", "--max-ticks", "30",
            "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["approach"] == "hybrid_formation" and d["T"] == 30


@pytest.mark.statistical
def test_cheap_calibration():
    """Four seeds: alpha >= 99.5 and rho within the band plus 3 standard errors, the
    spread taken as the larger of the sample's and the study's (SD 0.12, reference 11)."""
    runs = [run_trial(scenario(seed=seed)).summary for seed in (0, 1, 2, 3)]
    alpha = [r["alpha"] for r in runs]
    rho = [r["rho"] for r in runs]
    se_a = statistics.stdev(alpha) / math.sqrt(len(alpha))
    se_r = max(statistics.stdev(rho), 0.12) / math.sqrt(len(rho))
    assert all(r["T"] == 4101 for r in runs)
    assert statistics.mean(alpha) >= 99.5 - 3 * se_a
    assert abs(statistics.mean(rho) - TARGET_RHO) <= RHO_BAND + 3 * se_r


@pytest.mark.statistical
@pytest.mark.parametrize("shape", ["caterpillar", "tree"])
def test_formation_keeps_its_robots_at_32(shape):
    """32 robots on the 8 m field at the baseline density (400 obstacles), seeds 3-5: the
    trees are of their shape, and every trial covers alpha >= 99.5 with at most one robot
    ever fallen back (0 is the goal; in seeds 1-5 one caterpillar trial loses one, lagging
    0.8 m behind its UAV and hidden by an obstacle for longer than it takes to leave the
    view; docs/model.md, "Formations at any size")."""
    runs = [run_trial(scenario(robots=32, obstacles=400, field_width=8.0, field_height=8.0,
                               seed=seed, options={"shape": shape})).summary
            for seed in (3, 4, 5)]
    depth = {r["tree_depth"] for r in runs}
    assert depth == ({7} if shape == "caterpillar" else {2})  # 15 UAVs: a line, or 1+4+10
    assert all(r["alpha"] >= 99.5 for r in runs)
    assert all(r["fallback_robots"] <= 1 for r in runs)
