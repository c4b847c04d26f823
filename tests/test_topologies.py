"""Every topology implements one protocol: has_link, fail and graph(positions, failed)."""

import numpy as np
import pytest

from commsim.engine.topology import Topology
from commsim.topologies.beacon import BeaconLinks
from commsim.topologies.caterpillar import original_gene
from commsim.topologies.sons.protocol import SoNS
from commsim.topologies.star import Star


class _Net:
    def send(self, *a, **k):
        return True


def topologies():
    links = BeaconLinks(["u0"], ["r0", "r1"])
    links.update(np.array([[True, True]]))
    return {"star": Star("u0", ["r0", "r1"]), "beacon": links,
            "sons": SoNS(_Net(), ["u0", "u1", "u2"], [f"r{k}" for k in range(8)],
                         original_gene())}


@pytest.mark.parametrize("name", ["star", "beacon", "sons"])
def test_implements_the_protocol_and_a_failed_node_has_no_links(name):
    t = topologies()[name]
    assert isinstance(t, Topology)
    if name != "sons":
        assert t.has_link("u0", "r0")
    t.fail("u0")
    assert not t.has_link("u0", "r0") and not t.has_link("r0", "u0")
    g = t.graph({"u0": (0.0, 1.0)}, {"r1": True})
    assert g.nodes["u0"]["failed"] and g.degree("u0") == 0
    assert g.nodes["u0"]["pos"] == (0.0, 1.0) and "pos" not in g.nodes["r0"]
    assert g.nodes["r1"]["failed"] and not g.nodes["r0"]["failed"]


def test_graph_accepts_functions_as_well_as_mappings():
    star = topologies()["star"]
    g = star.graph(lambda n: (1.0, 2.0), lambda n: n == "r0")
    assert g.nodes["r1"]["pos"] == (1.0, 2.0) and g.nodes["r0"]["failed"]
    assert sorted(g.edges()) == [("u0", "r0"), ("u0", "r1")]


def _links_all_checked(topology, rng, nodes):
    """Wrap ``topology.links_all`` so that each True it gives is checked against
    ``has_link`` for every receiver, and once more with two random receivers added;
    return the counts [calls, trues, falses with the two added]."""
    seen = [0, 0, 0]
    inner = topology.links_all

    def checked(a, receivers):
        ok = inner(a, receivers)
        seen[0] += 1
        if ok:
            seen[1] += 1
            bad = [r for r in receivers if not topology.has_link(a, r)]
            assert not bad, f"links_all({a}) said True, {bad} unlinked"
        # and with two random nodes added
        extra = list(receivers) + [str(n) for n in rng.choice(nodes, 2)]
        if inner(a, extra):
            assert all(topology.has_link(a, r) for r in extra)
        else:
            seen[2] += 1
        return ok
    topology.links_all = checked
    return seen


@pytest.mark.parametrize("approach, faults", [
    ("hybrid_formation", {"ground": 3}),
    ("hybrid_formation", {"uav": [{"step": 300, "role": "brain"}]}),
    ("centralized_formation", {"ground": 3}), ("predetermined", {})])
def test_links_all_is_true_only_when_every_receiver_is_linked(approach, faults):
    from commsim import Scenario
    from commsim.engine.simulation import Simulation

    sim = Simulation(Scenario(approach=approach, seed=3, max_ticks=1600, faults=faults))
    rng = np.random.default_rng(1)
    nodes = [*sim.world.robots.ids, *sim.world.uavs.ids]
    seen = _links_all_checked(sim.topology, rng, nodes)
    sim.network.link_all = sim.topology.links_all
    sim.run()
    calls, trues, refused = seen
    assert trues > 1000 and refused > 100, seen


def test_a_trial_is_the_same_with_and_without_links_all():
    from commsim import Scenario
    from commsim.engine.simulation import Simulation

    def summary(batch: bool):
        sim = Simulation(Scenario(approach="hybrid_formation", seed=4, max_ticks=1500,
                                  faults={"ground": 2}))
        if not batch:
            sim.network.link_all = None
        s = sim.run().summary
        return {k: v for k, v in s.items() if "wall" not in k}
    assert summary(True) == summary(False)
