"""``circumnav deploy keys``: the plan, the access-control rules, the files and the certificates.

The rules are checked here against the plan independently of how they were built: for every
party and every key it could name, whether Zenoh's "some allowed key expression includes the
message's key" test would let the message through.
"""

from __future__ import annotations

import json
import stat
from pathlib import Path
from typing import Any

import pytest
import zenoh
from cryptography import x509
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from circumnav.deploy.certs import issue, make_authority
from circumnav.deploy.credentials import (
    OPERATOR,
    access_control,
    host_user,
    make_deployment,
)
from circumnav.deploy.plan import DeploymentPlan, read_plan, split_plan
from circumnav.protocol import keys
from circumnav.protocol.errors import ScenarioError, UserError
from circumnav.protocol.transport import TransportConfig
from circumnav.protocol.zenoh_config import build_zenoh_config, config_metadata

RUN = "exp1"
PLAN = split_plan(RUN, "tcp/10.0.0.1:7447", [(0, 4), (5, 9), (10, 11)])


def _json5(path: Path) -> dict[str, Any]:
    text = path.read_text()
    assert text.startswith("//")
    return json.loads(text.split("\n", 1)[1])  # type: ignore[no-any-return]


def _allowed(acl: dict[str, Any], party: str, flow: str, message: str, key: str) -> bool:
    """Zenoh's decision under deny-by-default: an allow rule of one of ``party``'s policies whose
    key expressions include ``key`` (all our keys are concrete, so inclusion is intersection)."""
    subject = next((s["id"] for s in acl["subjects"] if party in s["usernames"]), None)
    rule_ids = {r for p in acl["policies"] if subject in p["subjects"] for r in p["rules"]}
    for rule in acl["rules"]:
        if rule["id"] not in rule_ids or flow not in rule["flows"]:
            continue
        if message in rule["messages"] and any(
            zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key)) for k in rule["key_exprs"]
        ):
            return True
    return False


def _every_key(run: str, hosts: list[int]) -> list[str]:
    out = [keys.oracle_alive(run), keys.operator_status(run), keys.operator_faults(run)]
    for h in hosts:
        out += [keys.host_cmd(run, h), keys.host_obs(run, h), keys.host_faults(run, h)]
        out += [keys.host_alive(run, h)]
    return out


def test_each_host_may_use_its_own_keys_and_nothing_else() -> None:
    hosts = sorted(PLAN.hosts)
    acl = access_control(RUN, hosts, tls=False)
    assert acl["default_permission"] == "deny"
    for h in hosts:
        me = host_user(h)
        own_put = {keys.host_cmd(RUN, h), keys.host_faults(RUN, h)}
        for key in _every_key(RUN, hosts):
            assert _allowed(acl, me, "ingress", "put", key) == (key in own_put), (me, key)
            can_sub = key == keys.host_obs(RUN, h)
            assert _allowed(acl, me, "ingress", "declare_subscriber", key) == can_sub, (me, key)
            assert _allowed(acl, me, "egress", "put", key) == can_sub, (me, key)
            own_token = key == keys.host_alive(RUN, h)
            assert _allowed(acl, me, "ingress", "liveliness_token", key) == own_token
            sees = key == keys.oracle_alive(RUN)
            assert _allowed(acl, me, "egress", "liveliness_token", key) == sees
        assert not _allowed(acl, me, "ingress", "declare_subscriber", "**")
        assert not _allowed(acl, me, "ingress", "put", f"circumnav/{RUN}/host/*/cmd")
        # Its publishers must see the oracle's subscription, or they would send nothing.
        assert _allowed(acl, me, "egress", "declare_subscriber", keys.all_host_cmds(RUN))


def test_only_the_operator_gets_the_operator_keys() -> None:
    hosts = sorted(PLAN.hosts)
    acl = access_control(RUN, hosts, tls=False)
    for key in (keys.operator_status(RUN), keys.operator_faults(RUN)):
        assert _allowed(acl, OPERATOR, "egress", "put", key)
        assert _allowed(acl, OPERATOR, "ingress", "declare_subscriber", key)
        for h in hosts:
            assert not _allowed(acl, host_user(h), "egress", "put", key)
            assert not _allowed(acl, host_user(h), "ingress", "declare_subscriber", key)
    assert not _allowed(acl, OPERATOR, "ingress", "put", keys.host_cmd(RUN, 0))
    assert not _allowed(acl, "nobody", "ingress", "put", keys.host_cmd(RUN, 0))


def test_the_oracle_as_a_client_of_a_stock_zenohd_may_do_what_the_router_did() -> None:
    hosts = sorted(PLAN.hosts)
    acl = access_control(RUN, hosts, tls=False)
    for h in hosts:
        assert _allowed(acl, "oracle", "egress", "put", keys.host_cmd(RUN, h))
        assert _allowed(acl, "oracle", "ingress", "put", keys.host_obs(RUN, h))
        assert _allowed(acl, "oracle", "egress", "liveliness_token", keys.host_alive(RUN, h))
    assert _allowed(acl, "oracle", "ingress", "declare_subscriber", keys.all_host_cmds(RUN))
    assert _allowed(acl, "oracle", "ingress", "put", keys.operator_status(RUN))
    assert _allowed(acl, "oracle", "ingress", "liveliness_token", keys.oracle_alive(RUN))
    assert not _allowed(acl, "oracle", "ingress", "put", keys.host_cmd(RUN, 0))


def test_with_tls_a_subject_needs_both_the_name_and_the_certificate() -> None:
    acl = access_control(RUN, [0], tls=True)
    host = next(s for s in acl["subjects"] if s["id"] == host_user(0))
    assert host["usernames"] == [host_user(0)] and host["cert_common_names"] == [host_user(0)]


def test_the_files_and_their_modes(tmp_path: Path) -> None:
    d = make_deployment(tmp_path / "dep", PLAN)
    folder = d.folder
    secret = ["credentials.txt", "oracle.json5", "operator.json5", "oracle-client.json5"] + [
        f"host-{h}.json5" for h in PLAN.hosts
    ]
    for name in secret:
        assert stat.S_IMODE((folder / name).stat().st_mode) == 0o600, name
    router = _json5(d.oracle_config)
    assert router["mode"] == "router"
    assert router["listen"]["endpoints"] == ["tcp/10.0.0.1:7447"]
    assert router["access_control"]["enabled"] is True
    lines = (folder / "credentials.txt").read_text().splitlines()
    users = dict(line.split(":", 1) for line in lines)
    assert set(users) == {"oracle", OPERATOR, "host-0", "host-1", "host-2"}
    assert len(set(users.values())) == 5 and all(len(p) >= 20 for p in users.values())
    for h in PLAN.hosts:
        client = _json5(d.host_config(h))
        auth = client["transport"]["auth"]["usrpwd"]
        assert client["mode"] == "client" and client["connect"]["endpoints"] == [PLAN.endpoint]
        assert auth == {"user": f"host-{h}", "password": users[f"host-{h}"]}
        assert config_metadata(str(d.host_config(h))) == {"role": "host", "host": h, "run_id": RUN}
    assert read_plan(d.plan_file) == PLAN
    with pytest.raises(UserError, match="--force"):
        make_deployment(folder, PLAN)


def test_the_router_config_finds_its_dictionary_next_to_it(tmp_path: Path) -> None:
    d = make_deployment(tmp_path / "dep", PLAN)
    cfg = build_zenoh_config(TransportConfig(mode=None, config_file=str(d.oracle_config)))
    assert json.loads(cfg.get_json("mode")) == "router"  # mode=None keeps the file's
    dictionary = json.loads(cfg.get_json("transport/auth/usrpwd/dictionary_file"))
    assert dictionary == str((d.folder / "credentials.txt").resolve())


def test_tls_files(tmp_path: Path) -> None:
    plan = split_plan(RUN, "tls/10.0.0.1:7447", [(0, 1), (2, 3)], tls=True)
    d = make_deployment(tmp_path / "dep", plan)
    ca = x509.load_pem_x509_certificate((d.folder / "ca.pem").read_bytes())
    for name in ("oracle", OPERATOR, "host-0", "host-1"):
        cert = x509.load_pem_x509_certificate((d.folder / f"{name}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == name
        cert.verify_directly_issued_by(ca)
    client = _json5(d.host_config(1))["transport"]["link"]["tls"]
    import base64

    key_pem = base64.b64decode(client["connect_private_key_base64"])
    assert key_pem.startswith(b"-----BEGIN PRIVATE KEY-----")  # PKCS#8
    key = serialization.load_pem_private_key(key_pem, password=None)
    cert = x509.load_pem_x509_certificate(base64.b64decode(client["connect_certificate_base64"]))
    assert isinstance(key, ec.EllipticCurvePrivateKey)
    assert key.public_key().public_numbers() == cert.public_key().public_numbers()  # type: ignore[union-attr]
    assert client["enable_mtls"] is True
    assert not list(d.folder.glob("*.key")) and not (d.folder / "ca.key").exists()


def test_the_oracle_certificate_names_the_address_hosts_connect_to() -> None:
    ca = make_authority("t")
    for host, kind in (("10.0.0.1", x509.IPAddress), ("oracle.lab", x509.DNSName)):
        cred = issue(ca, "oracle", server_names=(host,))
        cert = x509.load_pem_x509_certificate(cred.certificate_pem)
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert [str(v) for v in names.get_values_for_type(kind)] == [host]


@pytest.mark.parametrize(
    "text, needle",
    [
        ("run_id: x\nendpoint: tcp/h:1\nhosts: {0: {robots: [0, 1]}, 1: {robots: [1]}}", "robot 1"),
        ("run_id: x\nendpoint: tcp/h:1\nhosts: {0: {robots: [0, 2]}}", "missing"),
        ("run_id: x\nendpoint: tcp/h:1\nhosts: {a: {robots: [0]}}", "host id"),
        ("run_id: x\nendpoint: tcp/h:1\nhosts: {0: {robots: []}}", "no robots"),
        ("run_id: 'a b'\nendpoint: tcp/h:1\nhosts: {0: {robots: [0]}}", "run id"),
        ("run_id: x\nendpoint: nowhere\nhosts: {0: {robots: [0]}}", "endpoint"),
        ("run_id: x\nendpoint: tcp/h:1\nhosts: {0: {robots: [0]}}\nextra: 1", "extra"),
        ("run_id: x\nhosts: {0: {robots: [0]}}", "endpoint"),
        ("[1, 2", "cannot read"),
    ],
)
def test_bad_plans_are_one_line_errors(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "plan.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        read_plan(path)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_plan_round_trip(tmp_path: Path) -> None:
    plan = DeploymentPlan(RUN, "tls/h:1", {0: (0, 1), 3: (2,)}, tls=True)
    assert read_plan(plan.write(tmp_path)) == plan
