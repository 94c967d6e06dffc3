"""A deployment's credentials and Zenoh configurations (``circumnav deploy keys``).

For a plan (:mod:`.plan`) this writes, into one folder:

* ``oracle.json5`` -- the router's configuration: the listen endpoint, the user/password
  dictionary, and access control with ``default_permission: deny`` and one subject per host;
* ``host-<k>.json5`` -- host ``k``'s client configuration: the connect endpoint, user ``host-<k>``
  and its password (and its certificate and key, with TLS);
* ``operator.json5`` -- the same for the operator (the launcher's progress bar, a live view);
* ``oracle-client.json5`` -- the oracle as a client, for a deployment whose router is a stock
  ``zenohd -c oracle.json5`` rather than the oracle process itself (docs/deploy.md);
* ``credentials.txt`` -- the dictionary, ``user:password`` per line;
* ``plan.yaml`` -- the plan;
* with TLS: ``ca.pem`` and a certificate per party (``oracle.pem``, ``host-<k>.pem``, ...).

Files holding a secret (the dictionary, every ``.json5``) are written with mode 0600. The TLS
keys live only inside the ``.json5`` files (Zenoh's ``*_base64`` settings), so that each host gets
one file; the CA's key is never written (a new deployment gets a new CA).

Zenoh enforces the rules on the traffic through the node holding them, so the oracle process is
the router and every host is a client of it (peers neither enforce rules nor fail on a bad
password). Each host may publish on its own command and fault keys, subscribe to its own reply
key, declare its own liveliness token and watch the oracle's; an egress rule lets the router send
it its own replies and nothing else. The operator gets the ``operator/**`` keys, which no host
gets.
"""

from __future__ import annotations

import base64
import json
import os
import secrets
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from circumnav.deploy.plan import FILE_NAME as PLAN_FILE
from circumnav.deploy.plan import DeploymentPlan
from circumnav.protocol import keys
from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import DEFAULT_KEEP_ALIVE, DEFAULT_LEASE_MS

OPERATOR = "operator"
ORACLE = "oracle"
#: The oracle's client configuration, for a deployment whose router is a stock zenohd.
ORACLE_CLIENT = "oracle-client.json5"
DICTIONARY = "credentials.txt"
CA_FILE = "ca.pem"
#: Every file this module writes, for the check that a folder holds nothing else of ours.
MARKER = PLAN_FILE


def host_user(host: int) -> str:
    """The user name (and certificate common name) of host ``host``."""
    return f"host-{host}"


def host_config_name(host: int) -> str:
    """The file name of host ``host``'s client configuration."""
    return f"{host_user(host)}.json5"


def _rule(rid: str, messages: list[str], flow: str, key_exprs: list[str]) -> dict[str, Any]:
    return {
        "id": rid,
        "messages": messages,
        "flows": [flow],
        "permission": "allow",
        "key_exprs": key_exprs,
    }


def _watch_oracle_rules(run: str) -> list[dict[str, Any]]:
    """Watching the oracle's liveliness token: what every client may do."""
    alive = [keys.oracle_alive(run)]
    return [
        _rule(
            "watch-oracle",
            ["declare_liveliness_subscriber", "liveliness_query"],
            "ingress",
            alive,
        ),
        _rule("see-oracle", ["liveliness_token", "reply"], "egress", alive),
    ]


def _oracle_subscriptions_rule(run: str) -> dict[str, Any]:
    """A client's publisher sends only while it knows of a matching subscriber: each host must
    see that the oracle subscribes to every host's command and fault keys (a declaration, no
    data: what the hosts publish is governed by their ingress rules)."""
    subs = [keys.all_host_cmds(run), keys.all_host_faults(run)]
    return _rule("see-oracle-subscriptions", ["declare_subscriber"], "egress", subs)


def host_rules(run: str, host: int) -> list[dict[str, Any]]:
    """Host ``host``'s own rules: its keys and nothing else."""
    h = host_user(host)
    return [
        _rule(
            f"{h}-send", ["put"], "ingress", [keys.host_cmd(run, host), keys.host_faults(run, host)]
        ),
        _rule(f"{h}-listen", ["declare_subscriber"], "ingress", [keys.host_obs(run, host)]),
        _rule(f"{h}-receive", ["put"], "egress", [keys.host_obs(run, host)]),
        _rule(f"{h}-alive", ["liveliness_token"], "ingress", [keys.host_alive(run, host)]),
    ]


def operator_rules(run: str) -> list[dict[str, Any]]:
    """The operator's rules: the ``operator/**`` keys, both ways."""
    ops = [keys.all_operator_keys(run)]
    return [
        _rule("operator-send", ["put", "declare_subscriber"], "ingress", ops),
        _rule("operator-receive", ["put", "declare_subscriber"], "egress", ops),
    ]


def oracle_client_rules(run: str) -> list[dict[str, Any]]:
    """The oracle's rules as a client of a stock zenohd (``oracle-client.json5``): what the
    oracle does itself when it is the router -- every host's and the operator's keys, the
    other way round."""
    ops = [keys.all_operator_keys(run)]
    to_oracle = [keys.all_host_cmds(run), keys.all_host_faults(run), *ops]
    from_oracle = [keys.all_host_replies(run), *ops]
    hosts_alive = [keys.all_hosts_alive(run)]
    return [
        _rule("oracle-listen", ["declare_subscriber"], "ingress", to_oracle),
        _rule("oracle-receive", ["put"], "egress", to_oracle),
        _rule("oracle-send", ["put"], "ingress", from_oracle),
        _rule("oracle-see-subscriptions", ["declare_subscriber"], "egress", from_oracle),
        _rule("oracle-alive", ["liveliness_token"], "ingress", [keys.oracle_alive(run)]),
        _rule(
            "oracle-watch-hosts",
            ["declare_liveliness_subscriber", "liveliness_query"],
            "ingress",
            hosts_alive,
        ),
        _rule("oracle-see-hosts", ["liveliness_token", "reply"], "egress", hosts_alive),
    ]


def _subject(name: str, tls: bool) -> dict[str, Any]:
    subject: dict[str, Any] = {"id": name, "usernames": [name]}
    if tls:  # both must match: the password and the certificate of the same party
        subject["cert_common_names"] = [name]
    return subject


def access_control(run: str, hosts: Iterable[int], tls: bool) -> dict[str, Any]:
    """The router's ``access_control`` section: deny by default, each party its own keys."""
    rules = [*_watch_oracle_rules(run), _oracle_subscriptions_rule(run), *operator_rules(run)]
    rules += oracle_client_rules(run)
    subjects = [_subject(OPERATOR, tls), _subject(ORACLE, tls)]
    policies = [
        {
            "id": "operator",
            "rules": [r["id"] for r in operator_rules(run)] + ["watch-oracle", "see-oracle"],
            "subjects": [OPERATOR],
        },
        {  # only when the router is a stock zenohd and the oracle one of its clients
            "id": "oracle",
            "rules": [r["id"] for r in oracle_client_rules(run)],
            "subjects": [ORACLE],
        },
    ]
    for host in hosts:
        own = host_rules(run, host)
        rules += own
        subjects.append(_subject(host_user(host), tls))
        policies.append(
            {
                "id": host_user(host),
                "rules": [r["id"] for r in own]
                + ["watch-oracle", "see-oracle", "see-oracle-subscriptions"],
                "subjects": [host_user(host)],
            }
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def _b64(pem: bytes) -> str:
    return base64.b64encode(pem).decode("ascii")


def _common(role: dict[str, Any]) -> dict[str, Any]:
    return {
        "metadata": {"circumnav": role},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }


def _link(lease: bool = True) -> dict[str, Any]:
    return {"tx": {"lease": DEFAULT_LEASE_MS, "keep_alive": DEFAULT_KEEP_ALIVE}} if lease else {}


def router_config(plan: DeploymentPlan, tls: Any = None) -> dict[str, Any]:
    """``oracle.json5``: ``tls`` is ``(ca_pem, oracle credential)`` or ``None``."""
    link = _link()
    if tls is not None:
        ca_pem, cred = tls
        link["tls"] = {
            "root_ca_certificate_base64": _b64(ca_pem),
            "listen_private_key_base64": _b64(cred.key_pem),
            "listen_certificate_base64": _b64(cred.certificate_pem),
            "enable_mtls": True,
        }
    return {
        "mode": "router",
        **_common({"role": ORACLE, "run_id": plan.run_id}),
        "listen": {"endpoints": [plan.endpoint]},
        "transport": {"auth": {"usrpwd": {"dictionary_file": DICTIONARY}}, "link": link},
        "access_control": access_control(plan.run_id, sorted(plan.hosts), plan.tls),
    }


def client_config(
    plan: DeploymentPlan, user: str, password: str, role: dict[str, Any], tls: Any = None
) -> dict[str, Any]:
    """A client's configuration (a host's, the operator's)."""
    link = _link()
    if tls is not None:
        ca_pem, cred = tls
        link["tls"] = {
            "root_ca_certificate_base64": _b64(ca_pem),
            "enable_mtls": True,
            "connect_private_key_base64": _b64(cred.key_pem),
            "connect_certificate_base64": _b64(cred.certificate_pem),
        }
    return {
        "mode": "client",
        **_common({**role, "run_id": plan.run_id}),
        "connect": {"endpoints": [plan.endpoint]},
        "transport": {"auth": {"usrpwd": {"user": user, "password": password}}, "link": link},
    }


def write_secret(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` readable by its owner only (mode 0600, also if it existed)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        os.fchmod(f.fileno(), 0o600)
        f.write(text)


def _json5(data: dict[str, Any], what: str) -> str:
    return (
        f"// {what}: written by `circumnav deploy keys`; see docs/deploy.md. Keep it secret.\n"
        + json.dumps(data, indent=2)
        + "\n"
    )


@dataclass(frozen=True)
class Deployment:
    """Where a deployment's files are."""

    folder: Path
    plan: DeploymentPlan

    @property
    def oracle_config(self) -> Path:
        """The router's configuration."""
        return self.folder / f"{ORACLE}.json5"

    @property
    def operator_config(self) -> Path:
        """The operator's client configuration."""
        return self.folder / f"{OPERATOR}.json5"

    @property
    def plan_file(self) -> Path:
        """The plan."""
        return self.folder / PLAN_FILE

    def host_config(self, host: int) -> Path:
        """Host ``host``'s client configuration."""
        return self.folder / host_config_name(host)


def make_deployment(folder: Path, plan: DeploymentPlan, *, force: bool = False) -> Deployment:
    """Write every file of ``plan``'s deployment into ``folder`` (see the module docstring).

    An existing deployment in ``folder`` is replaced only with ``force``.
    """
    from circumnav.deploy.certs import issue, make_authority

    folder.mkdir(parents=True, exist_ok=True)
    if (folder / MARKER).exists() and not force:
        raise UserError(f"{folder} holds a deployment already (give --force to replace it)")
    names = [host_user(k) for k in sorted(plan.hosts)]
    passwords = {name: secrets.token_urlsafe(18) for name in [ORACLE, OPERATOR, *names]}
    tls: dict[str, Any] = {}
    if plan.tls:
        ca = make_authority(f"circumnav {plan.run_id}")
        (folder / CA_FILE).write_bytes(ca.certificate_pem)
        host = plan.endpoint.split("/", 1)[1].rsplit(":", 1)[0]
        tls[ORACLE] = (ca.certificate_pem, issue(ca, ORACLE, server_names=(host,), client=True))
        for name in [OPERATOR, *names]:
            tls[name] = (ca.certificate_pem, issue(ca, name))
        for name, (_ca, cred) in tls.items():
            (folder / f"{name}.pem").write_bytes(cred.certificate_pem)
    write_secret(folder / DICTIONARY, "".join(f"{u}:{p}\n" for u, p in passwords.items()))
    write_secret(
        folder / f"{ORACLE}.json5", _json5(router_config(plan, tls.get(ORACLE)), "the oracle")
    )
    operator = client_config(
        plan, OPERATOR, passwords[OPERATOR], {"role": OPERATOR}, tls.get(OPERATOR)
    )
    write_secret(folder / f"{OPERATOR}.json5", _json5(operator, "the operator"))
    oracle = client_config(plan, ORACLE, passwords[ORACLE], {"role": ORACLE}, tls.get(ORACLE))
    write_secret(folder / ORACLE_CLIENT, _json5(oracle, "the oracle as a client of a zenohd"))
    for k in sorted(plan.hosts):
        name = host_user(k)
        cfg = client_config(plan, name, passwords[name], {"role": "host", "host": k}, tls.get(name))
        write_secret(folder / host_config_name(k), _json5(cfg, f"host {k}"))
    plan.write(folder)
    return Deployment(folder, plan)
