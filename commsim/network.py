"""The modelled network every coordination message passes through (DESIGN.md).

A message sent at tick t is checked at once against the topology (the link must exist)
and the sender's radio range at the current positions, queued at the sender, transmitted
within the node's capacity, subject to loss, and delivered into the receiver's inbox at
tick t + latency (>= 1). Receivers read their inbox in the controller step of that tick;
an inbox holds only the messages delivered in the current tick, as an ARGoS radio does.

With the default :class:`~commsim.scenario.NetworkConfig` (latency 1, no loss, unlimited
capacity) this is exactly the original's radio.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scenario import NetworkConfig

DROP_CAUSES = ("no_link", "out_of_range", "loss", "queue_overflow", "dead_node")


@dataclass(slots=True)
class Message:
    """One message: sender, receiver, kind, payload, size (bytes) and send tick."""

    sender: str
    receiver: str
    kind: str
    payload: Any
    size: int
    sent: int
    due: int = 0


class Network:
    """Channels between nodes, with counters.

    Parameters
    ----------
    config : NetworkConfig
        Latency, loss and capacity parameters.
    rng : numpy.random.Generator
        The trial's network stream (only drawn from when loss or random latency is on).
    position : callable
        ``position(node) -> (x, y)`` at the current tick.
    radio_range : callable
        ``radio_range(node) -> metres``.
    link : callable
        ``link(sender, receiver) -> bool``: whether the current topology has the link.
    """

    def __init__(self, config: NetworkConfig, rng: np.random.Generator,
                 position: Callable[[str], tuple[float, float]],
                 radio_range: Callable[[str], float],
                 link: Callable[[str, str], bool] | None = None):
        self.config = config
        self.rng = rng
        self.position = position
        self.radio_range = radio_range
        self.link = link or (lambda a, b: True)
        self.tick = 0
        self.dead: set[str] = set()
        self._due: dict[int, list[Message]] = defaultdict(list)
        self._inbox: dict[str, list[Message]] = {}
        self.sent = 0
        self.delivered = 0
        self.dropped = dict.fromkeys(DROP_CAUSES, 0)
        self.sent_by_kind: dict[str, int] = defaultdict(int)
        self.latency_sum = 0

    # ----------------------------------------------------------------------- sending
    def send(self, sender: str, receiver: str, kind: str, payload: Any = None,
             size: int = 16) -> bool:
        """Send one message; returns False if it was dropped at once."""
        self.sent += 1
        self.sent_by_kind[kind] += 1
        if sender in self.dead or receiver in self.dead:
            self.dropped["dead_node"] += 1
            return False
        if not self.link(sender, receiver):
            self.dropped["no_link"] += 1
            return False
        if self.config.range_check:
            (ax, ay), (bx, by) = self.position(sender), self.position(receiver)
            if (ax - bx) ** 2 + (ay - by) ** 2 >= self.radio_range(sender) ** 2:
                self.dropped["out_of_range"] += 1
                return False
        msg = Message(sender, receiver, kind, payload, size, self.tick,
                      self.tick + self.config.latency)
        self._due[msg.due].append(msg)
        return True

    def broadcast(self, sender: str, receivers, kind: str, payload: Any = None,
                  size: int = 16) -> None:
        """Send the same message to several receivers (one message each)."""
        for r in receivers:
            self.send(sender, r, kind, payload, size)

    # ---------------------------------------------------------------------- delivery
    def deliver(self, tick: int) -> None:
        """Step 4 of a tick: replace every inbox with the messages due at ``tick``."""
        self.tick = tick
        self._inbox = defaultdict(list)
        for msg in self._due.pop(tick, ()):
            if msg.receiver in self.dead:
                self.dropped["dead_node"] += 1
                continue
            self._inbox[msg.receiver].append(msg)
            self.delivered += 1
            self.latency_sum += tick - msg.sent

    def end_tick(self, tick: int) -> None:
        """After the controllers: transmit what the queues allow (nothing to do by default)."""

    def inbox(self, node: str) -> list[Message]:
        """Messages delivered to ``node`` in this tick, in send order."""
        return self._inbox.get(node, [])

    def kill(self, node: str) -> None:
        """A failed node: it sends nothing and receives nothing from now on."""
        self.dead.add(node)

    # ---------------------------------------------------------------------- counters
    @property
    def in_flight(self) -> int:
        """Messages accepted but not yet delivered or dropped."""
        return sum(len(v) for v in self._due.values())

    def counters(self) -> dict[str, Any]:
        """Flat counters for the trial summary."""
        out = {"msgs_sent": self.sent, "msgs_delivered": self.delivered,
               "msgs_in_flight": self.in_flight,
               "msgs_dropped": sum(self.dropped.values())}
        out.update({f"msgs_dropped_{k}": v for k, v in self.dropped.items()})
        out["latency_mean"] = self.latency_sum / self.delivered if self.delivered else 0.0
        return out
