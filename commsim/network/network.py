"""The modelled network every coordination message passes through (``docs/network.md``).

A message's path, in the order the checks are made:

1. **Send** (controller step of tick t): the message is refused at once if either end is
   dead or blacked out, if the current topology has no link (``link(sender, receiver)``)
   or if the receiver is not strictly within the sender's radio range at the current
   positions. Refused messages are counted as dropped and ``send`` returns False.
2. **Queue**: an accepted message waits in the sender's send queue: FIFO, or with the
   messages to UAVs ahead of those to robots (``queue_order = "uavs_first"``).
3. **Transmit** (``end_tick(t)``): each node transmits from the head of its queue up to its
   capacity (messages and bytes per tick, and messages per directed link per tick).
   What is left waits for the next tick; beyond ``queue_limit`` waiting messages the
   newest are dropped (``queue_overflow``). A transmitted message may be lost (Bernoulli,
   or Gilbert-Elliott per directed link) and is otherwise given a latency L >= 1.
4. **Deliver** (``deliver(t + L)``, step 4 of that tick): it enters the receiver's inbox
   unless the receiver has died or is blacked out meanwhile. An inbox holds only the
   messages delivered in the current tick, as an ARGoS radio does.

With unlimited capacity a message is transmitted as it is sent, so nothing ever waits and
the default :class:`~commsim.config.scenario.NetworkConfig` (latency 1, no loss, unlimited
capacity) is exactly the original's radio: sent at t, read at t + 1, gone at t + 2. The
random stream is drawn from only for loss (p > 0 or Gilbert-Elliott) and random latency,
so a network with p = 0 gives byte-identical runs to the default.

Messages in flight are kept in one list per due tick rather than as one simpy event each:
see ``docs/network.md`` for the cost argument.

An optional ``tap`` (None by default) hears the outcome of every message, for replays
such as ``commsim view``; it draws nothing from the random stream and changes no result.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict, deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from itertools import chain, repeat
from operator import attrgetter
from typing import Any

import numpy as np

from commsim.config.scenario import NetworkConfig

__all__ = ["COUNT_BATCH", "DROP_CAUSES", "AccountingError", "Message", "Network"]

DROP_CAUSES = ("no_link", "out_of_range", "loss", "queue_overflow", "dead_node", "blackout")
"""Every reason a message can be dropped; each has a ``msgs_dropped_<cause>`` counter."""


class AccountingError(AssertionError):
    """The message counters do not balance: sent != delivered + dropped + in flight."""


@dataclass(slots=True)
class Message:
    """One message: sender, receiver, kind, payload, size (bytes) and send tick.

    ``due`` is the tick it is delivered at, set when it is transmitted.
    """

    sender: str
    """Node id of the sender."""
    receiver: str
    """Node id of the receiver."""
    kind: str
    """Message type, e.g. ``"drive"``."""
    payload: Any
    """Whatever the sender passed; delivered as is."""
    size: int
    """Bytes, counted against ``capacity_bytes``."""
    sent: int
    """Tick of the send."""
    due: int = 0
    """Tick of delivery, set when the message is transmitted (0 while it waits)."""


def _always(sender: str, receiver: str) -> bool:
    return True


def _uavs_first(queue: deque[Message]) -> deque[Message]:
    """``queue`` with the messages to UAVs (``u<k>``) ahead of the others, each class in
    its own order (``queue_order = "uavs_first"``).

    Examples
    --------
    >>> q = deque([Message("u0", r, "drive", None, 16, 1) for r in ("r1", "u2", "r3", "u4")])
    >>> [m.receiver for m in _uavs_first(q)]
    ['u2', 'u4', 'r1', 'r3']
    """
    first = [m for m in queue if m.receiver[0] == "u"]
    if not first or len(first) == len(queue):
        return queue
    return deque(chain(first, (m for m in queue if m.receiver[0] != "u")))


def _link_key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


_SENDER_KIND_SENT_DUE = attrgetter("sender", "kind", "sent", "due")
_RECEIVER = attrgetter("receiver")
_RNG_BLOCK = 1024
"""Uniforms are drawn from the rng this many at a time: a scalar draw costs ~1 us."""
COUNT_BATCH = 1024
"""Delivered messages are counted (by sender, kind and latency) this many at a time."""


class Network:
    """Radio channels between nodes: topology and range checks, queues, loss, latency.

    Parameters
    ----------
    config : NetworkConfig
        Latency, loss and capacity parameters (swap with :meth:`set_config`).
    rng : numpy.random.Generator
        The trial's network stream, drawn from only when loss or random latency is on.
    position : callable
        ``position(node) -> (x, y)`` at the current tick.
    radio_range : callable
        ``radio_range(node) -> metres``.
    link : callable, optional
        ``link(sender, receiver) -> bool``: whether the current topology has the link.
        Approaches replace the attribute ``link`` in their ``setup``.
    locate_many : callable, optional
        ``locate_many(nodes) -> {node: (x, y, range)}``: ``position`` and ``radio_range``
        of many nodes in one call (the same values), used by :meth:`send_many`; nodes it
        leaves out are looked up one by one when they are needed.
    locate_all : callable, optional
        ``locate_all() -> {node: (x, y, range)}``: the same for every node, read once per
        tick at the first range check (then no other lookup is needed that tick: a tick's
        cost does not grow with the number of calls that send). Takes precedence over
        ``locate_many``; nodes it leaves out are looked up one by one.
    link_all : callable, optional
        ``link_all(sender, receivers) -> bool``: True only if ``link(sender, r)`` holds for
        every ``r`` of ``receivers``. :meth:`send_many` asks it once per call and skips the
        per-message ``link`` when it says True; False (it may be cautious) means asking
        ``link`` for each message. The engine sets the attribute from a topology's
        ``links_all``.

    Examples
    --------
    >>> import numpy as np
    >>> from commsim.config.scenario import NetworkConfig
    >>> net = Network(NetworkConfig(), np.random.default_rng(0),
    ...               position=lambda n: (0.0, 0.0), radio_range=lambda n: 1.5)
    >>> net.deliver(1); net.send("u0", "r0", "drive", payload=(1, 2)); net.end_tick(1)
    True
    >>> net.deliver(2); [m.payload for m in net.inbox("r0")]
    [(1, 2)]
    >>> net.deliver(3); net.inbox("r0")
    []
    """

    def __init__(self, config: NetworkConfig, rng: np.random.Generator,
                 position: Callable[[str], tuple[float, float]],
                 radio_range: Callable[[str], float],
                 link: Callable[[str, str], bool] | None = None,
                 locate_many: Callable[[list[str]], dict[str, tuple[float, float, float]]]
                 | None = None,
                 locate_all: Callable[[], dict[str, tuple[float, float, float]]] | None = None,
                 link_all: Callable[[str, list[str]], bool] | None = None):
        self.rng = rng
        self.position = position
        self.radio_range = radio_range
        self.link = link or _always
        self.link_all = link_all
        self.locate_many = locate_many
        self.locate_all = locate_all
        self.tick = 0
        self.dead: set[str] = set()
        self._due: dict[int, list[Message]] = defaultdict(list)
        self._inbox: dict[str, list[Message]] = {}
        self._queues: dict[str, deque[Message]] = {}  # only nodes with a non-empty queue
        self._credit: dict[str, int] = {}  # byte credit carried by a backlogged node
        self._ge_bad: dict[tuple[str, str], bool] = {}
        self._uniforms: list[float] = []
        self._geometry: dict[str, tuple[float, float, float]] = {}  # node -> x, y, range
        self._dark_nodes: dict[str, int] = {}  # node -> number of active blackouts
        self._dark_links: dict[tuple[str, str], int] = {}
        self._dark = False  # any blackout on: the only case that needs per-message checks
        # Totals, kept as plain attributes because they are read often.
        self.sent = 0
        self.dropped = dict.fromkeys(DROP_CAUSES, 0)
        self._delivered_total = 0
        self._latency_total = 0
        # Delivered buckets not yet counted: delivery bookkeeping is done in batches.
        self._uncounted: list[list[Message]] = []
        self._uncounted_n = 0
        # Breakdowns, keyed by (sender, kind) so that per-node and per-kind views both sum.
        self._sent: dict[tuple[str, str], int] = defaultdict(int)
        self._delivered: dict[tuple[str, str], list[int]] = {}  # -> [count, latency sum]
        self._dropped: dict[tuple[str, str, str], int] = defaultdict(int)
        self._received: Counter[str] = Counter()
        self._latency_hist: dict[int, int] = defaultdict(int)
        self._queue_peak: dict[str, int] = defaultdict(int)
        self.tap: Callable[[str, str, str, str], None] | None = None
        """Observer of every message outcome, ``tap(sender, receiver, kind, outcome)`` with
        outcome ``"delivered"`` or a drop cause; None (the default) costs one test per
        drop and per delivering tick."""
        self.config = config

    # ------------------------------------------------------------------ configuration
    @property
    def config(self) -> NetworkConfig:
        """The parameters in force; assigning a new config takes effect at once."""
        return self._config

    @config.setter
    def config(self, config: NetworkConfig) -> None:
        self._config = config
        c = config
        self._direct = (c.capacity_msgs is None and c.capacity_bytes is None
                        and c.link_capacity_msgs is None)
        self._ge = c.loss_kind == "gilbert_elliott"
        self._lossy = self._ge or c.loss > 0.0
        deterministic = (c.latency_kind == "fixed"
                         or (c.latency_kind == "uniform" and c.latency_max == c.latency)
                         or (c.latency_kind == "exponential" and c.latency_mean == 0.0))
        self._fixed_latency = c.latency if deterministic else 0
        self._plain = self._direct and not self._lossy and deterministic
        self._range_check = c.range_check

    def set_config(self, config: NetworkConfig) -> None:
        """Swap in new parameters (a scheduled network change).

        Messages already in flight keep their due tick; queued messages are transmitted
        under the new capacities from the next :meth:`end_tick`.

        Parameters
        ----------
        config : NetworkConfig
            The parameters from now on (already validated).
        """
        self.config = config

    # ----------------------------------------------------------------------- sending
    def send(self, sender: str, receiver: str, kind: str, payload: Any = None,
             size: int = 16) -> bool:
        """Send one message from ``sender`` to ``receiver``.

        Parameters
        ----------
        sender, receiver : str
            Node ids (``r<k>`` ground robots, ``u<k>`` UAVs).
        kind : str
            Message type, e.g. ``"drive"``; counted separately.
        payload : object, optional
            Delivered as is (not copied).
        size : int, optional
            Bytes, for the byte capacity.

        Returns
        -------
        bool
            True if the message was accepted. False if it was dropped at once (dead or
            blacked-out end, no link, out of range). Loss and queue overflow happen later
            and are invisible to the sender, as on a real radio.
        """
        self.sent += 1
        self._sent[sender, kind] += 1
        dead = self.dead
        if dead and (sender in dead or receiver in dead):
            return self._refuse(sender, kind, "dead_node", receiver)
        if self._dark and self.is_blacked_out(sender, receiver):
            return self._refuse(sender, kind, "blackout", receiver)
        if not self.link(sender, receiver):
            return self._refuse(sender, kind, "no_link", receiver)
        if self._range_check:
            geo = self._geometry
            if not geo and self.locate_all is not None:
                geo = self._geometry = self.locate_all()
            ax, ay, r = geo.get(sender) or self._locate(sender)
            bx, by, _ = geo.get(receiver) or self._locate(receiver)
            dx, dy = ax - bx, ay - by
            if dx * dx + dy * dy >= r * r:
                return self._refuse(sender, kind, "out_of_range", receiver)
        tick = self.tick
        queues = self._queues
        if self._plain and sender not in queues:
            due = tick + self._fixed_latency
            self._due[due].append(Message(sender, receiver, kind, payload, size, tick, due))
            return True
        self._enqueue(Message(sender, receiver, kind, payload, size, tick), tick)
        return True

    def _enqueue(self, msg: Message, tick: int) -> None:
        """Transmit at once if nothing waits and nothing limits; else join the FIFO queue."""
        queues = self._queues
        if self._direct and msg.sender not in queues:
            self._transmit(msg, tick)
        elif msg.sender in queues:
            queues[msg.sender].append(msg)
        else:
            queues[msg.sender] = deque((msg,))

    def send_many(self, sender: str, receivers: Iterable[str], kind: str | Sequence[str],
                  payloads: Sequence[Any] | None = None, size: int = 16) -> int:
        """Send a message from ``sender`` to each of ``receivers``, in order.

        Exactly a :meth:`send` per receiver (the same checks, counters, message order and
        random draws), in one call: the per-call work (counters, the positions, the
        due-tick bucket) is done once, the per-message checks (dead ends, blackout, link,
        range) still for every message.

        Parameters
        ----------
        sender : str
            Node id.
        receivers : iterable of str
            One message per entry (repeats send repeated messages).
        kind : str or sequence of str
            Message type of every message, or one type per receiver.
        payloads : sequence, optional
            One payload per receiver (None: no payload).
        size : int, optional
            Bytes of each message.

        Returns
        -------
        int
            How many of the messages were accepted.

        Raises
        ------
        ValueError
            If ``payloads``, or ``kind`` as a sequence, has a length other than that of
            ``receivers``.

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> net = Network(NetworkConfig(), np.random.default_rng(0),
        ...               position=lambda n: (0.0, 0.0), radio_range=lambda n: 1.5)
        >>> net.deliver(1); net.send_many("u0", ["r0", "r1"], "drive", [(1, 0), (0, 1)])
        2
        >>> net.end_tick(1); net.deliver(2); [m.payload for m in net.inbox("r1")]
        [(0, 1)]
        >>> net.send_many("u0", ["r0", "r1"], ["stop", "go"]); net.end_tick(2)
        2
        >>> net.deliver(3); [m.kind for m in net.inbox("r1")]
        ['go']
        """
        receivers = receivers if isinstance(receivers, list) else list(receivers)
        n = len(receivers)
        if payloads is None:
            payloads = repeat(None, n)
        elif len(payloads) != n:
            raise ValueError(f"{len(payloads)} payloads for {n} receivers")
        one_kind = isinstance(kind, str)
        if not one_kind and len(kind) != n:
            raise ValueError(f"{len(kind)} kinds for {n} receivers")
        if not n:
            return 0
        self.sent += n
        if one_kind:
            self._sent[sender, kind] += n
            kinds = repeat(kind, n)
        else:
            kinds = kind
            if kind.count(kind[0]) == n:  # one kind after all
                self._sent[sender, kind[0]] += n
            else:
                sent = self._sent
                for k in dict.fromkeys(kind):  # keys in first-use order, as send's
                    sent[sender, k] += kind.count(k)
        dead, dark, link, range_check = self.dead, self._dark, self.link, self._range_check
        geo = self._geometry
        sender_geo = None
        if range_check and self.locate_all is not None:
            if not geo:  # every node at once; any other is looked up when needed
                geo = self._geometry = self.locate_all()
        elif range_check and self.locate_many is not None:
            missing = [node for node in (sender, *receivers) if node not in geo] if geo \
                else [sender, *receivers]
            if missing:
                geo.update(self.locate_many(missing))
        tick = self.tick
        queues = self._queues
        plain = self._plain and sender not in queues
        due = tick + self._fixed_latency
        bucket = None
        accepted = 0
        linked = self.link_all is not None and self.link_all(sender, receivers)
        if plain and not dead and not dark and (not range_check or sender in geo):
            # the common case in a short loop: no dead node, no blackout, positions known
            if range_check:
                ax, ay, r = geo[sender]
                r2 = r * r
            out, where, message = [], geo.get, Message
            for receiver, kind, payload in zip(receivers, kinds, payloads, strict=True):
                if not linked and not link(sender, receiver):
                    self._refuse(sender, kind, "no_link", receiver)
                    continue
                if range_check:
                    bx, by, _ = where(receiver) or self._locate(receiver)
                    dx, dy = ax - bx, ay - by
                    if dx * dx + dy * dy >= r2:
                        self._refuse(sender, kind, "out_of_range", receiver)
                        continue
                out.append(message(sender, receiver, kind, payload, size, tick, due))
            if out:
                self._due[due].extend(out)
            return len(out)
        for receiver, kind, payload in zip(receivers, kinds, payloads, strict=True):
            if dead and (sender in dead or receiver in dead):
                self._refuse(sender, kind, "dead_node", receiver)
                continue
            if dark and self.is_blacked_out(sender, receiver):
                self._refuse(sender, kind, "blackout", receiver)
                continue
            if not linked and not link(sender, receiver):
                self._refuse(sender, kind, "no_link", receiver)
                continue
            if range_check:
                if sender_geo is None:
                    sender_geo = geo.get(sender) or self._locate(sender)
                    ax, ay, r = sender_geo
                    r2 = r * r
                bx, by, _ = geo.get(receiver) or self._locate(receiver)
                dx, dy = ax - bx, ay - by
                if dx * dx + dy * dy >= r2:
                    self._refuse(sender, kind, "out_of_range", receiver)
                    continue
            accepted += 1
            if plain:
                if bucket is None:
                    bucket = self._due[due]
                bucket.append(Message(sender, receiver, kind, payload, size, tick, due))
                continue
            self._enqueue(Message(sender, receiver, kind, payload, size, tick), tick)
        return accepted

    def _locate(self, node: str) -> tuple[float, float, float]:
        # Read once per node per tick (the cache is cleared in deliver and end_tick): bodies
        # move only in step 2, and ARGoS's radio medium also uses the positions after physics.
        x, y = self.position(node)
        geo = self._geometry[node] = (x, y, self.radio_range(node))
        return geo

    def _refuse(self, sender: str, kind: str, cause: str, receiver: str) -> bool:
        self.dropped[cause] += 1
        self._dropped[sender, kind, cause] += 1
        if self.tap is not None:
            self.tap(sender, receiver, kind, cause)
        return False

    def _drop(self, msg: Message, cause: str) -> None:
        self._refuse(msg.sender, msg.kind, cause, msg.receiver)

    # ------------------------------------------------------------------ transmission
    def end_tick(self, tick: int) -> None:
        """After the controllers: every node transmits what its capacity allows.

        Then each send queue is cut to ``queue_limit`` (the newest messages are dropped
        as ``queue_overflow``). With unlimited capacity nothing is ever queued and this
        only records the tick.

        Parameters
        ----------
        tick : int
            The tick whose controllers just ran; transmitted messages fall due at
            ``tick + latency``.
        """
        self.tick = tick
        if self._geometry:
            self._geometry = {}
        if not self._queues:
            return
        limit = self._config.queue_limit
        uavs_first = self._config.queue_order == "uavs_first"
        for node in list(self._queues):
            queue = self._queues[node]
            if uavs_first:
                queue = self._queues[node] = _uavs_first(queue)
            self._drain(node, queue, tick)
            for _ in range(len(queue) - limit):
                self._drop(queue.pop(), "queue_overflow")  # drop-tail: the newest go
            if len(queue) > self._queue_peak[node]:
                self._queue_peak[node] = len(queue)
            if not queue:
                del self._queues[node]

    def _drain(self, node: str, queue: deque[Message], tick: int) -> None:
        """Transmit from the head of ``node``'s queue within its capacities.

        Bytes follow deficit round robin: a backlogged node earns ``capacity_bytes`` of
        credit per tick and keeps unspent credit only while its head message is too big
        for it, so an oversized message goes after ceil(size / capacity) ticks instead of
        blocking forever. A message whose link is saturated keeps its place and the node
        moves on to the next one.
        """
        c = self._config
        cap_msgs, cap_bytes, cap_link = c.capacity_msgs, c.capacity_bytes, c.link_capacity_msgs
        credit = self._credit.pop(node, 0) + (cap_bytes or 0)
        per_link: dict[str, int] = defaultdict(int)
        skipped: list[Message] = []
        sent = 0
        blocked_on_bytes = False
        dark = self._dark
        while queue and (cap_msgs is None or sent < cap_msgs):
            msg = queue[0]
            if dark and self.is_blacked_out(msg.sender, msg.receiver):
                self._drop(queue.popleft(), "blackout")
                continue
            if cap_link is not None and per_link[msg.receiver] >= cap_link:
                skipped.append(queue.popleft())
                continue
            if cap_bytes is not None:
                if msg.size > credit:
                    blocked_on_bytes = True
                    break
                credit -= msg.size
            queue.popleft()
            sent += 1
            per_link[msg.receiver] += 1
            self._transmit(msg, tick)
        queue.extendleft(reversed(skipped))
        if blocked_on_bytes:
            self._credit[node] = credit

    def _transmit(self, msg: Message, tick: int) -> None:
        if self._lossy and self._lost(msg):
            self._drop(msg, "loss")
            return
        msg.due = due = tick + (self._fixed_latency or self._draw_latency())
        self._due[due].append(msg)

    def _uniform(self) -> float:
        if not self._uniforms:
            self._uniforms = self.rng.random(_RNG_BLOCK).tolist()[::-1]
        return self._uniforms.pop()

    def _lost(self, msg: Message) -> bool:
        c = self._config
        if not self._ge:
            return self._uniform() < c.loss
        # Gilbert-Elliott: the link's current state decides this message, then it moves.
        key = (msg.sender, msg.receiver)
        bad = self._ge_bad.get(key, False)
        lost = self._uniform() < (c.ge_loss_bad if bad else c.ge_loss_good)
        if self._uniform() < (c.ge_p_bad_good if bad else c.ge_p_good_bad):
            self._ge_bad[key] = not bad
        return lost

    def _draw_latency(self) -> int:
        c = self._config
        u = self._uniform()
        if c.latency_kind == "uniform":
            return c.latency + int(u * (c.latency_max - c.latency + 1))
        return c.latency + math.ceil(-c.latency_mean * math.log1p(-u))  # Exp(mean) by inversion

    # ---------------------------------------------------------------------- delivery
    def deliver(self, tick: int) -> None:
        """Step 4 of a tick: replace every inbox with the messages due at ``tick``.

        The engine calls this for every tick in order; a tick that is skipped leaves its
        messages in flight.

        Parameters
        ----------
        tick : int
            The tick starting its step 4. Messages to a dead or blacked-out receiver are
            dropped instead of delivered.
        """
        self.tick = tick
        if self._geometry:
            self._geometry = {}
        bucket = self._due.pop(tick, None) if self._due else None
        if not bucket:
            if self._inbox:
                self._inbox = {}
            return
        inbox: dict[str, list[Message]] = {}
        self._inbox = inbox
        if self.dead or self._dark:
            bucket = self._screen(bucket)
        get = inbox.get
        for msg in bucket:
            box = get(msg.receiver)
            if box is None:
                inbox[msg.receiver] = [msg]
            else:
                box.append(msg)
        self._uncounted.append(bucket)
        self._uncounted_n += len(bucket)
        if self._uncounted_n >= COUNT_BATCH:
            self._count_delivered()
        if self.tap is not None:
            for msg in bucket:
                self.tap(msg.sender, msg.receiver, msg.kind, "delivered")

    def _count_delivered(self) -> None:
        """Add the delivered buckets not yet counted to the delivery counters.

        Counted in C per distinct (sender, kind, send tick, due tick): far fewer groups
        than messages when a hub talks to many children, and one pass for many ticks.
        Every reader of those counters calls this first.
        """
        if not self._uncounted:
            return
        buckets, self._uncounted, self._uncounted_n = self._uncounted, [], 0
        hist, stats = self._latency_hist, self._delivered
        n = lat_sum = 0
        groups = Counter(map(_SENDER_KIND_SENT_DUE, chain.from_iterable(buckets)))
        for (sender, kind, sent, due), count in groups.items():
            latency = due - sent
            hist[latency] += count
            st = stats.get((sender, kind))
            if st is None:
                st = stats[sender, kind] = [0, 0]
            st[0] += count
            st[1] += latency * count
            n += count
            lat_sum += latency * count
        self._received.update(map(_RECEIVER, chain.from_iterable(buckets)))
        self._delivered_total += n
        self._latency_total += lat_sum

    @property
    def delivered(self) -> int:
        """Messages delivered so far."""
        self._count_delivered()
        return self._delivered_total

    @property
    def latency_sum(self) -> int:
        """Sum of the latencies (ticks) of the messages delivered so far."""
        self._count_delivered()
        return self._latency_total

    def _screen(self, bucket: list[Message]) -> list[Message]:
        """The messages of ``bucket`` whose receiver can take them; drop the others."""
        dead, dark = self.dead, self._dark
        kept = []
        for msg in bucket:
            if msg.receiver in dead:
                self._drop(msg, "dead_node")
            elif dark and self.is_blacked_out(msg.sender, msg.receiver):
                self._drop(msg, "blackout")
            else:
                kept.append(msg)
        return kept

    def inbox(self, node: str) -> list[Message]:
        """Messages delivered to ``node`` in this tick, in transmission order.

        Parameters
        ----------
        node : str
            The receiver's id.

        Returns
        -------
        list of Message
            Empty if nothing arrived; valid until the next :meth:`deliver`.
        """
        return self._inbox.get(node, [])

    def inboxes(self) -> dict[str, list[Message]]:
        """Every non-empty inbox of this tick: receiver -> messages, receivers in the order
        their first message was delivered. Read it, do not change it.

        Returns
        -------
        dict of str to list of Message
            The network's own table, replaced at the next :meth:`deliver`.

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> net = Network(NetworkConfig(), np.random.default_rng(0),
        ...               position=lambda n: (0.0, 0.0), radio_range=lambda n: 1.5)
        >>> net.deliver(1); net.send_many("u0", ["r1", "r0"], "drive"); net.end_tick(1)
        2
        >>> net.deliver(2); list(net.inboxes())
        ['r1', 'r0']
        """
        return self._inbox

    # ---------------------------------------------------------------- faults
    def kill(self, node: str) -> None:
        """A failed node: it sends and receives nothing from now on.

        Its send queue is dropped (``dead_node``); messages in flight to it are dropped
        when they fall due.

        Parameters
        ----------
        node : str
            The failed node's id. Killing a node twice is harmless.

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> where = {"u0": (0.0, 0.0), "r0": (1.0, 0.0), "r1": (2.0, 0.0)}
        >>> net = Network(NetworkConfig(), np.random.default_rng(0),
        ...               position=where.get, radio_range=lambda n: 1.5)
        >>> net.kill("r0"); net.send("u0", "r0", "drive"), net.dropped["dead_node"]
        (False, 1)
        >>> net.check_accounting()  # sent = delivered + dropped + in flight
        """
        self.dead.add(node)
        for msg in self._queues.pop(node, ()):
            self._drop(msg, "dead_node")
        self._credit.pop(node, None)

    def start_blackout(self, node: str | None = None, link: Iterable[str] | None = None) -> None:
        """Silence a node (all its traffic) or an undirected link until :meth:`end_blackout`.

        Overlapping blackouts of the same node or link nest: it stays dark until the
        last one ends.

        Parameters
        ----------
        node : str, optional
            A node whose every message, sent or received, is dropped (``blackout``).
        link : pair of str, optional
            Two node ids whose traffic in both directions is dropped. Give ``node``,
            ``link`` or both.

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> net = Network(NetworkConfig(), np.random.default_rng(0),
        ...               position=lambda n: (0.0, 0.0), radio_range=lambda n: 1.5)
        >>> net.start_blackout(link=("u0", "r0"))
        >>> net.send("r0", "u0", "ping"), net.dropped["blackout"]
        (False, 1)
        >>> net.end_blackout(link=("r0", "u0")); net.send("r0", "u0", "ping")
        True
        """
        if node is not None:
            self._dark_nodes[node] = self._dark_nodes.get(node, 0) + 1
        if link is not None:
            key = _link_key(*link)
            self._dark_links[key] = self._dark_links.get(key, 0) + 1
        self._dark = bool(self._dark_nodes or self._dark_links)

    def end_blackout(self, node: str | None = None, link: Iterable[str] | None = None) -> None:
        """End one blackout started with the same arguments.

        Parameters
        ----------
        node : str, optional
            As for :meth:`start_blackout`.
        link : pair of str, optional
            As for :meth:`start_blackout`, in either order. A node or link that is not
            dark is ignored.
        """
        for table, key in ((self._dark_nodes, node),
                           (self._dark_links, None if link is None else _link_key(*link))):
            if key is None or key not in table:
                continue
            table[key] -= 1
            if not table[key]:
                del table[key]
        self._dark = bool(self._dark_nodes or self._dark_links)

    def is_blacked_out(self, sender: str, receiver: str) -> bool:
        """Whether traffic from ``sender`` to ``receiver`` is silenced now.

        Parameters
        ----------
        sender, receiver : str
            Node ids.

        Returns
        -------
        bool
            True if either node or the link between them is in a blackout.
        """
        dark = self._dark_nodes
        return (sender in dark or receiver in dark
                or _link_key(sender, receiver) in self._dark_links)

    # ---------------------------------------------------------------------- counters
    @property
    def queued(self) -> int:
        """Messages waiting in send queues."""
        return sum(len(q) for q in self._queues.values())

    def queue_lengths(self) -> dict[str, int]:
        """Messages waiting in each non-empty send queue, by node.

        Returns
        -------
        dict of str to int
            Node id -> queue length (nodes with an empty queue are absent).
        """
        return {node: len(q) for node, q in self._queues.items()}

    def backlog(self, node: str) -> int:
        """Messages waiting in ``node``'s own send queue (a node knows its queue).

        Parameters
        ----------
        node : str
            A node id.

        Returns
        -------
        int
            0 unless a capacity held some of its messages back at the last
            :meth:`end_tick`.

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> net = Network(NetworkConfig(capacity_msgs=1), np.random.default_rng(0),
        ...               position=lambda n: (0.0, 0.0), radio_range=lambda n: 1.5)
        >>> net.deliver(1); net.send_many("u0", ["r0", "r1", "r2"], "recruit"); net.end_tick(1)
        3
        >>> net.backlog("u0"), net.backlog("r0")
        (2, 0)
        """
        queue = self._queues.get(node)
        return len(queue) if queue else 0

    @property
    def in_flight(self) -> int:
        """Messages accepted but not yet delivered or dropped (queued ones included)."""
        return self.queued + sum(len(b) for b in self._due.values())

    @property
    def sent_by_kind(self) -> dict[str, int]:
        """Messages sent, by kind (0 for a kind never sent)."""
        out: dict[str, int] = defaultdict(int)
        for (_, kind), n in self._sent.items():
            out[kind] += n
        return out

    def latency_percentile(self, q: float) -> int:
        """Nearest-rank ``q``-th percentile (0 < q <= 100) of delivered latencies (ticks).

        0 when nothing has been delivered.

        Parameters
        ----------
        q : float
            The percentile, in percent (``95`` for the 95th).

        Returns
        -------
        int
            The smallest latency (ticks, queueing included) that at least ``q`` percent
            of the delivered messages did not exceed.
        """
        self._count_delivered()
        total = sum(self._latency_hist.values())
        if not total:
            return 0
        rank = max(math.ceil(q / 100 * total), 1)
        seen = 0
        for latency in sorted(self._latency_hist):
            seen += self._latency_hist[latency]
            if seen >= rank:
                return latency
        return max(self._latency_hist)  # pragma: no cover - rounding guard

    def counters(self) -> dict[str, int | float]:
        """Flat counters for the trial summary (numbers only, stable keys).

        Returns
        -------
        dict
            ``msgs_sent``, ``msgs_delivered``, ``msgs_in_flight`` (queued included),
            ``msgs_queued``, ``msgs_dropped`` and ``msgs_dropped_<cause>`` for every cause
            in :data:`DROP_CAUSES`, then ``latency_mean``, ``latency_p95``,
            ``latency_max`` (ticks from send to delivery, queueing included) and
            ``queue_peak`` (longest send queue carried over a tick by any node).

        Examples
        --------
        >>> import numpy as np
        >>> from commsim.config.scenario import NetworkConfig
        >>> where = {"u0": (0.0, 0.0), "r0": (1.0, 0.0), "r1": (2.0, 0.0)}
        >>> net = Network(NetworkConfig(), np.random.default_rng(0),
        ...               position=where.get, radio_range=lambda n: 1.5)
        >>> net.deliver(1); net.send("u0", "r0", "drive"), net.send("u0", "r1", "drive")
        (True, False)
        >>> net.end_tick(1); net.deliver(2); c = net.counters()
        >>> c["msgs_sent"], c["msgs_delivered"], c["msgs_dropped_out_of_range"], c["latency_mean"]
        (2, 1, 1, 1.0)
        """
        self._count_delivered()
        out: dict[str, int | float] = {
            "msgs_sent": self.sent, "msgs_delivered": self.delivered,
            "msgs_in_flight": self.in_flight, "msgs_queued": self.queued,
            "msgs_dropped": sum(self.dropped.values())}
        out.update({f"msgs_dropped_{k}": v for k, v in self.dropped.items()})
        out["latency_mean"] = self.latency_sum / self.delivered if self.delivered else 0.0
        out["latency_p95"] = float(self.latency_percentile(95))
        out["latency_max"] = max(self._latency_hist, default=0)
        out["queue_peak"] = max(self._queue_peak.values(), default=0)
        return out

    def _in_flight_by_key(self) -> dict[tuple[str, str], int]:
        out: dict[tuple[str, str], int] = defaultdict(int)
        for msgs in (*self._queues.values(), *self._due.values()):
            for m in msgs:
                out[m.sender, m.kind] += 1
        return out

    def counters_detail(self) -> dict[str, Any]:
        """Per-node and per-kind breakdowns (JSON-serialisable).

        Returns
        -------
        dict
            ``nodes``: node -> ``sent``, ``delivered`` (of what it sent), ``received``,
            ``dropped`` (cause -> n), ``in_flight``, ``queued``, ``queue_peak``.
            ``kinds``: kind -> ``sent``, ``delivered``, ``dropped``, ``in_flight``,
            ``latency_mean``. ``latency_histogram``: latency (ticks, as a string) -> n.
        """
        self._count_delivered()
        nodes: dict[str, dict[str, Any]] = {}
        kinds: dict[str, dict[str, Any]] = {}

        def row(table, key, **extra):
            if key not in table:
                table[key] = {"sent": 0, "delivered": 0, "dropped": dict.fromkeys(DROP_CAUSES, 0),
                              "in_flight": 0, **extra}
            return table[key]

        lat_by_kind: dict[str, int] = defaultdict(int)
        for (sender, kind), n in self._sent.items():
            row(nodes, sender, received=0, queued=0, queue_peak=0)["sent"] += n
            row(kinds, kind, latency_mean=0.0)["sent"] += n
        for (sender, kind), (n, lat) in self._delivered.items():
            nodes[sender]["delivered"] += n
            kinds[kind]["delivered"] += n
            lat_by_kind[kind] += lat
        for (sender, kind, cause), n in self._dropped.items():
            nodes[sender]["dropped"][cause] += n
            kinds[kind]["dropped"][cause] += n
        for (sender, kind), n in self._in_flight_by_key().items():
            nodes[sender]["in_flight"] += n
            kinds[kind]["in_flight"] += n
        for node, n in self._received.items():
            row(nodes, node, received=0, queued=0, queue_peak=0)["received"] = n
        for node, q in self._queues.items():
            nodes[node]["queued"] = len(q)
        for node, n in self._queue_peak.items():
            row(nodes, node, received=0, queued=0, queue_peak=0)["queue_peak"] = n
        for kind, k in kinds.items():
            k["latency_mean"] = lat_by_kind[kind] / k["delivered"] if k["delivered"] else 0.0
        hist = {str(lat): n for lat, n in sorted(self._latency_hist.items())}
        return {"nodes": nodes, "kinds": kinds, "latency_histogram": hist}

    def check_accounting(self, detail: bool = True) -> None:
        """Check that sent = delivered + dropped + in flight, in total, per node and per kind.

        Parameters
        ----------
        detail : bool, optional
            Also check every node and kind (O(messages in flight + keys)); the total
            alone costs O(queues + due ticks).

        Raises
        ------
        AccountingError
            Naming the first scope that does not balance.
        """
        total = self.delivered + sum(self.dropped.values()) + self.in_flight
        if self.sent != total:
            raise AccountingError(f"total: sent {self.sent} != delivered + dropped + "
                                  f"in flight {total} at tick {self.tick}")
        if not detail:
            return
        breakdown = self.counters_detail()
        for scope in ("nodes", "kinds"):
            for key, r in breakdown[scope].items():
                rest = r["delivered"] + sum(r["dropped"].values()) + r["in_flight"]
                if r["sent"] != rest:
                    raise AccountingError(f"{scope} {key}: sent {r['sent']} != delivered + "
                                          f"dropped + in flight {rest} at tick {self.tick}")
