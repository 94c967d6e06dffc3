"""Every Zenoh key expression of the system, built here and nowhere else.

All keys are scoped by a run id so that several runs can share one Zenoh network. On the wire,
every agent process (a *host*, id ``k``) publishes on, and receives from, only keys that contain
``/host/<k>/``, so that Zenoh access control can grant each host its own keys and nothing else::

    circumnav/<run>/host/<k>/cmd         host k -> oracle: envelopes of Join and Command
    circumnav/<run>/host/<k>/obs         oracle -> host k: envelopes of Welcome and Reply
    circumnav/<run>/host/<k>/faults      host k -> oracle: link faults it injected on purpose
    circumnav/<run>/alive/host/<k>       liveliness token of host k
    circumnav/<run>/alive/oracle         liveliness token of the oracle
    circumnav/<run>/operator/status      oracle -> operator: Status (the progress bar)
    circumnav/<run>/operator/faults      operator -> oracle: agent processes killed on purpose
    circumnav/<run>/operator/view        oracle -> operator: live-view frames (world positions)
    circumnav/<run>/operator/view/sync   operator -> oracle: "send a keyframe"
    circumnav/<run>/operator/**          the operator's keys: never granted to a host

The ``operator/`` keys carry the oracle's truth (real positions, progress): only the operator may
use them, never a host.

The recording keeps one channel per robot (the robot's view of the wire, whatever host carried
it)::

    circumnav/<run>/robot/<id>/cmd       the robot's commands, as applied
    circumnav/<run>/robot/<id>/obs       the oracle's replies to it
    circumnav/<run>/robot/<id>/fault     the faults injected on it (radio messages, its crash)
    circumnav/<run>/alive/robot/<id>     its events (joined, crashed)
"""

from __future__ import annotations

import re

from circumnav.protocol.errors import UserError

ROOT = "circumnav"
_RUN_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
#: Host and robot ids in keys: non-negative integers of at most 9 digits, written canonically
#: (no leading zeros), so that a parsed id builds exactly the key it came from.
_ID = re.compile(r"^(0|[1-9][0-9]{0,8})$")


def check_run_id(run: str) -> str:
    """Return ``run`` if it is a valid run id (letters, digits, ``_ . -``), else raise."""
    if not _RUN_ID.match(run):
        raise UserError(f"run id {run!r} must be 1-64 letters, digits, '_', '.' or '-'")
    return run


def _id_of(token: str) -> int | None:
    return int(token) if _ID.match(token) else None


# ---------------------------------------------------------------------------- per host (wire)


def host_cmd(run: str, host: int) -> str:
    """Key host ``host`` publishes its robots' joins and commands on (in envelopes)."""
    return f"{ROOT}/{run}/host/{host}/cmd"


def host_obs(run: str, host: int) -> str:
    """Key the oracle publishes the answers to host ``host``'s robots on (in envelopes)."""
    return f"{ROOT}/{run}/host/{host}/obs"


def host_faults(run: str, host: int) -> str:
    """Key host ``host`` reports the link faults it injected on (see :mod:`.faults`)."""
    return f"{ROOT}/{run}/host/{host}/faults"


def host_alive(run: str, host: int) -> str:
    """Liveliness token of host ``host``: while it is visible, its robots are alive."""
    return f"{ROOT}/{run}/alive/host/{host}"


def all_host_cmds(run: str) -> str:
    """Key expression matching every host's command key."""
    return f"{ROOT}/{run}/host/*/cmd"


def all_host_replies(run: str) -> str:
    """Key expression matching every host's reply key."""
    return f"{ROOT}/{run}/host/*/obs"


def all_host_faults(run: str) -> str:
    """Key expression matching every host's fault reports."""
    return f"{ROOT}/{run}/host/*/faults"


def all_hosts_alive(run: str) -> str:
    """Key expression matching every host's liveliness token."""
    return f"{ROOT}/{run}/alive/host/*"


def _host_key(run: str, key: str, prefix: str, leaf: str) -> int | None:
    head = f"{ROOT}/{run}/{prefix}"
    if not key.startswith(head) or not key.endswith(leaf):
        return None
    return _id_of(key[len(head) : len(key) - len(leaf)])


def host_of_command_key(run: str, key: str) -> int | None:
    """The host whose :func:`host_cmd` key ``key`` is, in run ``run``; else ``None``."""
    return _host_key(run, key, "host/", "/cmd")


def host_of_reply_key(run: str, key: str) -> int | None:
    """The host whose :func:`host_obs` key ``key`` is, in run ``run``; else ``None``."""
    return _host_key(run, key, "host/", "/obs")


def host_of_faults_key(run: str, key: str) -> int | None:
    """The host whose :func:`host_faults` key ``key`` is, in run ``run``; else ``None``."""
    return _host_key(run, key, "host/", "/faults")


def host_of_alive_key(run: str, key: str) -> int | None:
    """The host whose :func:`host_alive` token ``key`` is, in run ``run``; else ``None``."""
    return _host_key(run, key, "alive/host/", "")


# ---------------------------------------------------------------------------- oracle, operator


def oracle_alive(run: str) -> str:
    """Liveliness token of the oracle."""
    return f"{ROOT}/{run}/alive/oracle"


def operator_status(run: str) -> str:
    """Key the oracle publishes progress on, for the operator (the launcher's progress bar)."""
    return f"{ROOT}/{run}/operator/status"


def operator_faults(run: str) -> str:
    """Key the operator (the launcher) reports the agent processes it killed on purpose on."""
    return f"{ROOT}/{run}/operator/faults"


def operator_view(run: str) -> str:
    """Key the oracle publishes live-view frames on (real positions: for the operator only)."""
    return f"{ROOT}/{run}/operator/view"


def operator_view_sync(run: str) -> str:
    """Key an operator's viewer asks the oracle for a keyframe on (it missed a frame)."""
    return f"{ROOT}/{run}/operator/view/sync"


def all_operator_keys(run: str) -> str:
    """Key expression matching every operator key of a run (what an ACL grants the operator)."""
    return f"{ROOT}/{run}/operator/**"


# ---------------------------------------------------------------------------- per robot (record)


def robot_cmd(run: str, robot: int) -> str:
    """Recording channel of a robot's applied commands."""
    return f"{ROOT}/{run}/robot/{robot}/cmd"


def robot_obs(run: str, robot: int) -> str:
    """Recording channel of the oracle's replies to a robot."""
    return f"{ROOT}/{run}/robot/{robot}/obs"


def robot_faults(run: str, robot: int) -> str:
    """Recording channel of the faults injected on one robot (its radio messages, its crash)."""
    return f"{ROOT}/{run}/robot/{robot}/fault"


def robot_alive(run: str, robot: int) -> str:
    """Recording channel of one robot's events (joined, crashed)."""
    return f"{ROOT}/{run}/alive/robot/{robot}"


def robot_of_key(key: str) -> int | None:
    """The robot id in a ``.../robot/<id>/...`` or ``.../alive/robot/<id>`` key, or ``None``."""
    parts = key.split("/")
    for i in range(len(parts) - 1):
        if parts[i] == "robot":
            return _id_of(parts[i + 1])
    return None


def _robot_key(run: str, key: str, leaf: str) -> int | None:
    return _host_key(run, key, "robot/", leaf)


def robot_of_command_key(run: str, key: str) -> int | None:
    """The robot whose :func:`robot_cmd` channel ``key`` is, in run ``run``; else ``None``."""
    return _robot_key(run, key, "/cmd")


def robot_of_reply_key(run: str, key: str) -> int | None:
    """The robot whose :func:`robot_obs` channel ``key`` is, in run ``run``; else ``None``."""
    return _robot_key(run, key, "/obs")


# ---------------------------------------------------------------------------- either


def is_command_key(run: str, key: str) -> bool:
    """True for the keys commands travel or are recorded on: a host's or a robot's."""
    return host_of_command_key(run, key) is not None or robot_of_command_key(run, key) is not None


def is_reply_key(run: str, key: str) -> bool:
    """True for the keys replies travel or are recorded on: a host's or a robot's."""
    return host_of_reply_key(run, key) is not None or robot_of_reply_key(run, key) is not None


def fault_report_source(run: str, key: str) -> str | None:
    """Who sent a fault report on ``key``: ``"operator"``, ``"host/<k>"``, or ``None`` if the key
    is neither's."""
    if key == operator_faults(run):
        return "operator"
    host = host_of_faults_key(run, key)
    return f"host/{host}" if host is not None else None


def in_run(run: str, key: str) -> bool:
    """True if ``key`` lies under run ``run``'s keys."""
    return key.startswith(f"{ROOT}/{run}/")


def run_relative(key: str) -> str:
    """``key`` without its ``circumnav/<run>/`` prefix (for comparing runs with other ids)."""
    parts = key.split("/", 2)
    return parts[2] if len(parts) == 3 and parts[0] == ROOT else key
