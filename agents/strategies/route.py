"""Routes over the tree of the strategy (Sec 3.4), expressed only in what the sensor gives.

A robot has no coordinates and no global vertex numbers. What it can recognise is the vertex where
it arrived on an obstacle: counting ``follow_boundary`` steps from there names every vertex of
that obstacle, and a bitangent at a vertex is named by its angular rank. So a *node* of the tree
is "the obstacle reached from node ``parent`` by following ``offset`` vertices from the parent's
arrival vertex and travelling the bitangent of rank ``rank``"; its own arrival vertex is where that
bitangent lands. The root is the start vertex, which every robot of the run knows. Given the
vertex count ``size`` of an explored node and the rank ``back`` that leads back to the parent from
the arrival vertex (the observation's ``arrival_rank``), a robot standing anywhere on the tree can
walk to any node: up to the lowest common ancestor, then down. Such routes are common knowledge
for a team because all its members stand on the same vertex when they are shared.

A node is identified by ``(creator, serial)``: the robot that recorded it and its own counter, so
that nodes recorded by different robots never clash and can be merged at a rendezvous.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

NodeId = tuple[int, int]

ROOT: NodeId = (0, 0)


@dataclass
class Node:
    """One node of the tree: an obstacle as reached along one route.

    ``size`` is the obstacle's vertex count, 0 until it has been circumnavigated; ``back`` the rank
    at the arrival vertex of the bitangent back to the parent, -1 until someone travelled there.
    """

    id: NodeId
    parent: NodeId | None
    offset: int
    rank: int
    colour: int
    back: int = -1
    size: int = 0


@dataclass(frozen=True)
class Follow:
    """Follow the boundary ``count`` vertices counter-clockwise, to vertex offset ``to``."""

    count: int
    to: int


@dataclass(frozen=True)
class Travel:
    """Travel the bitangent of ``rank``; afterwards the robot stands on ``node`` at ``offset``.

    ``down`` is true when the bitangent leads from a node to its child (the child's arrival
    vertex), false when it leads back to the parent.
    """

    rank: int
    node: NodeId
    offset: int
    down: bool


Step = Follow | Travel


class RouteError(Exception):
    """The tree does not hold what a route needs (unknown node, size or rank)."""


def ancestors(nodes: Mapping[NodeId, Node], node: NodeId) -> list[NodeId]:
    """``node`` and its ancestors up to the root, in that order."""
    chain: list[NodeId] = []
    seen: set[NodeId] = set()
    cur: NodeId | None = node
    while cur is not None:
        if cur in seen or cur not in nodes:
            raise RouteError(f"broken chain at {cur}")
        seen.add(cur)
        chain.append(cur)
        cur = nodes[cur].parent
    return chain


def common_ancestor(nodes: Mapping[NodeId, Node], ids: Iterable[NodeId]) -> NodeId:
    """The deepest node that is ``ids``' common ancestor (or one of them: a node is its own
    ancestor). Raises :class:`RouteError` for no ids or a broken chain."""
    chains = [ancestors(nodes, n) for n in ids]
    if not chains:
        raise RouteError("no nodes to find a common ancestor of")
    common = set(chains[0]).intersection(*chains[1:])
    return next(n for n in chains[0] if n in common)


def hops(nodes: Mapping[NodeId, Node], a: NodeId, b: NodeId) -> int:
    """Number of bitangents on the route between nodes ``a`` and ``b``."""
    up, down = _split(nodes, a, b)
    return len(up) + len(down)


def _split(nodes: Mapping[NodeId, Node], a: NodeId, b: NodeId) -> tuple[list[NodeId], list[NodeId]]:
    # Nodes left going up from a (a first, LCA excluded) and entered going down to b (b last).
    chain_a = ancestors(nodes, a)
    chain_b = ancestors(nodes, b)
    on_b = set(chain_b)
    up: list[NodeId] = []
    for n in chain_a:
        if n in on_b:
            lca = n
            break
        up.append(n)
    else:
        raise RouteError(f"{a} and {b} have no common ancestor")
    down = list(reversed(chain_b[: chain_b.index(lca)]))
    return up, down


def _walk(size: int, start: int, goal: int) -> int:
    if start == goal:
        return 0
    if goal > start:
        return goal - start
    if size <= 0:
        raise RouteError("need the vertex count to walk around the obstacle")
    return (goal - start) % size


def plan(nodes: Mapping[NodeId, Node], at: NodeId, offset: int, target: NodeId) -> list[Step]:
    """The moves from vertex ``offset`` of node ``at`` to the arrival vertex of ``target``."""
    up, down = _split(nodes, at, target)
    steps: list[Step] = []
    pos = offset
    for n in up:
        node = nodes[n]
        if node.back < 0 or node.parent is None:
            raise RouteError(f"no way back from {n}")
        k = _walk(node.size, pos, 0)
        if k:
            steps.append(Follow(k, 0))
        steps.append(Travel(node.back, node.parent, node.offset, down=False))
        pos = node.offset
    here = nodes[up[-1]].parent if up else at
    for n in down:
        node = nodes[n]
        assert here is not None
        k = _walk(nodes[here].size, pos, node.offset)
        if k:
            steps.append(Follow(k, node.offset))
        steps.append(Travel(node.rank, n, 0, down=True))
        pos, here = 0, n
    if not down and up:
        # The target is an ancestor: walk on to its arrival vertex.
        k = _walk(nodes[target].size, pos, 0)
        if k:
            steps.append(Follow(k, 0))
    elif not down and not up:
        k = _walk(nodes[at].size, pos, 0)
        if k:
            steps.append(Follow(k, 0))
    return steps


def nearest(
    nodes: Mapping[NodeId, Node], at: NodeId, candidates: Iterable[NodeId]
) -> NodeId | None:
    """The candidate with the fewest hops from ``at`` (ties: shallower, then smaller id)."""
    best: tuple[int, int, NodeId] | None = None
    for c in candidates:
        try:
            key = (hops(nodes, at, c), len(ancestors(nodes, c)), c)
        except RouteError:
            continue
        if best is None or key < best:
            best = key
    return None if best is None else best[2]
