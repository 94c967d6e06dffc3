"""The frontier-exploration baseline (Yamauchi; coordinated as in Burgard et al.): pose-aware
robots with an occupancy grid. See :mod:`.strategy` and docs/baselines.md."""

from circumnav.agents.strategies.frontier.strategy import frontier

__all__ = ["frontier"]
