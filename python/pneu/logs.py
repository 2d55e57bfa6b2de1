"""Reading the simulator's MCAP logs with the official ``mcap`` reader.

``read_mcap(path)`` decodes every JSON message of a log written by
``pneu-sim run`` or ``pneu.simulate(out=...)`` into numpy arrays: the
result is a mapping with the same names as ``SimResult.signals`` (``"t"``,
``"plant.x"``, ``"command.u_applied"``, ...), so a log read back equals the
recorded run, and it also keeps the per-channel view, the JSON schemas, the
message counts, the event messages and the metadata.
"""

from __future__ import annotations

import json
import mmap
import os
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._pneu import LogError

__all__ = ["McapLog", "read_mcap"]

FloatArray = npt.NDArray[np.float64]


def _column_name(topic: str, name: str) -> str:
    t = topic.lstrip("/").replace("/", ".")
    return f"{t}.{name}" if t else name


@dataclass
class McapLog(Mapping[str, FloatArray]):
    """A decoded log. As a mapping: the flat signals (``"t"`` and
    ``"<channel>.<field>"``, as ``SimResult.signals``).

    Attributes:
        channels: per numeric topic (``"/plant"``), its fields as arrays,
            ``"t_s"`` included, in the order written.
        schemas: per topic, the channel's JSON Schema (decoded).
        schema_names: per topic, the schema's name (``"pneu.plant"``).
        message_counts: messages per topic.
        events: messages of non-numeric channels (``/fault_events``), as
            ``(topic, t_s, message)``.
        metadata: metadata records by name (``"pneu.scenario"`` has the
            scenario name, seed, ticks and full TOML).
        library: the writer's library string (``"pneu-sim 0.1.0"``).
    """

    signals: dict[str, FloatArray]
    channels: dict[str, dict[str, FloatArray]] = field(default_factory=dict)
    schemas: dict[str, dict[str, Any]] = field(default_factory=dict)
    schema_names: dict[str, str] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    events: list[tuple[str, float, Any]] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    library: str = ""

    def __getitem__(self, key: str) -> FloatArray:
        return self.signals[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return len(self.signals)


def _numeric_fields(schema: Mapping[str, Any]) -> list[str] | None:
    """The fields of a numeric pneu channel (every property a number, or a
    number or null, and a ``t_s``), in the writer's order (the schema's
    ``required`` list; the ``properties`` object may come back sorted), or
    None for an event channel."""
    props = schema.get("properties")
    if not isinstance(props, dict) or "t_s" not in props:
        return None
    numeric = ("number", ["number", "null"])
    if not all(isinstance(p, dict) and p.get("type") in numeric for p in props.values()):
        return None
    required = schema.get("required")
    if isinstance(required, list) and sorted(required) == sorted(props):
        return [str(r) for r in required]
    return list(props)


def read_mcap(path: str | os.PathLike[str]) -> McapLog:
    """Reads an MCAP log of the simulator into numpy arrays (needs ``mcap``).

    Numeric channels (every schema property a number) become one float64
    array per field (``null``, written for NaN, reads back as NaN); the flat
    mapping has ``"t"`` (the first numeric channel's ``t_s``) and
    ``"<topic without slash>.<field>"``; a channel whose times differ from
    the first one's also gets ``"<topic>.t_s"``. Other JSON channels are
    returned as ``events``.

    The whole file is read and checked: every chunk's CRC, the data
    section's and the summary's CRCs, the footer and the closing magic, and
    the message count of every channel against the summary's statistics; a
    log that fails any check is refused, so a damaged or cut log never
    reads back with rows missing.

    Raises ``FileNotFoundError`` for a missing file, ``pneu.LogError`` for
    anything else that is not a complete, intact MCAP log of JSON messages
    (whatever the damage: a cut file, a flipped byte, a record of a wrong
    length, a message that is not a JSON object); the parser's own error is
    its ``__cause__``.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> r = pneu.simulate("reference-cylinder", duration=0.02, out=d / "run.mcap")
    >>> log = pneu.read_mcap(d / "run.mcap")
    >>> log.message_counts["/plant"], bool((log["plant.x"] == r.signals["plant.x"]).all())
    (20, True)
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a str or os.PathLike, got `{type(path).__name__}`")
    p = os.fspath(path)
    if not isinstance(p, str):
        raise TypeError(f"`path` must be a text path, got `{type(p).__name__}`")
    if "\0" in p:
        raise ValueError(f"`path` holds a NUL character: {p!r}")
    with open(p, "rb") as f:
        try:
            size = os.fstat(f.fileno()).st_size
            if size < 2 * len(_MAGIC):
                raise LogError(f"{p}: {size} bytes, too short for an MCAP log")
            # A memory map: a corrupt record length reads past the end
            # instead of allocating that many bytes.
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
                return _decode(p, data, size)
        except LogError:
            raise
        except Exception as e:  # every parser failure is a damaged log
            raise LogError(f"{p}: not a readable MCAP log ({type(e).__name__}: {e})") from e


_MAGIC = b"\x89MCAP0\r\n"
#: Footer record: opcode (1) + length (8) + summary start (8) + summary
#: offset start (8) + summary CRC (4), then the closing magic.
_FOOTER_CRC_END = len(_MAGIC) + 4


def _decode(p: str, data: mmap.mmap, size: int) -> McapLog:
    """Decodes the mapped log ``data`` of ``size`` bytes (see ``read_mcap``)."""
    from mcap.records import Channel, DataEnd, Footer, Header, Message, Metadata, Schema, Statistics
    from mcap.stream_reader import StreamReader

    if data[size - len(_MAGIC) :] != _MAGIC:
        raise LogError(f"{p}: does not end with the MCAP magic (the file is cut short or damaged)")
    reader = StreamReader(data, validate_crcs=True, record_size_limit=size)  # type: ignore[arg-type]
    rows: dict[str, list[list[float]]] = {}
    fields: dict[str, list[str]] = {}
    log = McapLog(signals={})
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    counts: dict[int, int] = {}
    header_seen = data_end = False
    stats = footer = None
    for rec in reader.records:
        if not header_seen:
            if not isinstance(rec, Header):
                raise LogError(f"{p}: does not start with an MCAP header")
            header_seen = True
            log.library = rec.library
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            if rec.schema_id != 0 and rec.schema_id not in schemas:
                raise LogError(f"{p}: channel {rec.topic} refers to a missing schema {rec.schema_id}")
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            channel = channels.get(rec.channel_id)
            if channel is None:
                raise LogError(f"{p}: a message on channel {rec.channel_id}, which was never defined")
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
            _add_message(p, log, rows, fields, schemas.get(channel.schema_id), channel, rec)
        elif isinstance(rec, Metadata):
            log.metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, DataEnd):
            data_end = True
        elif isinstance(rec, Statistics):
            stats = rec
        elif isinstance(rec, Footer):
            footer = rec
    if footer is None or not data_end:
        raise LogError(f"{p}: the log is incomplete (no data end or footer record)")
    if footer.summary_start == 0 or stats is None:
        raise LogError(f"{p}: the log has no summary statistics, so it cannot be checked for missing messages")
    if footer.summary_crc != 0:
        crc = zlib.crc32(data[footer.summary_start : size - _FOOTER_CRC_END])
        if crc != footer.summary_crc:
            raise LogError(f"{p}: the summary section is damaged (CRC {crc:#010x}, footer says {footer.summary_crc:#010x})")
    total = sum(counts.values())
    if total != stats.message_count:
        raise LogError(f"{p}: {total} messages read but the summary counts {stats.message_count} (the log is damaged)")
    for cid, n in stats.channel_message_counts.items():
        if counts.get(cid, 0) != n:
            topic = channels[cid].topic if cid in channels else f"channel {cid}"
            raise LogError(f"{p}: {counts.get(cid, 0)} messages on {topic} but the summary counts {n} (the log is damaged)")
    _assemble(log, rows, fields)
    return log


def _add_message(
    p: str,
    log: McapLog,
    rows: dict[str, list[list[float]]],
    fields: dict[str, list[str]],
    schema: Any,
    channel: Any,
    message: Any,
) -> None:
    """Decodes one message into ``rows`` (numeric channel) or ``log.events``."""
    topic = channel.topic
    if channel.message_encoding != "json":
        raise LogError(f"{p}: channel {topic} has message encoding {channel.message_encoding!r}, not json")
    if topic not in log.schemas:
        sch: Any = {}
        if schema is not None and schema.encoding == "jsonschema":
            sch = json.loads(schema.data)
            if not isinstance(sch, dict):
                raise LogError(f"{p}: the schema of {topic} is not a JSON object")
            log.schema_names[topic] = schema.name
        log.schemas[topic] = sch
        numeric = _numeric_fields(sch)
        if numeric is not None:
            fields[topic] = numeric
            rows[topic] = []
        log.message_counts[topic] = 0
    log.message_counts[topic] += 1
    value = json.loads(message.data)
    if topic in fields:
        if not isinstance(value, dict):
            raise LogError(f"{p}: a message on {topic} is not a JSON object")
        rows[topic].append([_num(value.get(k)) for k in fields[topic]])
    else:
        log.events.append((topic, message.log_time / 1e9, value))


def _assemble(log: McapLog, rows: dict[str, list[list[float]]], fields: dict[str, list[str]]) -> None:
    """The per-channel columns and the flat signals of ``log``."""
    t0: FloatArray | None = None
    for topic, names in fields.items():
        data = np.array(rows[topic], dtype=np.float64).reshape(-1, len(names))
        cols = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}
        log.channels[topic] = cols
        t = cols["t_s"]
        if t0 is None:
            t0 = t
            log.signals["t"] = t
        elif not np.array_equal(t, t0):
            log.signals[_column_name(topic, "t_s")] = t
        for n, c in cols.items():
            if n != "t_s":
                log.signals[_column_name(topic, n)] = c


def _num(x: Any) -> float:
    if x is None:
        return float("nan")
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise LogError(f"a numeric field holds {x!r}")
    return float(x)
