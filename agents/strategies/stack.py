"""The stack ``D_i`` of a robot for distinguishable obstacles (Sec 3.2-3.3, Table 1).

``D_i`` lists the obstacles (colours) the robot knows of, in the order they were discovered, each
explored (``O^e`` in Table 1), assigned to some team before a split (Sec 3.3, last paragraph), or
still unexplored. Alongside it the robot keeps the tree of :mod:`route` nodes that says how to
reach each of them. Everything here is plain data; :meth:`Stack.encode` turns it into nested lists
of ints for a message, and :meth:`Stack.decode` validates such lists from another robot (a bad
message yields ``None``, never an exception).

Size: one node per obstacle per *lineage* (a scout only records obstacles new to it), and a
rendezvous prunes the merged tree back to the routes still needed (:meth:`Stack.prune`), so what a
robot shares grows with the number of obstacles, not with time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from circumnav.agents.strategies.route import ROOT, Node, NodeId, ancestors, nearest

# Ints per node on the wire: id (2), parent (2), offset, rank, colour, back, size.
_NODE_INTS = 9


@dataclass(frozen=True)
class Base:
    """What a stack held when a round began (:meth:`Stack.snapshot`): the common knowledge of
    the robots that left the root together, against which each of them reports what is new."""

    nodes: dict[NodeId, tuple[int, int]]  # id -> (back, size)
    order: int  # how many colours ``order`` had (it only grows)
    explored: frozenset[int]
    assigned: frozenset[int]


@dataclass
class Stack:
    """A robot's ``D_i``: discovery order, the explored and assigned sets, and the routes."""

    nodes: dict[NodeId, Node] = field(default_factory=dict)
    order: list[int] = field(default_factory=list)
    explored: set[int] = field(default_factory=set)
    assigned: set[int] = field(default_factory=set)

    @classmethod
    def rooted(cls, colour: int) -> Stack:
        """The stack of a robot at the start vertex of an obstacle of ``colour``."""
        s = cls()
        s.nodes[ROOT] = Node(ROOT, None, 0, 0, colour)
        s.order.append(colour)
        return s

    # ---- queries ---------------------------------------------------------------------------

    def knows(self, colour: int) -> bool:
        """Whether ``colour`` is already in the stack (only first occurrences are pushed)."""
        return colour in self._known()

    def _known(self) -> set[int]:
        return set(self.order)

    def unexplored(self) -> list[int]:
        """``D_i^ne``: colours neither explored nor assigned to a team, in stack order."""
        return [c for c in self.order if c not in self.explored and c not in self.assigned]

    def node_for(self, colour: int, at: NodeId) -> NodeId | None:
        """The node of ``colour`` nearest to node ``at`` (a colour may have several routes)."""
        return nearest(self.nodes, at, (n.id for n in self.nodes.values() if n.colour == colour))

    # ---- updates -----------------------------------------------------------------------------

    def push(self, node: Node) -> None:
        """Record a newly discovered obstacle and the route to it."""
        self.nodes[node.id] = node
        if node.colour not in self.order:
            self.order.append(node.colour)

    def mark_explored(self, node: NodeId, size: int) -> None:
        """The obstacle of ``node`` was circumnavigated: it has ``size`` vertices."""
        n = self.nodes[node]
        n.size = size
        self.explored.add(n.colour)
        self.assigned.discard(n.colour)

    def merge(self, other: Stack) -> None:
        """Union with what another robot knows (Sec 3.5): explored and assigned sets, routes.

        Our own record of a node wins over a conflicting one (the ids are unique, so a conflict is
        a corrupt message); an unknown ``back`` or ``size`` is filled in from the other side.
        """
        for nid, theirs in other.nodes.items():
            mine = self.nodes.get(nid)
            if mine is None:
                if theirs.parent is None and nid != ROOT:
                    continue
                self.nodes[nid] = Node(**vars(theirs))
                continue
            if (mine.parent, mine.offset, mine.rank, mine.colour) != (
                theirs.parent,
                theirs.offset,
                theirs.rank,
                theirs.colour,
            ):
                continue
            if mine.back < 0:
                mine.back = theirs.back
            if mine.size <= 0:
                mine.size = theirs.size
        for c in other.order:
            if c not in self.order:
                self.order.append(c)
        self.explored |= other.explored
        self.assigned |= other.assigned
        self.assigned -= self.explored
        self._drop_orphans()

    def prune(self, at: NodeId = ROOT) -> None:
        """Keep only the routes still needed: one per unexplored colour, with its ancestors.

        Used at a rendezvous, where merging the trees of several lineages may have given an
        obstacle several nodes; afterwards the stack is small again.
        """
        keep: set[NodeId] = {ROOT}
        keep.update(ancestors(self.nodes, at))
        for c in self.unexplored():
            nid = self.node_for(c, at)
            if nid is not None:
                keep.update(ancestors(self.nodes, nid))
        self.nodes = {k: v for k, v in self.nodes.items() if k in keep}

    def snapshot(self) -> Base:
        """The :class:`Base` of this stack now (a round begins)."""
        return Base(
            {nid: (n.back, n.size) for nid, n in self.nodes.items()},
            len(self.order),
            frozenset(self.explored),
            frozenset(self.assigned),
        )

    def since(self, base: Base) -> Stack:
        """What this stack knows beyond ``base``: the nodes added or filled in since, the
        colours discovered, explored and assigned since. A partial stack (its new nodes hang
        from nodes of ``base``): for a robot that holds ``base``, merging it is the same as
        merging this whole stack (:meth:`merge` only adds and fills in), and it is small."""
        out = Stack()
        known = base.nodes
        out.nodes = {nid: n for nid, n in self.nodes.items() if known.get(nid) != (n.back, n.size)}
        out.order = self.order[base.order :]
        out.explored = self.explored - base.explored
        out.assigned = self.assigned - base.assigned
        return out

    def _drop_orphans(self) -> None:
        # A node whose chain does not reach the root cannot be walked to; never keep one.
        good = _chained(self.nodes)
        if len(good) != len(self.nodes):
            self.nodes = {k: v for k, v in self.nodes.items() if k in good}

    # ---- wire form ---------------------------------------------------------------------------

    def encode(self) -> list[list[int]]:
        """Nested lists of ints: ``[nodes (9 ints each), order, explored, assigned]``."""
        flat: list[int] = []
        for n in self.nodes.values():
            par = n.parent if n.parent is not None else (-1, -1)
            flat += [n.id[0], n.id[1], par[0], par[1], n.offset, n.rank, n.colour, n.back, n.size]
        return [
            flat,
            list(self.order),
            sorted(self.explored),
            sorted(self.assigned),
        ]

    @classmethod
    def decode(cls, data: Any, *, partial: bool = False) -> Stack | None:
        """The stack encoded by :meth:`encode`, or ``None`` if ``data`` is not a valid one.

        ``partial``: a stack from :meth:`since`, whose nodes may hang from nodes the receiver
        holds (no root needed; :meth:`merge` drops whatever does not reach the receiver's root).

        Linear in the size of ``data``: every hearer of a shared stack validates it, so this is
        on the hot path of a large run (see ``docs/algorithms.md``, "Cost of listening").
        """
        if not isinstance(data, list | tuple) or len(data) != 4:
            return None
        flat, order, explored, assigned = data
        if not (_ints(flat) and _ints(order) and _ints(explored) and _ints(assigned)):
            return None
        if len(flat) % _NODE_INTS:
            return None
        nodes: dict[NodeId, Node] = {}
        it = iter(flat)
        for a, b, pa, pb, offset, rank, colour, back, size in zip(*(it,) * _NODE_INTS, strict=True):
            if offset < 0 or rank < 0 or back < -1 or size < 0:
                return None
            nid = (a, b)
            parent = None if pa == -1 and pb == -1 else (pa, pb)
            if (parent is None) != (nid == ROOT) or nid in nodes:
                return None
            nodes[nid] = Node(nid, parent, offset, rank, colour, back, size)
        if not partial and (ROOT not in nodes or len(_chained(nodes)) != len(nodes)):
            return None
        colours: set[int] = set()
        for n in nodes.values():
            if n.parent is not None and n.parent in nodes:
                psize = nodes[n.parent].size
                if psize and n.offset >= psize:
                    return None
            colours.add(n.colour)
        s = cls()
        s.nodes = nodes
        s.order = list(dict.fromkeys(order))
        s.explored = set(explored)
        s.assigned = set(assigned) - s.explored
        if not partial and not colours <= set(s.order):
            return None
        return s


def _ints(x: Any) -> bool:
    # ``type(v) is int`` for every item (bools and floats are not ints here), at C speed.
    return isinstance(x, list | tuple) and (not x or set(map(type, x)) == _INT_TYPE)


_INT_TYPE = {int}


def _chained(nodes: Mapping[NodeId, Node]) -> set[NodeId]:
    """The ids whose parent chain ends (at a node without parent) with no missing link or cycle.

    Exactly the nodes for which :func:`~route.ancestors` succeeds, but each node is walked over
    once -- a chain stops at the first node already judged -- so this is linear in the number of
    nodes, where calling :func:`~route.ancestors` on every node is quadratic in the tree's depth.
    """
    good: set[NodeId] = set()
    bad: set[NodeId] = set()
    for nid, node in nodes.items():
        if nid in good or nid in bad:
            continue
        if node.parent is None or node.parent in good:
            good.add(nid)  # the usual case: a parent comes before its children
            continue
        path: list[NodeId] = []
        on_path: set[NodeId] = set()
        cur: NodeId | None = nid
        ok = True
        while cur is not None and cur not in good:
            link = nodes.get(cur)
            if link is None or cur in bad or cur in on_path:
                ok = False
                break
            on_path.add(cur)
            path.append(cur)
            cur = link.parent
        (good if ok else bad).update(path)
    return good
