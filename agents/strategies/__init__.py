"""Exploration strategies, registered by name (``--strategy NAME``).

A strategy is an ``async`` function ``run(robot, config)`` that drives one
:class:`~circumnav.agents.robot.Robot` until it finishes. It sees only observations and
messages; it must not import ``circumnav.world``.
"""

from __future__ import annotations

from circumnav.agents.strategies.registry import (
    STRATEGIES,
    Strategy,
    StrategyConfig,
    get_strategy,
    register_strategy,
)

__all__ = ["STRATEGIES", "Strategy", "StrategyConfig", "get_strategy", "register_strategy"]
