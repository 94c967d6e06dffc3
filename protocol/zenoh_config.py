"""Turn a :class:`~circumnav.protocol.transport.TransportConfig` into a ``zenoh.Config``.

Zenoh reports configuration mistakes as long multi-line errors pointing into its Rust sources,
and accepts some nonsense (``tcp/host:xx``) only to retry it forever in the background. Endpoints
are therefore checked here first, and every failure becomes a one-line
:class:`~circumnav.protocol.errors.UserError`.
"""

from __future__ import annotations

import json
import os
import re
import socket

import zenoh

from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import TransportConfig

#: Link protocols whose address is ``host:port``.
_HOST_PORT_PROTOCOLS = frozenset({"tcp", "udp", "tls", "quic", "ws"})
#: Other link protocols Zenoh may have compiled in; their address is not checked here.
_OTHER_PROTOCOLS = frozenset({"unixsock-stream", "unixpipe", "serial", "vsock"})
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})$")


def check_endpoint(endpoint: str) -> str:
    """Return ``endpoint`` if it looks like ``<protocol>/<address>``, else raise ``UserError``."""
    locator = endpoint.split("?", 1)[0].split("#", 1)[0]
    proto, sep, address = locator.partition("/")
    if not sep or not proto or not address:
        raise UserError(f"endpoint {endpoint!r} must look like 'tcp/127.0.0.1:7447'")
    if proto in _OTHER_PROTOCOLS:
        return endpoint
    if proto not in _HOST_PORT_PROTOCOLS:
        known = ", ".join(sorted(_HOST_PORT_PROTOCOLS | _OTHER_PROTOCOLS))
        raise UserError(f"endpoint {endpoint!r}: unknown protocol {proto!r} (known: {known})")
    match = _HOST_PORT.match(address)
    if match is None or int(match["port"]) > 65535:
        raise UserError(f"endpoint {endpoint!r}: address must be host:port with port 0-65535")
    return endpoint


def endpoint_listening(endpoint: str, timeout: float = 1.0) -> bool:
    """True if something accepts TCP connections at a ``tcp/`` or ``tls/`` endpoint (other
    protocols: assumed so)."""
    locator = endpoint.split("?", 1)[0].split("#", 1)[0]
    proto, _, address = locator.partition("/")
    match = _HOST_PORT.match(address)
    if proto not in ("tcp", "tls") or match is None:
        return True
    try:
        with socket.create_connection((match["host"].strip("[]"), int(match["port"])), timeout):
            return True
    except OSError:
        return False


def zenoh_error_line(exc: BaseException) -> str:
    """The first line of a Zenoh error, without its Rust source location."""
    text = str(exc).strip().splitlines()
    line = text[0] if text else type(exc).__name__
    # Zenoh appends " at /path/to/file.rs:123." -- noise for a person.
    return re.sub(r" at /\S+\.rs:\d+\.?$", "", line)


def _insert(config: zenoh.Config, key: str, value: object) -> None:
    try:
        config.insert_json5(key, json.dumps(value))
    except zenoh.ZError as exc:
        raise UserError(f"zenoh config {key}={value!r}: {zenoh_error_line(exc)}") from None


def load_config_file(path: str) -> zenoh.Config:
    """A standard Zenoh json5 file; a relative ``transport/auth/usrpwd/dictionary_file`` is
    taken relative to the file's folder (where ``circumnav deploy keys`` puts it)."""
    if not os.path.isfile(path):
        raise UserError(f"zenoh config file {path}: no such file")
    try:
        config = zenoh.Config.from_file(path)
    except zenoh.ZError as exc:
        raise UserError(f"zenoh config file {path}: {zenoh_error_line(exc)}") from None
    key = "transport/auth/usrpwd/dictionary_file"
    dictionary = json.loads(config.get_json(key))
    if isinstance(dictionary, str) and not os.path.isabs(dictionary):
        full = os.path.join(os.path.dirname(os.path.abspath(path)), dictionary)
        if not os.path.isfile(full):
            raise UserError(f"zenoh config file {path}: no credentials file {full}")
        _insert(config, key, full)
    return config


def config_metadata(path: str) -> dict[str, object]:
    """The ``metadata.circumnav`` section of a Zenoh json5 file (``{}`` if it has none): the
    role, run id and host id ``circumnav deploy keys`` wrote there."""
    try:
        meta = json.loads(zenoh.Config.from_file(path).get_json("metadata"))
    except (zenoh.ZError, ValueError):
        return {}
    section = meta.get("circumnav") if isinstance(meta, dict) else None
    return section if isinstance(section, dict) else {}


def config_mode(path: str) -> str:
    """The ``mode`` a Zenoh json5 file sets (Zenoh's default, ``peer``, if it sets none)."""
    mode = json.loads(load_config_file(path).get_json("mode"))
    return mode if isinstance(mode, str) else "peer"


def build_zenoh_config(cfg: TransportConfig) -> zenoh.Config:
    """A ``zenoh.Config`` from ``cfg``: its file (if any), then the explicit fields on top."""
    if cfg.mode is not None and cfg.mode not in ("peer", "client", "router"):
        raise UserError(f"transport mode {cfg.mode!r} must be peer, client or router")
    for endpoint in (*cfg.listen, *cfg.connect):
        check_endpoint(endpoint)
    config = load_config_file(cfg.config_file) if cfg.config_file else zenoh.Config()
    if cfg.mode is not None:
        _insert(config, "mode", cfg.mode)
    if cfg.listen:
        _insert(config, "listen/endpoints", list(cfg.listen))
    if cfg.connect:
        _insert(config, "connect/endpoints", list(cfg.connect))
    _insert(config, "scouting/multicast/enabled", cfg.multicast_scouting)
    if cfg.lease_ms is not None:
        if cfg.lease_ms <= 0:
            raise UserError(f"lease_ms {cfg.lease_ms} must be positive")
        _insert(config, "transport/link/tx/lease", cfg.lease_ms)
    if cfg.keep_alive is not None:
        if cfg.keep_alive <= 0:
            raise UserError(f"keep_alive {cfg.keep_alive} must be positive")
        _insert(config, "transport/link/tx/keep_alive", cfg.keep_alive)
    return config
