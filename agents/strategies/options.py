"""The switchable readings of the paper (``StrategyConfig.params``, ``strategy_params``).

Where the paper can be read two ways, or where this project once departed from it, the behaviour
is a parameter, so that its effect can be measured with and without; the default is always the
paper-faithful setting (docs/algorithms.md says why each is the paper's):

* ``gather`` (Sec 3.5): ``root`` -- every gathering is at the root of the exploration tree, the
  start vertex ("gather at the root node once the tree has reached at most a given height h");
  ``subtree`` -- a round's teams gather at the node the round started from (h levels above a
  team that explored at depth h), and the next round starts from the deepest node that all of
  its targets hang from, which becomes the new root.
* ``share_met`` (Sec 3.2): a scout shares ``D_i`` "with the rest of the robots located at the
  same obstacle": with every robot standing on its vertex when it reports, not only its team
  (``True``); ``False`` tells its team only.
* ``return_when_needed`` (Algorithm 1, lines 4-10): after case 2 a robot travels back over the
  arrival bitangent only if it still has unexplored bitangents (``True``); ``False`` returns
  always, as this project did before.
* ``max_circuit``: the longest circumnavigation, in vertices, a scout walks before giving up.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from circumnav.agents.strategies.scout import DEFAULT_LIMIT
from circumnav.protocol.errors import UserError

GATHER_MODES = ("root", "subtree")
KNOWN = ("gather", "share_met", "return_when_needed", "max_circuit")


@dataclass(frozen=True)
class Options:
    """The parsed parameters of the built-in strategies."""

    gather: str = "root"
    share_met: bool = True
    return_when_needed: bool = True
    max_circuit: int = DEFAULT_LIMIT

    @classmethod
    def parse(cls, params: Mapping[str, Any]) -> Options:
        """Check and read ``params``; a :class:`UserError` naming the bad one otherwise."""
        unknown = sorted(set(params) - set(KNOWN))
        if unknown:
            raise UserError(
                f"strategy parameter {unknown[0]!r} is unknown (known: {', '.join(KNOWN)})"
            )
        gather = params.get("gather", "root")
        if gather not in GATHER_MODES:
            raise UserError(f"gather must be 'root' or 'subtree', got {gather!r}")
        flags = {}
        for name in ("share_met", "return_when_needed"):
            v = params.get(name, True)
            if not isinstance(v, bool):
                raise UserError(f"{name} must be true or false, got {v!r}")
            flags[name] = v
        limit = params.get("max_circuit", DEFAULT_LIMIT)
        if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
            raise UserError(f"max_circuit must be a positive integer, got {limit!r}")
        return cls(gather=gather, max_circuit=limit, **flags)
