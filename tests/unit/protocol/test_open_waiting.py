"""A client that starts before its router: waits for it; a real refusal is still one line.

Zenoh's own behaviour (a client open fails while nothing listens) is in the integration tests
(tests/integration/test_secure.py); here the retry rule is driven with a scripted router.
"""

from __future__ import annotations

import asyncio

import pytest

from circumnav.protocol import zenoh_transport as zt
from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import TransportConfig

CLIENT = TransportConfig(mode="client", connect=("tcp/127.0.0.1:1",))


class _Router:
    """Scripted: ``opens`` says whether each open succeeds; the router listens from the
    ``listens_from``-th attempt on (0: from the start; it comes up *during* that attempt)."""

    def __init__(self, opens: list[bool], listens_from: int | None):
        self.opens, self.listens_from, self.attempts = opens, listens_from, 0

    def listens(self, _endpoint: str, timeout: float = 1.0) -> bool:
        return self.listens_from is not None and self.attempts >= self.listens_from

    def open(self, _cfg: TransportConfig, _loop: object) -> str:
        self.attempts += 1
        if self.opens.pop(0):
            return "session"
        raise UserError("cannot open zenoh session: connection refused")


def _wait(monkeypatch: pytest.MonkeyPatch, router: _Router, timeout: float = 5.0) -> object:
    monkeypatch.setattr(zt, "endpoint_listening", router.listens)
    fake_open = classmethod(lambda cls, c, loop: router.open(c, loop))
    monkeypatch.setattr(zt.ZenohTransport, "open", fake_open)

    async def go() -> object:
        return await zt.ZenohTransport.open_waiting(CLIENT, asyncio.get_running_loop(), timeout)

    return asyncio.run(go())


def test_a_router_that_starts_listening_during_the_attempt_is_retried(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Before the attempt: nothing listens; the attempt fails; right after, the router listens
    # (it was starting). The old rule took that for a wrong password and the agent exited 2.
    router = _Router(opens=[False, True], listens_from=1)
    assert _wait(monkeypatch, router) == "session"
    assert router.attempts == 2


def test_a_listening_router_that_keeps_refusing_is_a_credential_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    router = _Router(opens=[False] * 10, listens_from=0)
    with pytest.raises(UserError, match="refused this session"):
        _wait(monkeypatch, router)
    assert router.attempts == zt.REFUSALS


def test_no_router_at_all_is_a_timeout_naming_the_endpoint(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    router = _Router(opens=[False] * 100, listens_from=None)
    with pytest.raises(UserError, match=r"no router listened at tcp/127.0.0.1:1 for 1 s"):
        _wait(monkeypatch, router, timeout=1.0)
