"""Every Zenoh key expression of the system, built here and nowhere else.

All keys are scoped by a run id so that several runs can share one Zenoh network::

    circumnav/<run>/robot/<id>/cmd      robot -> oracle: Command
    circumnav/<run>/robot/<id>/obs      oracle -> robot: Reply
    circumnav/<run>/oracle/status       oracle -> operators: Status
    circumnav/<run>/operator/view       oracle -> operator: live-view frames (world positions)
    circumnav/<run>/operator/view/sync  operator -> oracle: "send a keyframe"
    circumnav/<run>/alive/oracle        liveliness token of the oracle
    circumnav/<run>/alive/robot/<id>    liveliness token of each robot

Per-robot keys are what Zenoh access control can later grant robot by robot. The
``operator/`` keys carry the oracle's truth (real positions): only the operator may use them,
never a robot.
"""

from __future__ import annotations

import re

from circumnav.protocol.errors import UserError

ROOT = "circumnav"
_RUN_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def check_run_id(run: str) -> str:
    """Return ``run`` if it is a valid run id (letters, digits, ``_ . -``), else raise."""
    if not _RUN_ID.match(run):
        raise UserError(f"run id {run!r} must be 1-64 letters, digits, '_', '.' or '-'")
    return run


def robot_cmd(run: str, robot: int) -> str:
    """Key a robot publishes its commands on."""
    return f"{ROOT}/{run}/robot/{robot}/cmd"


def robot_obs(run: str, robot: int) -> str:
    """Key the oracle publishes a robot's replies on."""
    return f"{ROOT}/{run}/robot/{robot}/obs"


def all_robot_cmds(run: str) -> str:
    """Key expression matching every robot's command key."""
    return f"{ROOT}/{run}/robot/*/cmd"


def oracle_status(run: str) -> str:
    """Key the oracle publishes progress on."""
    return f"{ROOT}/{run}/oracle/status"


def operator_view(run: str) -> str:
    """Key the oracle publishes live-view frames on (real positions: for the operator only)."""
    return f"{ROOT}/{run}/operator/view"


def operator_view_sync(run: str) -> str:
    """Key an operator's viewer asks the oracle for a keyframe on (it missed a frame)."""
    return f"{ROOT}/{run}/operator/view/sync"


def all_operator_keys(run: str) -> str:
    """Key expression matching every operator key of a run (what an ACL grants the operator)."""
    return f"{ROOT}/{run}/operator/**"


def oracle_alive(run: str) -> str:
    """Liveliness token of the oracle."""
    return f"{ROOT}/{run}/alive/oracle"


def robot_alive(run: str, robot: int) -> str:
    """Liveliness token of one robot."""
    return f"{ROOT}/{run}/alive/robot/{robot}"


def all_robots_alive(run: str) -> str:
    """Key expression matching every robot's liveliness token."""
    return f"{ROOT}/{run}/alive/robot/*"


def robot_of_key(key: str) -> int | None:
    """The robot id in a ``.../robot/<id>/...`` or ``.../alive/robot/<id>`` key, or ``None``."""
    parts = key.split("/")
    for i in range(len(parts) - 1):
        if parts[i] == "robot":
            token = parts[i + 1]
            if token.isdigit() and len(token) < 10:
                return int(token)
            return None
    return None


def oracle_inbox(run: str) -> str:
    """Key agent processes send their envelopes of commands to (see ``protocol.envelope``)."""
    return f"{ROOT}/{run}/oracle/inbox"


def host_inbox(run: str, host: str) -> str:
    """Key the oracle sends one agent process's envelopes of replies to."""
    return f"{ROOT}/{run}/host/{host}/inbox"


_HOST_TOKEN = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def is_host_inbox(run: str, key: str) -> bool:
    """True if ``key`` is a well-formed :func:`host_inbox` key of this run (a reply address the
    oracle may send to; anything else in an envelope's ``reply_to`` is refused)."""
    prefix = f"{ROOT}/{run}/host/"
    if not key.startswith(prefix) or not key.endswith("/inbox"):
        return False
    return bool(_HOST_TOKEN.match(key[len(prefix) : -len("/inbox")]))


def robot_faults(run: str, robot: int) -> str:
    """Recording key of the faults injected on one robot (its radio messages, its crash)."""
    return f"{ROOT}/{run}/robot/{robot}/fault"


def fault_report(run: str, source: str) -> str:
    """Key a process reports the faults it injected on (agents, the launcher) to the oracle."""
    if not _RUN_ID.match(source):
        raise ValueError(f"fault report source {source!r} is not a key chunk")
    return f"{ROOT}/{run}/faults/{source}"


def all_fault_reports(run: str) -> str:
    """Key expression matching every fault report of a run."""
    return f"{ROOT}/{run}/faults/*"


def in_run(run: str, key: str) -> bool:
    """True if ``key`` lies under run ``run``'s keys."""
    return key.startswith(f"{ROOT}/{run}/")


def _robot_key(run: str, key: str, leaf: str) -> int | None:
    prefix = f"{ROOT}/{run}/robot/"
    if not key.startswith(prefix) or not key.endswith(leaf):
        return None
    token = key[len(prefix) : -len(leaf)]
    return int(token) if token.isdigit() and len(token) < 10 else None


def robot_of_command_key(run: str, key: str) -> int | None:
    """The robot whose :func:`robot_cmd` key ``key`` is, in run ``run``; else ``None``."""
    return _robot_key(run, key, "/cmd")


def robot_of_reply_key(run: str, key: str) -> int | None:
    """The robot whose :func:`robot_obs` key ``key`` is, in run ``run``; else ``None``."""
    return _robot_key(run, key, "/obs")


def is_command_key(run: str, key: str) -> bool:
    """True for the keys commands travel on: a robot's command key, or the oracle's inbox."""
    return key == oracle_inbox(run) or robot_of_command_key(run, key) is not None


def is_reply_key(run: str, key: str) -> bool:
    """True for the keys replies travel on: a robot's reply key, or a host's inbox."""
    return robot_of_reply_key(run, key) is not None or is_host_inbox(run, key)


def run_relative(key: str) -> str:
    """``key`` without its ``circumnav/<run>/`` prefix (for comparing runs with other ids)."""
    parts = key.split("/", 2)
    return parts[2] if len(parts) == 3 and parts[0] == ROOT else key
