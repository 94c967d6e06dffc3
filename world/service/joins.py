"""Hosts leaving, and robots that never showed up.

Every agent process (host) holds one liveliness token. When it goes -- the process died, or its
link was cut and the lease ran out -- the oracle takes every robot that host joined out of the
run, so that a dead host never holds the virtual clock's barrier. (Zenoh merges tokens of one
key: the token goes when the last process holding it does.) A robot that has not sent its first
command within the join timeout is taken out too.
"""

from __future__ import annotations

import logging

from circumnav.protocol import keys
from circumnav.world.hosts import HostTable
from circumnav.world.service.plugin import RunContext

log = logging.getLogger(__name__)


class Joins:
    """Watches the hosts' liveliness tokens and the join deadline."""

    def __init__(self, ctx: RunContext, hosts: HostTable):
        self._ctx = ctx
        self._hosts = hosts
        self._watch = ctx.transport.watch_liveliness(
            keys.all_hosts_alive(ctx.run_id), self.on_alive, history=True
        )

    def on_alive(self, key: str, alive: bool) -> None:
        """A host's token appeared or went away."""
        host = keys.host_of_alive_key(self._ctx.run_id, key)
        if host is None or alive:
            return
        oracle = self._ctx.session.oracle
        # Only the robots it was running: a process that held this host's token without ever
        # joining (one refused, or started twice by mistake) leaves the robots to their host.
        sessions = oracle.sessions
        lost = [
            r for r in self._hosts.robots_of(host) if r in sessions and sessions[r].host == host
        ]
        robots = self._ctx.session.core.robots
        live = [r for r in lost if robots[r].live]
        if live:
            log.warning("oracle: host %d is gone; taking out its robots %s", host, live)
        elif lost:
            # Its robots had all finished (or crashed): a host leaves at the end of every run.
            log.debug("oracle: host %d is gone after its robots ended", host)
        for rid in lost:
            oracle.robot_lost(rid)
        self._ctx.wake.set()

    def tick(self, now: float) -> None:
        """After the join timeout, start without the robots that never sent a command."""
        ctx = self._ctx
        if now - ctx.started <= ctx.options.join_timeout:
            return
        oracle = ctx.session.oracle
        for rid, robot in ctx.session.core.robots.items():
            if not robot.joined and robot.live:
                log.warning("oracle: robot %d never joined; starting without it", rid)
                oracle.robot_lost(rid)

    def close(self) -> None:
        """Stop watching the tokens."""
        self._watch.undeclare()
