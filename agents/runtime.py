"""Run one robot's strategy to the end, whatever happens inside it.

Used by the agent processes (:mod:`circumnav.agents.host`) and the in-memory harness alike, so a
strategy behaves the same in both.
"""

from __future__ import annotations

import logging

from circumnav.agents.mission import MissionAccomplished
from circumnav.agents.robot import ActionRefused, NotJoined, Robot
from circumnav.agents.strategies import Strategy, StrategyConfig

log = logging.getLogger(__name__)

#: The refusal code of every command of a robot the oracle has crashed (a scheduled crash, or
#: its process declared lost).
CRASHED = "crashed"


async def run_robot(robot: Robot, strategy: Strategy, config: StrategyConfig) -> bool:
    """Drive ``robot`` with ``strategy`` and make sure it finishes; False if the strategy failed.

    A strategy that returns without finishing is finished for it. One that raises is logged and
    finished too: a robot that silently stopped acting would hold the virtual clock's barrier
    forever. A robot the oracle crashed learns it from a refusal; that stops its strategy but is
    not counted as the strategy's failure.
    """
    ok = True
    try:
        await strategy(robot, config)
    except NotJoined:
        return False  # never in the run: nothing to finish (the host reports why, once)
    except MissionAccomplished:
        log.info("robot %d: every target is known; turning off", robot.id)
    except ActionRefused as exc:
        if exc.code == CRASHED:  # the world took the robot out: no fault of the strategy's
            log.info("robot %d: crashed, out of the run: %s", robot.id, exc.reason)
        else:
            ok = False
            log.error("robot %d: strategy stopped on a refused action: %s", robot.id, exc)
    except Exception:
        ok = False
        log.exception("robot %d: strategy failed", robot.id)
    if not robot.finished:
        try:
            await robot.finish()
        except ActionRefused:
            pass  # already out of the run (crashed by the oracle, for instance)
    return ok
