"""The modelled network, driven directly with fake positions, ranges and links."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from commsim.config.scenario import NetworkConfig
from commsim.network.network import DROP_CAUSES, AccountingError, Network

FAST = settings(max_examples=40, deadline=None)


def make_net(seed=0, pos=None, ranges=None, link=None, locate_many=False, **cfg):
    pos = pos if pos is not None else {}
    ranges = ranges if ranges is not None else {}
    config = NetworkConfig(**cfg)
    config.validate()

    def geometry(nodes):
        return {n: (*pos.get(n, (0.0, 0.0)), ranges.get(n, 1.5)) for n in nodes}

    return Network(config, np.random.default_rng(seed),
                   position=lambda n: pos.get(n, (0.0, 0.0)),
                   radio_range=lambda n: ranges.get(n, 1.5), link=link,
                   locate_many=geometry if locate_many else None)


def tick(net, t, sends=()):
    """One engine tick: deliver, controllers send, end of tick. Returns the inboxes."""
    net.deliver(t)
    boxes = {n: list(msgs) for n, msgs in net._inbox.items()}
    for s in sends:
        net.send(*s)
    net.end_tick(t)
    return boxes


def payloads(net, node):
    return [m.payload for m in net.inbox(node)]


def apply_event(net, event, node):
    """A random fault between ticks: kill, blackout on/off, or a config swap."""
    if event == "kill":
        net.kill(node)
    elif event == "dark":
        net.start_blackout(node=node)
    elif event == "light":
        net.end_blackout(node=node)
    elif event == "swap":
        net.set_config(NetworkConfig(capacity_msgs=1, latency=2))


# ------------------------------------------------------------------- topology and range
@FAST
@given(st.data())

def test_delivery_iff_link_and_in_senders_range(data):
    n = data.draw(st.integers(2, 7))
    nodes = [f"r{k}" for k in range(n)]
    coord = st.floats(-3, 3, allow_nan=False)
    pos = {v: (data.draw(coord), data.draw(coord)) for v in nodes}
    ranges = {v: data.draw(st.floats(0.05, 4)) for v in nodes}
    pairs = [(a, b) for a in nodes for b in nodes if a != b]
    links = set(data.draw(st.lists(st.sampled_from(pairs), unique=True)))
    net = make_net(pos=pos, ranges=ranges, link=lambda a, b: (a, b) in links)
    tick(net, 1, [(a, b, "k", (a, b)) for a, b in pairs])
    net.deliver(2)
    for a, b in pairs:
        d = math.dist(pos[a], pos[b])
        expected = (a, b) in links and d < ranges[a]
        assert ((a, b) in payloads(net, b)) == expected, (a, b, d, ranges[a])
    c = net.counters()
    no_link = sum((a, b) not in links for a, b in pairs)
    assert c["msgs_dropped_no_link"] == no_link
    assert c["msgs_delivered"] + c["msgs_dropped_out_of_range"] + no_link == len(pairs)


def test_range_is_the_senders_and_strict():
    pos = {"u0": (0.0, 0.0), "r0": (1.0, 0.0)}
    net = make_net(pos=pos, ranges={"u0": 2.0, "r0": 1.0})
    assert net.send("u0", "r0", "k")
    assert not net.send("r0", "u0", "k")  # exactly at range: out
    net.config = NetworkConfig(range_check=False)
    assert net.send("r0", "u0", "k")


# ---------------------------------------------------------------------------- timing
def test_default_latency_is_one_tick():
    net = make_net()
    tick(net, 5, [("u0", "r0", "drive", "x")])
    assert net.inbox("r0") == []
    net.deliver(6)
    [m] = net.inbox("r0")
    assert (m.sender, m.kind, m.payload, m.sent, m.due) == ("u0", "drive", "x", 5, 6)
    net.end_tick(6)
    net.deliver(7)
    assert net.inbox("r0") == []


@pytest.mark.parametrize("cfg", [
    {}, {"loss": 0.0}, {"latency": 3}, {"latency_kind": "uniform", "latency": 2, "latency_max": 2},
    {"latency_kind": "exponential", "latency_mean": 0.0},
    {"capacity_msgs": 2, "capacity_bytes": 40, "link_capacity_msgs": 1, "queue_limit": 3},
])
def test_deterministic_network_draws_nothing_from_rng(cfg):
    net = make_net(**cfg)
    before = json.dumps(net.rng.bit_generator.state)
    for t in range(1, 30):
        tick(net, t, [("u0", f"r{k}", "drive") for k in range(5)])
    assert net.delivered > 0
    assert json.dumps(net.rng.bit_generator.state) == before


@pytest.mark.parametrize("latency", [1, 2, 7])
def test_fixed_latency_exact(latency):
    net = make_net(latency=latency)
    seen = []
    for t in range(1, 40):
        boxes = tick(net, t, [("u0", "r0", "k", t)])
        seen += [(t, m.payload) for m in boxes.get("r0", [])]
    assert seen == [(s + latency, s) for s in range(1, 40 - latency)]


def test_uniform_latency_covers_its_range_and_only_it():
    net = make_net(seed=3, latency_kind="uniform", latency=2, latency_max=5)
    lat = []
    for t in range(1, 2000):
        boxes = tick(net, t, [("u0", "r0", "k", t)])
        lat += [t - m.payload for m in boxes.get("r0", [])]
    assert set(lat) == {2, 3, 4, 5}
    se = math.sqrt(((5 - 2 + 1) ** 2 - 1) / 12 / len(lat))
    assert abs(np.mean(lat) - 3.5) < 4 * se


def test_exponential_latency_floor_and_mean():
    floor, mean = 2, 1.5
    net = make_net(seed=4, latency_kind="exponential", latency=floor, latency_mean=mean)
    lat = []
    for t in range(1, 4000):
        boxes = tick(net, t, [("u0", "r0", "k", t)])
        lat += [t - m.payload for m in boxes.get("r0", [])]
    assert min(lat) >= floor + 1  # ceil of a continuous draw is at least 1
    # ceil(Exp(mean)) is geometric on {1, 2, ...} with success probability 1 - exp(-1/mean)
    q = 1 - math.exp(-1 / mean)
    expect, sd = floor + 1 / q, math.sqrt((1 - q) / q**2)
    assert abs(np.mean(lat) - expect) < 4 * sd / math.sqrt(len(lat))


# ------------------------------------------------------------------------------- loss
@pytest.mark.parametrize("p", [0.05, 0.3, 0.8])
def test_bernoulli_drop_rate_converges_to_p(p):
    net = make_net(seed=11, loss=p)
    n = 0
    for t in range(1, 201):
        tick(net, t, [("u0", f"r{k}", "k") for k in range(100)])
        n += 100
    rate = net.dropped["loss"] / n
    assert abs(rate - p) < 4 * math.sqrt(p * (1 - p) / n)


# fixed cases rather than hypothesis: a failing statistical test should not shrink for minutes
@pytest.mark.parametrize("gb,bg,lg,lb", [
    (0.02, 0.05, 0.0, 1.0), (0.1, 0.4, 0.05, 0.7), (0.5, 0.5, 0.2, 0.9), (0.3, 0.9, 0.0, 0.5)])
def test_gilbert_elliott_rate_converges_to_stationary_loss(gb, bg, lg, lb):
    net = make_net(seed=5, loss_kind="gilbert_elliott", ge_p_good_bad=gb, ge_p_bad_good=bg,
                   ge_loss_good=lg, ge_loss_bad=lb)
    links, ticks = 20, 1000
    for t in range(1, ticks + 1):
        tick(net, t, [("u0", f"r{k}", "k") for k in range(links)])
    pi_b = gb / (gb + bg)
    expect = pi_b * lb + (1 - pi_b) * lg
    # variance of the mean of a 2-state Markov-modulated Bernoulli sequence, per link
    lam = 1 - gb - bg
    var_state = pi_b * (1 - pi_b) * (lb - lg) ** 2
    var_each = pi_b * lb * (1 - lb) + (1 - pi_b) * lg * (1 - lg)
    se = math.sqrt((var_each + var_state * (1 + lam) / (1 - lam)) / (links * ticks))
    rate = net.dropped["loss"] / (links * ticks)
    assert abs(rate - expect) < 5 * se + 2 * pi_b / ticks  # 2nd term: start in good state


def test_gilbert_elliott_is_bursty_per_directed_link():
    net = make_net(seed=6, loss_kind="gilbert_elliott", ge_p_good_bad=0.05, ge_p_bad_good=0.2)
    lost_runs, run = [], 0
    for t in range(1, 20001):
        before = net.dropped["loss"]
        tick(net, t, [("u0", "r0", "k")])
        if net.dropped["loss"] > before:
            run += 1
        elif run:
            lost_runs.append(run)
            run = 0
    # with loss 1 in bad and 0 in good, a burst lasts Geometric(p_bad_good): mean 5
    assert abs(np.mean(lost_runs) - 5) < 4 * math.sqrt(0.8 / 0.2**2 / len(lost_runs))
    assert set(net._ge_bad) == {("u0", "r0")}


# -------------------------------------------------------------------- bandwidth, queues
def test_queue_is_fifo_at_one_message_per_tick():
    net = make_net(capacity_msgs=1)
    got = []
    for t in range(1, 10):
        boxes = tick(net, t, [("u0", "r0", "k", i) for i in range(5)] if t == 1 else [])
        got += [(t, m.payload) for m in boxes.get("r0", [])]
    assert got == [(2 + i, i) for i in range(5)]
    assert net.counters()["queue_peak"] == 4


@FAST
@given(st.integers(0, 30), st.integers(1, 8), st.integers(0, 10))
def test_overflow_drops_exactly_the_excess_newest_first(n, cap, limit):
    net = make_net(capacity_msgs=cap, queue_limit=limit)
    tick(net, 1, [("u0", "r0", "k", i) for i in range(n)])
    excess = max(n - cap - limit, 0)
    assert net.dropped["queue_overflow"] == excess
    kept = []
    for t in range(2, 2 + n + 2):
        kept += [m.payload for m in tick(net, t).get("r0", [])]
    assert kept == list(range(n - excess))


@pytest.mark.parametrize("order, first", [("fifo", ["r1", "r2"]), ("uavs_first", ["u2", "u3"])])
def test_queue_order_decides_who_goes_first(order, first):
    net = make_net(capacity_msgs=2, queue_order=order)
    tick(net, 1, [("u0", "r1", "drive"), ("u0", "r2", "drive"), ("u0", "u2", "drive"),
                  ("u0", "u3", "brain")])
    got = [[m.receiver for m in msgs] for msgs in tick(net, 2).values()]
    assert sorted(r for box in got for r in box) == first


@pytest.mark.parametrize("order, kept, lost", [("fifo", ["r1", "u1"], "u2"),
                                                ("uavs_first", ["u1", "u2"], "r1")])
def test_uavs_first_overtakes_waiting_robot_messages_and_drops_them_first(order, kept, lost):
    net = make_net(capacity_msgs=1, queue_limit=1, queue_order=order)
    tick(net, 1, [("u0", "r0", "drive"), ("u0", "r1", "drive")])  # r0 goes, r1 waits
    tick(net, 2, [("u0", "u1", "brain"), ("u0", "u2", "brain")])  # one goes, one overflows
    assert net.dropped["queue_overflow"] == 1
    got = []
    for t in range(3, 7):
        got += [m.receiver for msgs in tick(net, t).values() for m in msgs]
    assert got == kept and lost not in got
    net.check_accounting()


def test_queue_order_unknown_is_refused_with_its_field():
    from commsim.config.errors import ConfigError
    with pytest.raises(ConfigError, match=r"network.queue_order: must be one of fifo, uavs_first"):
        NetworkConfig(queue_order="lifo").validate()


@FAST
@given(st.integers(1, 40), st.integers(1, 12))
def test_hub_delivers_min_n_c_per_tick(children, cap):
    net = make_net(capacity_msgs=cap, queue_limit=10**6)
    kids = [f"r{k}" for k in range(children)]
    for t in range(1, 12):
        boxes = tick(net, t, [("u0", kid, "drive") for kid in kids])
        if t > 1:
            assert sum(len(v) for v in boxes.values()) == min(children, cap)
    net.check_accounting()


def test_byte_capacity_limits_throughput_and_oversize_waits():
    net = make_net(capacity_bytes=48)
    for t in range(1, 6):
        boxes = tick(net, t, [("u0", f"r{k}", "k", None, 16) for k in range(5)])
        if t > 1:
            assert sum(len(v) for v in boxes.values()) == 3
    # big takes ceil(40/16) = 3 ticks of credit; the 8 bytes left over fit 8 but not 9
    for small, small_arrives in ((8, 4), (9, 5)):
        net = make_net(capacity_bytes=16)
        tick(net, 1, [("u0", "r0", "big", None, 40), ("u0", "r0", "small", None, small)])
        arrivals = {}
        for t in range(2, 8):
            for m in tick(net, t).get("r0", []):
                arrivals[m.kind] = t
        assert arrivals == {"big": 4, "small": small_arrives}


@FAST
@given(st.integers(4, 64), st.lists(st.integers(1, 150), min_size=1, max_size=6),
       st.integers(5, 40))
def test_byte_capacity_long_run_throughput_is_the_capacity(cap, sizes, ticks):
    net = make_net(capacity_bytes=cap, queue_limit=10**6)
    got = 0
    for t in range(1, ticks + 2):  # always backlogged: 2 x cap + max size offered per tick
        offered = [("u0", "r0", "k", None, sz) for sz in sizes * (2 * cap // sum(sizes) + 2)]
        got += sum(m.size for m in tick(net, t, offered if t <= ticks else []).get("r0", []))
    # bytes transmitted in ticks 1..T are read in ticks 2..T+1
    assert cap * ticks - max(sizes) < got <= cap * ticks


def test_link_capacity_lets_other_links_pass():
    net = make_net(link_capacity_msgs=1)
    sends = [("u0", "r0", "k", i) for i in range(3)] + [("u0", "r1", "k", 9)]
    boxes = [tick(net, 1, sends)] + [tick(net, t) for t in range(2, 6)]
    assert [payloads_of(b, "r0") for b in boxes] == [[], [0], [1], [2], []]
    assert [payloads_of(b, "r1") for b in boxes] == [[], [9], [], [], []]


def test_link_capacity_keeps_fifo_order_of_skipped_messages():
    net = make_net(capacity_msgs=2, link_capacity_msgs=1)
    sends = [("u0", "r0", "k", i) for i in range(3)] + [("u0", "r1", "k", "a"),
                                                         ("u0", "r1", "k", "b"),
                                                         ("u0", "r2", "k", "c")]
    arrivals = {}
    for t in range(1, 7):
        for node, msgs in tick(net, t, sends if t == 1 else []).items():
            arrivals.update({m.payload: (node, t) for m in msgs})
    assert arrivals == {0: ("r0", 2), "a": ("r1", 2), 1: ("r0", 3), "b": ("r1", 3),
                        2: ("r0", 4), "c": ("r2", 4)}


def payloads_of(boxes, node):
    return [m.payload for m in boxes.get(node, [])]


def test_capacity_change_to_unlimited_flushes_queue_in_order():
    net = make_net(capacity_msgs=1)
    tick(net, 1, [("u0", "r0", "k", i) for i in range(4)])
    net.set_config(NetworkConfig())
    boxes = tick(net, 2, [("u0", "r0", "k", 9)])
    assert payloads_of(boxes, "r0") == [0]
    assert payloads_of(tick(net, 3), "r0") == [1, 2, 3, 9]


# ------------------------------------------------------------------------- accounting
CONFIGS = st.fixed_dictionaries({
    "loss": st.sampled_from([0.0, 0.2, 0.9]),
    "loss_kind": st.sampled_from(["bernoulli", "gilbert_elliott"]),
    "ge_p_good_bad": st.floats(0, 1), "ge_p_bad_good": st.floats(0, 1),
    "latency": st.integers(1, 4),
    "latency_kind": st.sampled_from(["fixed", "uniform", "exponential"]),
    "latency_max": st.integers(4, 6), "latency_mean": st.floats(0, 3),
    "capacity_msgs": st.none() | st.integers(1, 5),
    "capacity_bytes": st.none() | st.integers(8, 64),
    "link_capacity_msgs": st.none() | st.integers(1, 3),
    "queue_limit": st.integers(0, 6),
    "queue_order": st.sampled_from(["fifo", "uavs_first"]),
})
NODES = [f"r{k}" for k in range(4)] + ["u0", "u1"]
SEND = st.tuples(st.sampled_from(NODES), st.sampled_from(NODES), st.sampled_from("abc"),
                 st.none(), st.integers(1, 40))
EVENT = st.sampled_from(["none", "none", "kill", "dark", "light", "swap"])


@settings(max_examples=60, deadline=None)
@given(CONFIGS, st.lists(st.tuples(st.lists(SEND, max_size=12), EVENT, st.sampled_from(NODES)),
                         min_size=1, max_size=25), st.integers(0, 2**16))
def test_accounting_balances_every_tick(cfg, script, seed):
    pos = {n: (0.4 * k, 0.0) for k, n in enumerate(NODES)}
    net = make_net(seed=seed, pos=pos, link=lambda a, b: a != "r3", **cfg)
    for t, (sends, event, node) in enumerate(script, start=1):
        net.deliver(t)
        net.check_accounting()
        for s in sends:
            net.send(*s)
        net.check_accounting()
        net.end_tick(t)
        net.check_accounting()
        apply_event(net, event, node)
        net.check_accounting()
    c = net.counters()
    assert c["msgs_sent"] == c["msgs_delivered"] + c["msgs_dropped"] + c["msgs_in_flight"]


def test_check_accounting_detects_imbalance():
    net = make_net(capacity_msgs=1)
    tick(net, 1, [("u0", "r0", "k"), ("u0", "r1", "k")])
    net.check_accounting()
    net._queues["u0"].pop()  # lose a message without counting it
    with pytest.raises(AccountingError, match="total"):
        net.check_accounting(detail=False)
    net = make_net()
    tick(net, 1, [("u0", "r0", "a")])
    net._sent["u0", "a"] -= 1
    net._sent["u1", "a"] += 1  # right total, wrong node
    net.check_accounting(detail=False)
    with pytest.raises(AccountingError, match="nodes u"):
        net.check_accounting()


# ------------------------------------------------------------------------------ faults
def test_killed_node_sends_and_receives_nothing():
    net = make_net(capacity_msgs=1, latency=2)
    tick(net, 1, [("u0", "r0", "k"), ("u0", "r0", "k"), ("r1", "r0", "k")])
    net.kill("r0")
    net.kill("u0")
    assert not net.send("r0", "r1", "k")
    assert not net.send("r1", "r0", "k")
    got = [tick(net, t) for t in range(2, 6)]
    assert all("r0" not in b for b in got)
    c = net.counters()
    # 1 u0 message queued (flushed), 1 u0 and 1 r1 message in flight, 2 refused at send
    assert c["msgs_dropped_dead_node"] == 5
    assert c["msgs_delivered"] == 0
    net.check_accounting()


def test_node_and_link_blackout_and_nesting():
    net = make_net()
    net.start_blackout(node="r0")
    net.start_blackout(node="r0")
    net.start_blackout(link=("r2", "u0"))
    assert not net.send("u0", "r0", "k")
    assert not net.send("r0", "r1", "k")
    assert not net.send("r2", "u0", "k") and not net.send("u0", "r2", "k")
    assert net.send("u0", "r1", "k")
    net.end_blackout(node="r0")
    assert not net.send("u0", "r0", "k")  # one blackout of r0 is still on
    net.end_blackout(node="r0")
    net.end_blackout(link=("u0", "r2"))
    assert net.send("u0", "r0", "k") and net.send("r2", "u0", "k")
    assert net.dropped["blackout"] == 5


def test_blackout_drops_messages_already_in_flight_and_queued():
    net = make_net(latency=3)
    tick(net, 1, [("u0", "r0", "k")])
    net.start_blackout(node="r0")
    tick(net, 2)
    tick(net, 3)
    net.deliver(4)
    assert net.inbox("r0") == [] and net.dropped["blackout"] == 1
    net = make_net(capacity_msgs=1)
    tick(net, 1, [("u0", "r1", "k"), ("u0", "r0", "k")])
    net.start_blackout(link=("u0", "r0"))
    tick(net, 2)
    assert net.dropped["blackout"] == 1 and net.queued == 0


def test_config_swap_takes_effect_at_once():
    net = make_net()
    tick(net, 1, [("u0", "r0", "k", 1)])
    net.set_config(NetworkConfig(latency=4))
    boxes = [tick(net, t, [("u0", "r0", "k", t)] if t == 2 else []) for t in range(2, 8)]
    assert [payloads_of(b, "r0") for b in boxes] == [[1], [], [], [], [2], []]


# ----------------------------------------------------------------------------- counters
def test_counters_flat_numbers_and_causes_in_sync():
    net = make_net(seed=1, loss=0.3, capacity_msgs=2, queue_limit=1,
                   latency_kind="uniform", latency_max=4,
                   link=lambda a, b: b != "r9", pos={"r8": (9.0, 9.0)})
    for t in range(1, 30):
        tick(net, t, [("u0", "r0", "a"), ("u0", "r1", "b"), ("u0", "r2", "b"), ("u0", "r9", "a"),
                      ("u0", "r8", "b"), ("r1", "r0", "a")])
    net.kill("r1")
    c = net.counters()
    assert all(isinstance(v, int | float) and not isinstance(v, bool) for v in c.values())
    assert json.loads(json.dumps(c)) == c
    assert {k[len("msgs_dropped_"):] for k in c if k.startswith("msgs_dropped_")} \
        == set(DROP_CAUSES)
    assert c["msgs_dropped"] == sum(c[f"msgs_dropped_{k}"] for k in DROP_CAUSES)
    for cause in ("no_link", "out_of_range", "loss", "queue_overflow"):
        assert c[f"msgs_dropped_{cause}"] > 0, cause
    assert 2 <= c["latency_p95"] <= c["latency_max"] <= 4 + 30
    assert c["queue_peak"] == 1
    d = net.counters_detail()
    json.dumps(d)
    assert sum(r["sent"] for r in d["nodes"].values()) == c["msgs_sent"]
    assert sum(r["delivered"] for r in d["kinds"].values()) == c["msgs_delivered"]
    assert sum(r["received"] for r in d["nodes"].values()) == c["msgs_delivered"]
    assert sum(d["latency_histogram"].values()) == c["msgs_delivered"]
    assert d["nodes"]["u0"]["queue_peak"] == 1
    assert set(d["kinds"]) == {"a", "b"}
    net.check_accounting()


def test_latency_percentiles_from_histogram():
    net = make_net()
    net._latency_hist.update({1: 90, 5: 6, 9: 4})
    assert net.latency_percentile(90) == 1
    assert net.latency_percentile(95) == 5
    assert net.latency_percentile(100) == 9
    assert make_net().latency_percentile(95) == 0


def _runs(sends, kinds=False):
    """Consecutive sends with the same sender, kind and size, as send_many batches; with
    ``kinds``, of any kinds (one kind per message)."""
    runs = []
    for k, (a, b, kind, size) in enumerate(sends):
        if runs and runs[-1][0] == (a, None if kinds else kind, size):
            runs[-1][1].append((b, kind, k))
        else:
            runs.append(((a, None if kinds else kind, size), [(b, kind, k)]))
    return runs


def _snapshot(net):
    boxes = {n: [(m.sender, m.receiver, m.kind, m.payload, m.size, m.sent, m.due)
                 for m in msgs] for n, msgs in net._inbox.items() if msgs}
    return boxes, net.counters(), net.counters_detail()


MANY_SEND = st.tuples(st.sampled_from(NODES), st.sampled_from(NODES), st.sampled_from("ab"),
                      st.sampled_from([8, 16, 40]))


@settings(max_examples=60, deadline=None)
@given(CONFIGS, st.lists(st.tuples(st.lists(MANY_SEND, max_size=14), EVENT,
                                   st.sampled_from(NODES)), min_size=1, max_size=20),
       st.integers(0, 2**16), st.booleans(), st.booleans(), st.booleans())
def test_send_many_is_exactly_a_send_per_receiver(cfg, script, seed, range_check, kinds,
                                                  locate_many):
    """Same inboxes, counters, breakdowns and random draws, tick by tick, with one kind for
    a batch or one per message, positions looked up one by one or all at once."""
    pos = {n: (0.4 * k, 0.0) for k, n in enumerate(NODES)}  # u1 is out of r0's range

    def run(batched):
        net = make_net(seed=seed, pos=pos, link=lambda a, b: a != "r3" and b != "r2",
                       range_check=range_check, locate_many=batched and locate_many, **cfg)
        out = []
        for t, (sends, event, node) in enumerate(script, start=1):
            net.deliver(t)
            out.append(_snapshot(net))
            if batched:
                accepted = [net.send_many(a, [b for b, _, _ in group],
                                          [c for _, c, _ in group] if kind is None else kind,
                                          [(t, k) for _, _, k in group], size)
                            for (a, kind, size), group in _runs(sends, kinds)]
                out.append(sum(accepted))
            else:
                out.append(sum(net.send(a, b, kind, (t, k), size)
                               for k, (a, b, kind, size) in enumerate(sends)))
            net.check_accounting()
            net.end_tick(t)
            apply_event(net, event, node)
        out.append(_snapshot(net))
        out.append((net.rng.bit_generator.state, len(net._uniforms)))
        return out

    assert run(True) == run(False)


def test_send_many_counts_and_refuses_per_message():
    net = make_net(pos={"r2": (5.0, 0.0)}, link=lambda a, b: b != "r1")
    net.deliver(1)
    assert net.send_many("u0", ["r0", "r1", "r2", "r3"], "drive", [1, 2, 3, 4]) == 2
    assert net.send_many("u0", [], "drive") == 0
    c = net.counters()
    assert c["msgs_sent"] == 4 and c["msgs_dropped_no_link"] == 1
    assert c["msgs_dropped_out_of_range"] == 1
    net.end_tick(1)
    net.deliver(2)
    assert payloads(net, "r0") == [1] and payloads(net, "r3") == [4]
    with pytest.raises(ValueError, match="payloads"):
        net.send_many("u0", ["r0"], "drive", [1, 2])
    with pytest.raises(ValueError, match="kinds"):
        net.send_many("u0", ["r0"], ["drive", "stop"])
    assert net.counters()["msgs_sent"] == 4  # nothing counted for a refused call
