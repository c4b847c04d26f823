"""The Topology protocol: who may talk to whom, as the engine and the drawings see it.

Every topology (the star, the SoNS caterpillar tree, the beacon visibility links)
answers three questions:

* ``has_link(a, b)``: may ``a`` send to ``b`` now? The network asks this for every
  message (:attr:`commsim.network.network.Network.link`);
* ``fail(node)``: the node has failed; it has no links from now on;
* ``graph(positions, failed)``: the communication graph now, as networkx.

A topology may also offer ``links_all(a, receivers)``: True only if ``has_link(a, r)``
holds for every receiver (False means "ask per message"). The network then asks it once
per :meth:`~commsim.network.network.Network.send_many` instead of ``has_link`` per
message; the star and the SoNS do (a hub or a UAV talking to its children).

Node ids are ``r<k>`` for ground robot k and ``u<k>`` for UAV k. In the graph, nodes
carry ``role`` (brain, inner, hub, beacon, robot), ``failed`` and, when positions are
given, ``pos`` (x, y); edges carry ``kind`` (star, tree, uav, beacon).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["Lookup", "Topology", "lookup"]

Lookup = Callable[[str], object] | Mapping[str, object] | None
"""A per-node value: a function of the node id, a mapping, or nothing."""


@runtime_checkable
class Topology(Protocol):
    """What every topology provides (see the module docstring)."""

    def has_link(self, a: str, b: str) -> bool:
        """Whether a message from ``a`` to ``b`` has a link to travel on now.

        Parameters
        ----------
        a, b : str
            Sender and receiver ids.

        Returns
        -------
        bool
            False drops the message as ``no_link``.
        """

    def fail(self, node: str) -> None:
        """Node ``node`` has failed: it has no links from now on.

        Parameters
        ----------
        node : str
            The failed node's id.
        """

    def graph(self, positions: Lookup = None, failed: Lookup = None) -> nx.Graph:
        """The communication graph now.

        Parameters
        ----------
        positions : callable or mapping, optional
            Node id -> (x, y); sets each node's ``pos``.
        failed : callable or mapping, optional
            Node id -> bool, for nodes whose failure the topology does not track itself
            (a failed ground robot keeps its links until its parent gives up on it).

        Returns
        -------
        networkx.Graph
            Nodes with ``role``, ``failed`` (and ``pos``); edges with ``kind``.
        """


def lookup(values: Lookup) -> Callable[[str], object] | None:
    """A :data:`Lookup` as a function of the node id (None stays None; a mapping gives
    None for a node it lacks).

    Parameters
    ----------
    values : callable, mapping or None
        Node id -> value.

    Returns
    -------
    callable or None
        ``values`` itself if callable or None, else the mapping's ``get``.

    Examples
    --------
    >>> lookup({"r0": (1.0, 2.0)})("r0"), lookup({"r0": (1.0, 2.0)})("u0")
    ((1.0, 2.0), None)
    >>> lookup(None) is None
    True
    """
    if values is None or callable(values):
        return values
    return values.get
