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
import os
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

    Raises ``FileNotFoundError`` for a missing file, ``pneu.LogError`` for a
    file that is not a readable MCAP log or has non-JSON messages.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> r = pneu.simulate("reference-cylinder", duration=0.02, out=d / "run.mcap")
    >>> log = pneu.read_mcap(d / "run.mcap")
    >>> log.message_counts["/plant"], bool((log["plant.x"] == r.signals["plant.x"]).all())
    (20, True)
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    p = os.fspath(path)
    rows: dict[str, list[list[float]]] = {}
    fields: dict[str, list[str]] = {}
    log = McapLog(signals={})
    with open(p, "rb") as f:
        try:
            reader = make_reader(f)
            header = reader.get_header()
            log.library = header.library
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                topic = channel.topic
                if channel.message_encoding != "json":
                    raise LogError(f"{p}: channel {topic} has message encoding {channel.message_encoding!r}, not json")
                if topic not in log.schemas:
                    sch: dict[str, Any] = {}
                    if schema is not None and schema.encoding == "jsonschema":
                        sch = json.loads(schema.data)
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
                    rows[topic].append([_num(value.get(k)) for k in fields[topic]])
                else:
                    log.events.append((topic, message.log_time / 1e9, value))
            for rec in reader.iter_metadata():
                log.metadata[rec.name] = dict(rec.metadata)
        except McapError as e:
            raise LogError(f"{p}: not a readable MCAP log: {e}") from e
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise LogError(f"{p}: a message is not JSON: {e}") from e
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
    return log


def _num(x: Any) -> float:
    if x is None:
        return float("nan")
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise LogError(f"a numeric field holds {x!r}")
    return float(x)
