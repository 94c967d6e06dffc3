"""The project's exception hierarchy.

Two families matter to callers:

* :class:`UserError` -- something a person handed us is wrong (a map file, a scenario, a flag).
  The command line prints its message as one line and exits with status 2, no traceback.
* :class:`ProtocolError` -- a message on the wire is malformed, hostile or out of order. Receivers
  answer or drop it, log it, and carry on; it must never crash the oracle or an agent.
"""

from __future__ import annotations


class CircumnavError(Exception):
    """Base class of every error this project raises on purpose."""


class UserError(CircumnavError):
    """Bad input from a person: the message names what is wrong, in one line."""


class Interrupted(CircumnavError):
    """The person stopped the run (Ctrl-C); the message says where its partial results are.

    The command line prints it as one line and exits with status 130, as for SIGINT.
    """


class Incomplete(CircumnavError):
    """A run ended without completing (stalled, no robot left, no progress, a time limit).

    The message says why and where the metrics are; the command line prints it as one line and
    exits with status 3.
    """


class MapError(UserError):
    """A map file or map description is invalid.

    The message names the file (when known), the obstacle index and the problem.
    """

    def __init__(
        self, problem: str, *, source: str | None = None, obstacle: int | str | None = None
    ):
        self.problem = problem
        self.source = source
        self.obstacle = obstacle
        where = []
        if source:
            where.append(str(source))
        if obstacle is not None:
            where.append(f"obstacle {obstacle}")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {problem}" if prefix else problem)


class ScenarioError(UserError):
    """A scenario file or run configuration is invalid."""


class ProtocolError(CircumnavError):
    """A wire message could not be accepted. ``code`` is a short machine-readable reason."""

    def __init__(self, code: str, detail: str):
        self.code = code
        self.detail = detail
        super().__init__(f"{code}: {detail}")


class DecodeError(ProtocolError):
    """A payload is not a valid message of this schema (bad msgpack, type, range, version)."""

    def __init__(self, detail: str):
        super().__init__("decode", detail)
