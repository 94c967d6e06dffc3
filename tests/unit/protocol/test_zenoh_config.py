"""Transport configuration: mistakes become one-line UserErrors."""

from __future__ import annotations

from pathlib import Path

import pytest

from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import TransportConfig
from circumnav.protocol.zenoh_config import build_zenoh_config, check_endpoint


@pytest.mark.parametrize(
    "endpoint",
    ["tcp/127.0.0.1:7447", "udp/localhost:0", "tcp/[::1]:7447", "tls/host.example:443?x=1"],
)
def test_good_endpoints(endpoint: str) -> None:
    assert check_endpoint(endpoint) == endpoint


@pytest.mark.parametrize(
    "endpoint", ["nonsense", "tcp/", "tcp/127.0.0.1", "tcp/host:xx", "tcp/h:70000", "foo/h:1"]
)
def test_bad_endpoints(endpoint: str) -> None:
    with pytest.raises(UserError) as info:
        check_endpoint(endpoint)
    assert "\n" not in str(info.value) and endpoint in str(info.value)


def test_explicit_fields_override_the_file(tmp_path: Path) -> None:
    path = tmp_path / "z.json5"
    path.write_text('{ mode: "client", transport: { link: { tx: { lease: 9000 } } } }')
    config = build_zenoh_config(
        TransportConfig(mode="peer", listen=("tcp/127.0.0.1:0",), config_file=str(path))
    )
    assert config.get_json("mode") == '"peer"'
    assert config.get_json("transport/link/tx/lease") == "3000"
    assert config.get_json("scouting/multicast/enabled") == "false"
    kept = build_zenoh_config(TransportConfig(config_file=str(path), lease_ms=None))
    assert kept.get_json("transport/link/tx/lease") == "9000"


@pytest.mark.parametrize("content", [None, "{ this is not json5", "{ mode: 42 }"])
def test_bad_config_file(tmp_path: Path, content: str | None) -> None:
    path = tmp_path / "z.json5"
    if content is not None:
        path.write_text(content)
    with pytest.raises(UserError) as info:
        build_zenoh_config(TransportConfig(config_file=str(path)))
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_bad_mode_and_lease() -> None:
    with pytest.raises(UserError, match="mode"):
        build_zenoh_config(TransportConfig(mode="hub"))  # type: ignore[arg-type]
    with pytest.raises(UserError, match="lease"):
        build_zenoh_config(TransportConfig(lease_ms=0))
