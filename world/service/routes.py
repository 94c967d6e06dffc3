"""Where the oracle's answers go, and how the hosts' envelopes come in.

Every agent process is a host ``k`` with keys of its own (:mod:`circumnav.protocol.keys`): it
sends its robots' joins and commands in envelopes on ``host/<k>/cmd``, and the oracle answers on
``host/<k>/obs`` of the robot's owner (:class:`~circumnav.world.hosts.HostTable`), never on an
address a sender names. The host a message came from is the key it arrived on, which is what
access control vouches for under ``--secure``; the oracle then checks that the host owns the
robot (:mod:`circumnav.world.oracle`).
"""

from __future__ import annotations

import logging

from circumnav.protocol import keys
from circumnav.protocol.envelope import Batcher, decode_envelope
from circumnav.protocol.errors import DecodeError
from circumnav.protocol.transport import Transport
from circumnav.world.hosts import HostTable
from circumnav.world.oracle import Oracle

log = logging.getLogger(__name__)


class HostRoutes:
    """Sends answers to the robots' hosts in envelopes; unpacks the hosts' envelopes."""

    def __init__(self, out: Transport, run_id: str, hosts: HostTable):
        self._run = run_id
        self.hosts = hosts
        self._batcher = Batcher(out.put)
        self.unrouted = 0
        self._obs_keys: dict[int, str] = {}

    def _obs_key(self, host: int) -> str:
        key = self._obs_keys.get(host)
        if key is None:
            key = self._obs_keys[host] = keys.host_obs(self._run, host)
        return key

    def send(self, rid: int, payload: bytes) -> None:
        """Send one answer to robot ``rid``, on its owner's key."""
        host = self.hosts.owner(rid)
        if host is None:  # cannot happen for a robot that joined; never guess an address
            self.unrouted += 1
            log.warning("oracle: no host owns robot %d; its reply stays here", rid)
            return
        self._batcher.add(self._obs_key(host), payload)

    def send_host(self, host: int, payload: bytes) -> None:
        """Send one answer to host ``host`` (the answer to a join, which it may not own)."""
        self._batcher.add(self._obs_key(host), payload)

    def on_envelope(self, key: str, payload: bytes, oracle: Oracle) -> None:
        """Unpack an envelope from a host's command key; hand each message on. Never raises."""
        host = keys.host_of_command_key(self._run, key)
        if host is None:
            oracle.bad_payload(key, payload, "not a host's command key")
            return
        try:
            items = decode_envelope(payload)
        except DecodeError as exc:
            oracle.bad_payload(key, payload, str(exc))
            return
        for item in items:
            oracle.on_command(key, item, host)
