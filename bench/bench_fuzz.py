"""Fuzz the oracle's keys during a run: random, mutated and replayed messages.

    python bench/bench_fuzz.py [--messages 100000] [--robots 10] [--obstacles 36] [--seed 3]

1. A reference run (``circumnav run``, virtual clock; the distinguishable strategy with each
   action ``--pause`` wall seconds late, so that the run outlasts the fuzzing) leaves its
   metrics and its recording.
2. The same scenario runs again while a fuzzer -- a Zenoh peer on the run's endpoint, no
   credentials (the run is not ``--secure``: only the oracle's own checks stand in the way) --
   publishes ``--messages`` hostile messages (at most ``--rate`` per second) on every host's
   command key (and on hosts that do not exist): a third random bytes and random envelopes, a
   third mutations of recorded commands (bytes flipped, fields changed: this run's id with
   guessed nonces, other robots, other seqs, joins), a third the reference run's commands
   replayed verbatim.

It reports whether the oracle survived (exit status, no unexpected error in its log), whether the
fuzzed run's metrics equal the reference's (all but the wall time, the run id and the wire
counters), and how many replays the oracle refused, from its recording (every replayed payload
must come back as ``rx-refused`` and none as an applied ``rx``). The fuzzer starts once every
robot has joined (the first status with progress): in a run without ``--secure`` anybody may join
a robot before its own host does -- that is what ``--secure`` is for (docs/deploy.md).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_runtime import machine  # noqa: E402
from circumnav.protocol import codec, keys  # noqa: E402
from circumnav.protocol import messages as m  # noqa: E402
from circumnav.protocol.envelope import encode_envelope  # noqa: E402
from circumnav.protocol.recording import read_recording  # noqa: E402

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
NOT_COMPARED = ("wall_seconds", "run_id", "wire")


def run_args(a: argparse.Namespace, out: Path) -> list[str]:
    args = ["run", "--generate", "grid", "--obstacles", str(a.obstacles), "--robots", str(a.robots)]
    args += ["--strategy", "bench.walkers:slow_distinguishable", "--param", f"pause={a.pause}"]
    args += ["--backtrack", "1", "--seed", str(a.seed)]
    return [*args, "--robots-per-process", str(a.per_process), "--out", str(out), "--quiet"]


def mutate_bytes(rng: random.Random, payload: bytes) -> bytes:
    data = bytearray(payload)
    for _ in range(rng.randint(1, 4)):
        op = rng.random()
        if op < 0.5 and data:
            data[rng.randrange(len(data))] = rng.randrange(256)
        elif op < 0.75:
            data.insert(rng.randrange(len(data) + 1), rng.randrange(256))
        elif data:
            del data[rng.randrange(len(data))]
    return bytes(data)


def mutate_fields(rng: random.Random, cmd: m.Command, run: str, robots: int) -> bytes:
    choice = rng.random()
    if choice < 0.15:  # a join, for a robot of this run or not
        return codec.encode(m.Join(rng.randrange(robots + 3), run, rng.getrandbits(63)))
    changed = dataclasses.replace(
        cmd,
        run=run if rng.random() < 0.7 else cmd.run,
        nonce=rng.getrandbits(63) if rng.random() < 0.9 else cmd.nonce,
        robot=rng.randrange(robots + 3) if rng.random() < 0.5 else cmd.robot,
        seq=max(0, cmd.seq + rng.randint(-3, 3)),
    )
    return codec.encode(changed)


class Fuzzer:
    """Builds the hostile messages from a seeded generator and the reference recording."""

    def __init__(self, seed: int, recorded: list[bytes], run: str, robots: int, hosts: int):
        self.rng = random.Random(seed)
        self.recorded = recorded
        self.commands = [codec.decode(p, m.Command) for p in recorded]
        self.run = run
        self.robots = robots
        self.hosts = hosts
        self.sent: collections.Counter[str] = collections.Counter()
        self.replays: collections.Counter[bytes] = collections.Counter()

    def key(self) -> str:
        rng = self.rng
        host = rng.randrange(self.hosts) if rng.random() < 0.9 else rng.randrange(1000)
        return keys.host_cmd(self.run, host)

    def item(self) -> tuple[str, bytes]:
        """One message: its kind and payload."""
        rng = self.rng
        kind = rng.choice(("random", "mutated", "replayed"))
        if kind == "random":
            return kind, os.urandom(rng.randrange(0, 200))
        i = rng.randrange(len(self.recorded))
        if kind == "replayed":
            return kind, self.recorded[i]
        if rng.random() < 0.5:
            return kind, mutate_bytes(rng, self.recorded[i])
        return kind, mutate_fields(rng, self.commands[i], self.run, self.robots)

    def put(self) -> tuple[str, bytes, int]:
        """One Zenoh put: (key, payload, messages in it)."""
        rng = self.rng
        roll = rng.random()
        if roll < 0.1:  # not even an envelope
            self.sent["random"] += 1
            return self.key(), os.urandom(rng.randrange(0, 300)), 1
        items = [self.item() for _ in range(rng.randint(1, 20))]
        payload = encode_envelope([p for _, p in items])
        if roll < 0.15:  # an envelope broken after it was made: one mutated message
            self.sent["mutated"] += 1
            return self.key(), mutate_bytes(rng, payload), 1
        for kind, item in items:
            self.sent[kind] += 1
            if kind == "replayed":
                self.replays[item] += 1
        return self.key(), payload, len(items)


def _wait_file(path: Path, proc: subprocess.Popen[bytes], timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            sys.exit(f"the run ended before {path} appeared")
        time.sleep(0.05)


def fuzz(a: argparse.Namespace, out: Path, recorded: list[bytes]) -> dict[str, Any]:
    """Start the fuzzed run, fuzz it, wait for it; return the fuzzer's counts."""
    import zenoh

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(CLI + run_args(a, out), env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
    _wait_file(out / "run.yaml", proc)
    time.sleep(0.2)
    config = yaml.safe_load((out / "run.yaml").read_text())
    run, endpoint = config["run_id"], config["transport"]["endpoint"]
    hosts = len(config["agents"]["processes"])
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    started = [False]

    def on_status(sample: zenoh.Sample) -> None:
        status = codec.decode(sample.payload.to_bytes(), m.Status)
        if status.actions > 0:  # the first barrier passed: every robot has joined
            started[0] = True

    session.declare_subscriber(keys.operator_status(run), on_status)
    # A publisher sends only once it knows of a matching subscriber: make sure the oracle's
    # subscription to the command keys is known here before counting anything as sent.
    probe = session.declare_publisher(keys.host_cmd(run, 0))
    while not (started[0] and probe.matching_status.matching):
        if proc.poll() is not None:
            sys.exit("the run ended before the fuzzer started")
        time.sleep(0.02)
    probe.undeclare()
    fuzzer = Fuzzer(a.seed, recorded, run, a.robots, hosts)
    block = zenoh.CongestionControl.BLOCK
    sent = puts = 0
    t0 = time.perf_counter()
    while sent < a.messages and proc.poll() is None:
        key, payload, n = fuzzer.put()
        session.put(key, payload, congestion_control=block)
        sent += n
        puts += 1
        ahead = sent / a.rate - (time.perf_counter() - t0)
        if ahead > 0:  # spread over the run rather than one burst
            time.sleep(ahead)
    fuzz_seconds = time.perf_counter() - t0
    rc = proc.wait(timeout=600)
    session.close()
    return {
        "rc": rc,
        "run_id": run,
        "sent": sent,
        "puts": puts,
        "seconds": fuzz_seconds,
        "kinds": dict(fuzzer.sent),
        "replays": fuzzer.replays,
        "finished_first": sent < a.messages,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--obstacles", type=int, default=36)
    ap.add_argument("--per-process", type=int, default=5)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--rate", type=float, default=20_000, help="messages per second at most")
    ap.add_argument(
        "--pause", type=float, default=0.05, help="wall s each action waits (a longer run)"
    )
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    out = a.out or Path(tempfile.mkdtemp(prefix="circumnav-fuzz-"))
    out.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()
    ref_dir = out / "reference"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    subprocess.run(
        CLI + run_args(a, ref_dir), env=env, cwd=ROOT, check=True, stdout=subprocess.DEVNULL
    )
    reference = json.loads((ref_dir / "metrics.json").read_text())
    recorded = [r.payload for r in read_recording(ref_dir / "recording.mcap") if r.kind == "rx"]
    fz = fuzz(a, out / "fuzzed", recorded)
    fuzzed = json.loads((out / "fuzzed" / "metrics.json").read_text())
    log = (out / "fuzzed" / "logs" / "oracle.log").read_text(errors="replace")
    records = list(read_recording(out / "fuzzed" / "recording.mcap"))
    refused = collections.Counter(r.payload for r in records if r.kind == "rx-refused")
    applied = {r.payload for r in records if r.kind == "rx"}
    replays: collections.Counter[bytes] = fz["replays"]
    replays_refused = sum(min(n, refused[p]) for p, n in replays.items())
    replays_applied = sum(n for p, n in replays.items() if p in applied)
    ref_cmp = {k: v for k, v in reference.items() if k not in NOT_COMPARED}
    fuzz_cmp = {k: v for k, v in fuzzed.items() if k not in NOT_COMPARED}
    differing = sorted(k for k in set(ref_cmp) | set(fuzz_cmp) if ref_cmp.get(k) != fuzz_cmp.get(k))
    print(f"machine: {machine()}; load average at start {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print(
        f"run: {a.robots} robots, grid {a.obstacles}, distinguishable h=1 ({a.pause} wall s "
        f"late per action), seed {a.seed}, {a.per_process} robots per agent process, virtual "
        f"clock, no --secure"
    )
    print(
        f"fuzzer: {fz['sent']:,} messages in {fz['puts']:,} puts over {fz['seconds']:.1f} s "
        f"({', '.join(f'{k} {v:,}' for k, v in sorted(fz['kinds'].items()))})"
        + ("; the run ended first" if fz["finished_first"] else "")
    )
    crashes = log.count("unexpected error")
    print(f"oracle: exit status {fz['rc']}, {crashes} unexpected errors in its log")
    print(
        f"metrics: {len(ref_cmp) - len(differing)} of {len(ref_cmp)} measures identical to the "
        f"reference run"
        + (f"; differing: {', '.join(differing)}" if differing else "")
        + f"; complete {fuzzed['complete']}, actions {fuzzed['actions']} "
        f"(reference {reference['actions']})"
    )
    total = sum(replays.values())
    print(
        f"replays: {total:,} sent, {replays_refused:,} refused (rx-refused), "
        f"{replays_applied} applied"
    )
    wire = fuzzed["wire"]
    print("wire: " + ", ".join(f"{k} {v:,}" for k, v in sorted(wire.items())))
    print(f"folder: {out}")
    ok = fz["rc"] == 0 and not crashes and not differing and replays_refused == total
    sys.exit(0 if ok and not replays_applied else 1)


if __name__ == "__main__":
    main()
