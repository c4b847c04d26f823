"""The balanced tree's warm-up: every UAV joins the UAV whose free branch it is in
(docs/model.md, "The balanced tree at 256 and 512 robots"), on hand-built states."""

from commsim.topologies.balanced import balanced_gene
from commsim.topologies.caterpillar import line_slots
from commsim.topologies.gene import UAV
from commsim.topologies.sons.nodes import Child
from commsim.topologies.sons.protocol import SoNS


class FakeNet:
    def __init__(self):
        self.sent = []

    def send(self, a, b, kind, payload=None):
        self.sent.append((a, b, kind, payload))

    def send_many(self, a, bs, kind, payloads):
        for b, p in zip(bs, payloads, strict=True):
            self.sent.append((a, b, kind, p))


class M:
    def __init__(self, sender, kind, payload=None):
        self.sender, self.kind, self.payload = sender, kind, payload


def tree(n_uavs=4, tall=True):
    """A 32-robot balanced tree's SoNS in the warm-up (``join_radius`` set unless not
    ``tall``), u0 high (a recruiting reach), and u0's first UAV branch's place (its body
    frame)."""
    net = FakeNet()
    gene = balanced_gene([(0.0, y) for y in line_slots(32)], 4)
    s = SoNS(net, [f"u{k}" for k in range(n_uavs)], [f"r{k}" for k in range(8)], gene,
             recruit_reach={"u0": 0.75}, join_radius=0.25 if tall else None)
    s.tick = 5
    branch = next(t for _, (kind, t) in s.slots("u0").items() if kind == UAV)
    return s, net, branch


def test_a_parent_invites_the_root_whose_robot_denies_it_at_a_free_branch():
    s, net, (bx, by) = tree()
    s.seen["u0"] = {"r0": (bx, by, 0.0), "r1": (0.0, 0.1, 0.0)}
    s.uav_step("u0", [M("r0", "deny", ("u2", "u2")), M("r1", "deny", ("u3", "u3"))])
    invites = [(b, p) for a, b, kind, p in net.sent if kind == "invite"]
    assert invites == [("u2", ("u0", "u0"))]  # not u3: its robot is at no free branch
    # the root reports for duty to it, as to the parent named in a robot's deny
    net.sent.clear()
    s.uav["u2"].grace_until = 0
    s.uav_step("u2", [M("u0", "invite", ("u0", "u0"))])
    assert [b for a, b, kind, _ in net.sent if kind == "reportForDuty"] == ["u0"]


def test_a_uav_of_the_tree_without_a_branch_for_a_reporter_names_its_parent():
    s, net, _ = tree()
    s.uav["u1"].parent = "u0"
    s.uav["u1"].brain = "u0"
    s._set_gene("u1", next(b for b in s.gene.children if b.kind == UAV))  # its branch
    for k in range(sum(1 for b in s.uav["u1"].gene.children if b.kind == UAV)):
        s.uav["u1"].children[f"x{k}"] = Child(UAV)
    s.seen["u1"] = {"r0": (0.0, 0.0, 0.0)}
    s.uav_step("u1", [M("u0", "brain", ("u0", ())),
                      M("u3", "reportForDuty", ({"r0": (0.0, 0.0, 0.0)}, [], 0, 0, False))])
    assert ("u1", "u3", "deny", ("u0", "u0")) in net.sent


def test_the_caterpillar_has_none_of_it():
    s, net, (bx, by) = tree(tall=False)
    s.recruit_reach.clear()
    s.seen["u0"] = {f"r{k}": (bx + 0.05 * k, by, 0.0) for k in range(5)}
    s.uav_step("u0", [M("r0", "deny", ("u2", "u2"))])
    kinds = [kind for _, _, kind, _ in net.sent]
    assert "invite" not in kinds and kinds.count("recruit") == 5
    # nor a deny to a reporter it does not take
    s.uav["u1"].parent, s.uav["u1"].brain = "u0", "u0"
    s._set_gene("u1", next(b for b in s.gene.children if b.kind == UAV))
    net.sent.clear()
    s.uav_step("u1", [M("u0", "brain", ("u0", ())),
                      M("u3", "reportForDuty", ({"r0": (0.0, 0.0, 0.0)}, [], 0, 0, False))])
    assert not [m for m in net.sent if m[2] == "deny"]


def test_a_parent_asks_the_nearest_child_with_a_surplus_for_a_spare():
    # u1 comes first among u0's children but is far from u0's unfilled slot; u2 is near
    s, net, _ = tree(tall=False)
    (px, py), _direct = s._needs("u0")[0]
    for v, pose in (("u1", (px + 6.0, py, 0.0)), ("u2", (px + 0.3, py, 0.0))):
        s.uav["u0"].children[v] = Child(UAV, pose=pose, spare=2)
    s._ask_spares("u0")
    assert [b for a, b, kind, _ in net.sent if kind == "assign"] == ["u2"]
