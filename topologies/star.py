"""Star topology: one hub linked to every child (centralized formation, predetermined)."""

from __future__ import annotations

import networkx as nx

from commsim.engine.topology import Lookup, lookup

__all__ = ["Star"]


class Star:
    """A hub and its children; links exist only between the hub and a live child
    (a :class:`~commsim.engine.topology.Topology`).

    Examples
    --------
    >>> s = Star("u0", ["r0", "r1"])
    >>> s.has_link("u0", "r1"), s.has_link("r0", "r1")
    (True, False)
    >>> sorted(s.graph().edges())
    [('u0', 'r0'), ('u0', 'r1')]
    """

    def __init__(self, hub: str, children: list[str]):
        self.hub = hub
        self.children = list(children)
        self.members = set(children)
        self.dead: set[str] = set()

    def has_link(self, a: str, b: str) -> bool:
        """Whether a message from ``a`` to ``b`` has a link to travel on.

        The link predicate the network uses (``network.link``): true only between the hub and
        one of its children, in either direction, while neither has failed.

        Parameters
        ----------
        a, b : str
            Node ids of the sender and the receiver.

        Returns
        -------
        bool
        """
        if a in self.dead or b in self.dead:
            return False
        return (a == self.hub and b in self.members) or (b == self.hub and a in self.members)

    def links_all(self, a: str, receivers: list[str]) -> bool:
        """Whether :meth:`has_link` holds from ``a`` to every one of ``receivers``: the
        live hub sending to live children (asked once per
        :meth:`~commsim.network.Network.send_many`; False means "ask per message").

        Parameters
        ----------
        a : str
            The sender's id.
        receivers : list of str
            The receivers' ids.

        Returns
        -------
        bool

        Examples
        --------
        >>> s = Star("u0", ["r0", "r1"])
        >>> s.links_all("u0", ["r0", "r1", "r0"]), s.links_all("u0", ["r0", "u1"])
        (True, False)
        >>> s.fail("r1"); s.links_all("u0", ["r0", "r1"])
        False
        """
        dead = self.dead
        if a != self.hub or (dead and (a in dead or any(map(dead.__contains__, receivers)))):
            return False
        return all(map(self.members.__contains__, receivers))

    def fail(self, node: str) -> None:
        """A failed node leaves the star.

        The hub's failure cuts every link; a child's cuts its own. A failure is permanent.

        Parameters
        ----------
        node : str
            Node id of the failed hub or child (other ids are recorded and change no link).

        Examples
        --------
        >>> s = Star("u0", ["r0", "r1"])
        >>> s.fail("r0"); s.has_link("u0", "r0"), s.has_link("u0", "r1")
        (False, True)
        """
        self.dead.add(node)

    def graph(self, positions: Lookup = None, failed: Lookup = None) -> nx.Graph:
        """The star as a networkx graph: roles hub and robot, edge kind ``star``.

        Parameters
        ----------
        positions : callable or mapping, optional
            Node id -> (x, y).
        failed : callable or mapping, optional
            Node id -> bool, for failures the star does not track (a failed robot stays
            a child).

        Returns
        -------
        networkx.Graph
        """
        pos, down = lookup(positions), lookup(failed)
        g = nx.Graph()
        alive = self.hub not in self.dead
        g.add_node(self.hub, role="hub", failed=not alive)
        for c in self.children:
            g.add_node(c, role="robot", failed=c in self.dead or bool(down and down(c)))
            if alive and c not in self.dead:
                g.add_edge(self.hub, c, kind="star")
        if pos is not None:
            nx.set_node_attributes(g, {n: tuple(p) for n in g if (p := pos(n)) is not None},
                                   "pos")
        return g
