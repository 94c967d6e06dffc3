"""``circumnav log``: look inside a run's MCAP recording.

``circumnav log dump FILE`` prints one JSON object per recorded message::

    {"vtime": 1.5, "wall": 1718000000.1, "kind": "rx", "key": "circumnav/run/robot/3/cmd",
     "message": {"type": "Command", "robot": 3, ...}}

Payloads are decoded with the codec; ``event`` and ``fault`` entries that are not wire messages
are shown as the msgpack dicts they are; anything else is shown as ``{"raw_hex": ...}``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import msgpack
import typer

from circumnav.protocol import codec, keys
from circumnav.protocol.errors import DecodeError, UserError
from circumnav.protocol.recording import KINDS, Record, read_recording

app = typer.Typer(help="Inspect run recordings (MCAP).", no_args_is_help=True, add_completion=False)

_DICT_KINDS = frozenset({"event", "fault"})


@app.callback()
def _group() -> None:
    """Inspect run recordings (MCAP)."""
    # A callback keeps `dump` a sub-command: with a single command, Typer would otherwise make
    # the app *be* that command, and `circumnav log dump FILE` would not parse.


def _plain(value: Any) -> Any:
    """msgpack-decoded data made JSON-friendly (bytes become hex, like codec.to_jsonable)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return {"hex": bytes(value).hex()}
    return value


def decode_payload(record: Record) -> Any:
    """The JSON view of a record's payload (see the module docstring)."""
    try:
        return codec.to_jsonable(codec.decode(record.payload))
    except DecodeError:
        pass
    if record.kind in _DICT_KINDS:
        try:
            data = msgpack.unpackb(record.payload, raw=False, strict_map_key=False)
        except Exception:  # msgpack raises several unrelated types on garbage
            data = None
        if isinstance(data, dict):
            return _plain(data)
    return {"raw_hex": record.payload.hex()}


def _record_robot(record: Record, message: Any) -> int | None:
    robot = keys.robot_of_key(record.key)
    if robot is None and isinstance(message, dict):
        value = message.get("robot")
        if isinstance(value, int) and not isinstance(value, bool):
            robot = value
    return robot


def _parse_kinds(kind: str | None) -> frozenset[str] | None:
    if kind is None:
        return None
    wanted = frozenset(k.strip() for k in kind.split(",") if k.strip())
    unknown = sorted(wanted - KINDS.keys())
    if unknown or not wanted:
        raise UserError(
            f"--kind {kind!r}: unknown kind {', '.join(unknown) or '(none)'}; "
            f"choose from {', '.join(KINDS)}"
        )
    return wanted


@app.command()
def dump(
    file: Annotated[Path, typer.Argument(help="The recording (.mcap) to print.")],
    kind: Annotated[
        str | None, typer.Option(help="Only these kinds, comma-separated (e.g. rx,tx).")
    ] = None,
    robot: Annotated[int | None, typer.Option(help="Only messages of this robot.")] = None,
) -> None:
    """Print a recording as JSON lines, in file order."""
    kinds = _parse_kinds(kind)
    damage: list[str] = []
    for record in read_recording(file, on_damage=damage.append):
        if kinds is not None and record.kind not in kinds:
            continue
        message = decode_payload(record)
        if robot is not None and _record_robot(record, message) != robot:
            continue
        line = {
            "vtime": record.vtime,
            "wall": record.wall,
            "kind": record.kind,
            "key": record.key,
            "message": message,
        }
        typer.echo(json.dumps(line, separators=(",", ":")))
    for what in damage:
        # Stderr, so that stdout stays valid JSON lines.
        typer.echo(f"circumnav: warning: {what}", err=True)
