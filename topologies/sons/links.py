"""Who may talk to whom in a SoNS, and the tree the nodes agree on (reference 6).

The topology the network consults (:meth:`LinksMixin.has_link`) is: tree edges, camera
links between a UAV and each robot it sees, and UAV-UAV links through a robot both see.
The confirmed tree (both ends agree) is what :meth:`LinksMixin.graph` draws and what
:meth:`LinksMixin.main_brain` measures.
"""

from __future__ import annotations

import networkx as nx

from commsim.engine.topology import Lookup, lookup

from ..gene import UAV
from ..hierarchy import check_caterpillar, check_tree

__all__ = ["LinksMixin"]


class LinksMixin:
    """Links, the confirmed tree and its brains (a part of :class:`~.protocol.SoNS`)."""

    def has_link(self, a: str, b: str) -> bool:
        """Whether the topology lets ``a`` send to ``b`` now.

        The link predicate the network uses (``network.link``). Two UAVs are linked by a tree
        edge either of them holds, or while they see a common robot; a UAV and a robot while
        the UAV sees the robot or either holds the other as parent or child. Robots are never
        linked to robots, and a failed node has no links.

        Parameters
        ----------
        a, b : str
            Node ids (``u<k>`` UAVs, ``r<k>`` robots) of the sender and the receiver.

        Returns
        -------
        bool
        """
        if a in self.dead or b in self.dead:
            return False
        if a[0] == "u" and b[0] == "u":
            return self._tree_edge(a, b) or self._share_robot(a, b)
        if a[0] == "u":
            a, b = b, a
        if b[0] != "u":
            return False
        return a in self.seen[b] or self.robot[a].parent == b or a in self.uav[b].children

    def links_all(self, a: str, receivers: list[str]) -> bool:
        """Whether :meth:`has_link` holds from ``a`` to every one of ``receivers``, by
        the quick test of a UAV talking to its children and the robots it sees.

        The network asks this once per :meth:`~commsim.network.Network.send_many` instead
        of :meth:`has_link` per message. False is cautious: it means "ask per message"
        (a robot sending, or a receiver that is neither a child nor a robot in view).

        Parameters
        ----------
        a : str
            The sender's id.
        receivers : list of str
            The receivers' ids.

        Returns
        -------
        bool
            True only if every receiver is linked to ``a``.
        """
        if a[0] != "u":
            return False
        dead = self.dead
        if dead and (a in dead or any(map(dead.__contains__, receivers))):
            return False
        kids = self.uav[a].children
        if all(map(kids.__contains__, receivers)):
            return True
        seen = self.seen[a]
        return all(r in kids or (r[0] == "r" and r in seen) for r in receivers)

    def _tree_edge(self, a: str, b: str) -> bool:
        ua, ub = self.uav[a], self.uav[b]
        return ua.parent == b or ub.parent == a or b in ua.children or a in ub.children

    def _share_robot(self, a: str, b: str) -> bool:
        sa, sb = self.seen[a], self.seen[b]
        if len(sa) > len(sb):
            sa, sb = sb, sa
        return any(r in sb for r in sa)

    def graph(self, positions: Lookup = None, failed: Lookup = None) -> nx.Graph:
        """The confirmed tree (both ends agree) as a networkx graph.

        Nodes carry ``role`` (brain for a root UAV, inner for other UAVs, robot), ``pos``
        (when ``positions`` is given) and ``failed`` (failed UAVs are known here; failed
        robots come from ``failed``); UAV-robot edges have kind ``tree``, UAV-UAV edges
        kind ``uav``.

        Parameters
        ----------
        positions : callable or mapping, optional
            Node id -> (x, y) in metres.
        failed : callable or mapping, optional
            Node id -> bool, for robot failures.

        Returns
        -------
        networkx.Graph
            Every UAV and robot; an edge only where the parent lists the child and the child
            names that parent, and neither has failed.
        """
        positions, failed = lookup(positions), lookup(failed)
        g = nx.Graph()
        for u, st in self.uav.items():
            g.add_node(u, role="brain" if st.parent is None and u not in self.dead else "inner",
                       failed=u in self.dead)
        for r in self.robot:
            g.add_node(r, role="robot", failed=bool(failed(r)) if failed else False)
        for u, st in self.uav.items():
            if u in self.dead:
                continue
            for c, ch in st.children.items():
                if c in self.dead:
                    continue
                node = self.uav.get(c) or self.robot[c]
                if node.parent == u:
                    g.add_edge(u, c, kind="uav" if ch.kind == UAV else "tree")
        if positions is not None:
            nx.set_node_attributes(g, {n: p for n in g if (p := positions(n)) is not None},
                                   "pos")
        return g

    def _live_tree(self) -> nx.Graph:
        """The confirmed tree without failed nodes."""
        g = self.graph()
        g.remove_nodes_from(self.dead)
        return g

    def check_invariants(self) -> None:
        """Raise unless the live tree is a forest of the gene's shape with robot leaves:
        caterpillars for a caterpillar gene, else trees of the gene's branching."""
        if self.gene.is_caterpillar():
            check_caterpillar(self._live_tree())
        else:
            check_tree(self._live_tree(), self.gene.branching())

    def brains(self) -> list[str]:
        """Live root UAVs, in creation order.

        Returns
        -------
        list of str
            UAV ids without a parent that have not failed: one per tree of the swarm.
        """
        return [u for u, st in self.uav.items() if st.parent is None and u not in self.dead]

    def members(self, root: str) -> set[str]:
        """Nodes of the confirmed tree containing ``root``.

        Parameters
        ----------
        root : str
            A node id, usually a brain's.

        Returns
        -------
        set of str
            Its component in :meth:`graph` without failed nodes (itself included); empty when
            ``root`` has failed or is unknown.
        """
        g = self._live_tree()
        return nx.node_connected_component(g, root) if root in g else set()

    def main_brain(self) -> str | None:
        """The brain of the largest tree (ties: creation order), or None.

        Returns
        -------
        str or None
            The UAV id of that brain; ``None`` when every UAV has failed or has a parent.
        """
        brains = self.brains()
        if len(brains) <= 1:
            return brains[0] if brains else None
        sizes = {b: self._tree_size(b) for b in brains}
        return max(brains, key=lambda b: (sizes[b], -self.rank[b]))

    def _tree_size(self, root: str) -> int:
        """Nodes of the confirmed live tree below ``root`` (itself included): its
        component in :meth:`graph` without the failed nodes, counted without building it
        (main_brain runs every tick)."""
        dead, uav, robot = self.dead, self.uav, self.robot
        size, stack = 1, [root]
        while stack:
            u = stack.pop()
            for c, ch in uav[u].children.items():
                if c in dead:
                    continue
                if ch.kind == UAV:
                    if uav[c].parent == u:
                        size += 1
                        stack.append(c)
                elif robot[c].parent == u:
                    size += 1
        return size

    def fail(self, node: str) -> None:
        """A failed node: it runs no protocol and has no links.

        A failure is permanent; a failed UAV also forgets the robots it saw.

        Parameters
        ----------
        node : str
            Node id of the failed UAV or robot.
        """
        self.dead.add(node)
        if node in self.uav:
            self.seen[node] = {}
