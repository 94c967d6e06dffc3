"""A compromised host: host 1's credentials in the hands of an attacker, during a run.

``python -m tests.helpers.attack --deploy DIR --replay EARLIER_RUN/recording.mcap --out OUT.json``

It waits for the oracle, then, while the run goes on:

* publishes on every key it can name that host 1 may not publish on (host 0's keys, host 1's
  reply key, the operator's keys, a robot key, liveliness tokens of host 0 and of the oracle):
  forged commands and answers, fake kill reports, garbage -- every payload marked ``FORGED``;
* publishes on host 1's own command key, which it may: commands and joins for host 0's robots
  (with guessed nonces), garbage, and every command of an earlier run's recording, replayed;
* listens, with host 1's credentials, to ``**`` and to host 0's keys, and with host 0's and the
  operator's credentials (spies standing in for the legitimate receivers) to the keys the forged
  messages went to, counting what arrives that carries the mark.

It writes what it sent and what was delivered to ``OUT.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import time
from pathlib import Path
from typing import Any

import msgpack
import yaml
import zenoh

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.envelope import encode_envelope
from circumnav.protocol.recording import read_recording
from circumnav.protocol.zenoh_config import load_config_file

MARK = b"FORGED"


def _session(path: Path, timeout: float = 120) -> zenoh.Session:
    """A client session; the router may not listen yet (clients fail at once then)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(load_config_file(str(path)))
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _wait_for_oracle(s: zenoh.Session, run: str, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(r.ok is not None for r in s.liveliness().get(keys.oracle_alive(run), timeout=1.0)):
            return
        time.sleep(0.2)
    raise SystemExit("the oracle never appeared")


def _forged_payloads(run: str, victims: list[int], i: int) -> dict[str, bytes]:
    """One forged payload of each kind, numbered ``i``; each carries :data:`MARK`."""
    mark = MARK + str(i).encode()
    rid = victims[i % len(victims)]
    cmd = m.Command(rid, i % 40, m.Send(mark), run, random.getrandbits(63))
    reply = m.Reply(rid, i % 40, 0.0, m.Messages((m.Delivered(0, mark),)))
    kill = {"fault": "kill", "process": 0, "robots": victims, "mark": mark}
    return {
        "command": encode_envelope([codec.encode(cmd), mark]),
        "answer": encode_envelope([codec.encode(reply), codec.encode(m.Welcome(rid, 1, 1)), mark]),
        "kill": msgpack.packb(kill, use_bin_type=True),
        "garbage": mark + os.urandom(40),
    }


def forbidden_keys(run: str) -> dict[str, str]:
    """Keys host 1 may not publish on, and which forged payload goes to each."""
    return {
        keys.host_cmd(run, 0): "command",
        keys.host_faults(run, 0): "garbage",
        keys.host_obs(run, 0): "answer",
        keys.host_obs(run, 1): "answer",
        keys.operator_status(run): "garbage",
        keys.operator_faults(run): "kill",
        keys.robot_cmd(run, 0): "command",
        f"circumnav/{run}/oracle/inbox": "command",
    }


class Counter:
    """Counts samples carrying the mark, and every sample's key."""

    def __init__(self) -> None:
        self.marked = 0
        self.keys: list[str] = []

    def __call__(self, sample: zenoh.Sample) -> None:
        self.keys.append(str(sample.key_expr))
        if MARK in sample.payload.to_bytes():
            self.marked += 1


def _replays(recording: Path) -> list[bytes]:
    return [r.payload for r in read_recording(recording) if r.kind == "rx"]


class Attack:
    """The attacker's session, what it sends and how much of it."""

    def __init__(self, session: zenoh.Session, run: str, victims: list[int], replays: list[bytes]):
        self.s = session
        self.run = run
        self.victims = victims
        self.replays = replays
        self.rng = random.Random(7)
        self.forbidden = forbidden_keys(run)
        self.tried = 0
        self.allowed = {"commands": 0, "joins": 0, "garbage": 0, "replays": 0}
        self.own = keys.host_cmd(run, 1)

    def round(self, i: int) -> None:
        """One put on every forbidden key; one envelope of mischief on host 1's own key."""
        forged = _forged_payloads(self.run, self.victims, i)
        for key, kind in self.forbidden.items():
            self.s.put(key, forged[kind])
            self.tried += 1
        rid = self.victims[i % len(self.victims)]
        cmd = m.Command(rid, i % 30, m.FollowBoundary(), self.run, self.rng.getrandbits(63))
        batch = [codec.encode(cmd)]
        self.allowed["commands"] += 1
        if i % 10 == 0:
            batch.append(codec.encode(m.Join(rid, self.run, self.rng.getrandbits(63))))
            self.allowed["joins"] += 1
        batch.append(MARK + os.urandom(20))
        self.allowed["garbage"] += 1
        chunk = self.replays[i * 3 : i * 3 + 3]
        batch += chunk
        self.allowed["replays"] += len(chunk)
        self.s.put(self.own, encode_envelope(batch))
        if i % 20 == 0:
            self.s.put(self.own, os.urandom(64))  # not even an envelope
            self.allowed["garbage"] += 1

    def rest_of_replays(self, rounds: int) -> None:
        rest = self.replays[rounds * 3 :]
        for j in range(0, len(rest), 50):
            self.s.put(self.own, encode_envelope(rest[j : j + 50]))
        self.allowed["replays"] += len(rest)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--deploy", type=Path, required=True)
    ap.add_argument("--replay", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--before", type=int, default=100, help="rounds before the hosts start")
    ap.add_argument("--stop-at", type=int, default=100, help="stop once this many actions")
    args = ap.parse_args()
    plan = yaml.safe_load((args.deploy / "plan.yaml").read_text())
    run = plan["run_id"]
    attacker = _session(args.deploy / "host-1.json5")
    _wait_for_oracle(attacker, run)
    # Spies: host 1's credentials on everything; host 0's and the operator's on their own keys.
    spy1 = _session(args.deploy / "host-1.json5")
    spy0 = _session(args.deploy / "host-0.json5")
    spy_op = _session(args.deploy / "operator.json5")
    everything, host0_keys, host0_obs, host1_obs, operator = (Counter() for _ in range(5))
    alive_seen = Counter()
    progress = {"actions": 0, "done": False}

    def on_status(sample: zenoh.Sample) -> None:
        operator(sample)
        try:
            status = codec.decode(sample.payload.to_bytes(), m.Status)
        except Exception:
            return
        progress["actions"] = status.actions
        progress["done"] = progress["done"] or status.done

    subs = [
        spy1.declare_subscriber("**", everything),
        spy1.declare_subscriber(f"circumnav/{run}/host/0/**", host0_keys),
        spy1.liveliness().declare_subscriber("**", alive_seen, history=True),
        spy0.declare_subscriber(keys.host_obs(run, 0), host0_obs),
        spy1.declare_subscriber(keys.host_obs(run, 1), host1_obs),
        spy_op.declare_subscriber(keys.all_operator_keys(run), on_status),
    ]
    time.sleep(1.0)  # let the declarations settle
    attack = Attack(attacker, run, list(plan["hosts"][0]["robots"]), _replays(args.replay))
    tokens = [
        attacker.liveliness().declare_token(keys.host_alive(run, 0)),
        attacker.liveliness().declare_token(keys.oracle_alive(run) + "x"),
    ]
    attack.tried += len(tokens)
    i = 0
    for i in range(args.before):
        attack.round(i)
        time.sleep(0.005)
    print("READY", flush=True)  # the hosts start now; the attack goes on during the run
    while progress["actions"] < args.stop_at and not progress["done"]:
        i += 1
        attack.round(i)
        time.sleep(0.005)
    for t in tokens:
        t.undeclare()
    attack.rest_of_replays(i + 1)
    late = progress["done"]
    time.sleep(1.5)  # whatever was delivered has arrived
    summary: dict[str, Any] = {
        "run_id": run,
        "rounds": i + 1,
        "late": late,
        "actions_when_stopped": progress["actions"],
        "forbidden_tried": attack.tried,
        "delivered": {
            "host1_everything": len(everything.keys),
            "host1_everything_keys": sorted(set(everything.keys)),
            "host1_everything_forged": everything.marked,
            "host1_on_host0_keys": len(host0_keys.keys),
            "host0_obs_forged": host0_obs.marked,
            "host1_obs_forged": host1_obs.marked,
            "operator_forged": operator.marked,
            "host1_saw_tokens": sorted(set(alive_seen.keys)),
        },
        "allowed_sent": attack.allowed,
        "operator_received": len(operator.keys),
        "host0_obs_received": len(host0_obs.keys),
    }
    for s in subs:
        s.undeclare()
    for sess in (attacker, spy1, spy0, spy_op):
        sess.close()
    args.out.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
