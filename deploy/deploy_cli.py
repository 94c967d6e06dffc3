"""``circumnav deploy keys``: credentials, access control and a plan for a run across machines."""

from __future__ import annotations

import secrets
from pathlib import Path
from typing import Annotated

import typer

from circumnav.protocol.errors import UserError

app = typer.Typer(
    help="Deploy a run across machines: credentials, access control, TLS.",
    no_args_is_help=True,
)

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def deployment_endpoint(endpoint: str, tls: bool) -> tuple[str, bool]:
    """The endpoint hosts connect to, and whether it is TLS: ``tcp/HOST:PORT`` (with ``tls``:
    ``tls/HOST:PORT``) or ``tls/HOST:PORT``; HOST must be an address hosts can reach."""
    from circumnav.protocol.zenoh_config import check_endpoint

    check_endpoint(endpoint)
    proto, _, address = endpoint.partition("/")
    if proto not in ("tcp", "tls") or "?" in address or "#" in address:
        raise UserError(f"--endpoint {endpoint!r} must be tcp/HOST:PORT or tls/HOST:PORT")
    host = address.rsplit(":", 1)[0]
    if host in ("0.0.0.0", "[::]", "::"):
        raise UserError(
            f"--endpoint {endpoint!r}: give the address the hosts connect to, not {host}"
        )
    tls = tls or proto == "tls"
    return (f"tls/{address}" if tls else endpoint), tls


@app.command("keys")
def keys_cmd(
    hosts: Annotated[int, typer.Option("--hosts", help="Agent processes (hosts).", min=1)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder to write the files into.")],
    robots: Annotated[
        int | None,
        typer.Option("--robots", help="Robots, split evenly over the hosts (default 10).", min=1),
    ] = None,
    endpoint: Annotated[
        str, typer.Option("--endpoint", help="Where the hosts reach the oracle: tcp/HOST:PORT.")
    ] = DEFAULT_ENDPOINT,
    tls: Annotated[
        bool, typer.Option("--tls", help="Mutual TLS: a CA and a certificate per party.")
    ] = False,
    run_id: Annotated[
        str | None, typer.Option("--run-id", help="The run's id (default: a random one).")
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace a deployment already in --out.")
    ] = False,
) -> None:
    """Write DIR/oracle.json5 (the router), DIR/host-<k>.json5 (one client per host),
    DIR/operator.json5, DIR/credentials.txt (mode 0600) and DIR/plan.yaml; with --tls also
    DIR/ca.pem and a certificate per party."""
    from circumnav.deploy.credentials import make_deployment
    from circumnav.deploy.plan import split_plan
    from circumnav.protocol import keys

    n = robots if robots is not None else 10
    if n < hosts:
        raise UserError(f"--robots {n} is fewer than --hosts {hosts}: every host needs a robot")
    run = keys.check_run_id(run_id) if run_id is not None else f"run-{secrets.token_hex(4)}"
    where, use_tls = deployment_endpoint(endpoint, tls)
    base, extra = divmod(n, hosts)  # 10 robots on 4 hosts: 3, 3, 2, 2
    sizes = [base + (1 if k < extra else 0) for k in range(hosts)]
    starts = [sum(sizes[:k]) for k in range(hosts)]
    ranges = [(a, a + size - 1) for a, size in zip(starts, sizes, strict=True)]
    plan = split_plan(run, where, ranges, use_tls)
    deployment = make_deployment(out, plan, force=force)
    typer.echo(f"run {run}: {n} robots on {hosts} hosts, oracle at {where}")
    typer.echo(
        f"  oracle:   circumnav oracle --zenoh-config {deployment.oracle_config} "
        f"--plan {deployment.plan_file} --map ... --strategy ..."
    )
    for k in sorted(plan.hosts):
        ids = plan.hosts[k]
        typer.echo(
            f"  host {k}:   circumnav agents --zenoh-config {deployment.host_config(k)} "
            f"--ids {ids[0]}-{ids[-1]} --strategy ..."
        )
    typer.echo("Every .json5 file and credentials.txt is a secret (mode 0600); see docs/deploy.md.")
