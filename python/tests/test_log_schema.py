"""Every message of the built-in scenarios' logs matches its channel's own
JSON Schema, as the ``jsonschema`` package validates Draft 2020-12, and each
schema is valid Draft 2020-12. The Rust test ``tests/log_schema.rs`` of
pneu-sim covers every fault of the fault matrix; here the logs are written
through :func:`pneu.simulate` and read as a user's tools read them: every
built-in scenario (each soft-rotary case), and reference-cylinder and
sync-step with a NaN burst and a permanent dropout on the position."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
from mcap.reader import make_reader

import pneu

DRAFT_2020_12 = "https://json-schema.org/draft/2020-12/schema"


def _validate(path: Path, nulls: set[str]) -> int:
    """Validates every message of the log at `path`; returns the count and
    adds the `topic.field` names seen null to `nulls`."""
    validators: dict[int, jsonschema.Draft202012Validator] = {}
    count = 0
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.id not in validators:
                assert schema is not None and schema.encoding == "jsonschema"
                s = json.loads(schema.data)
                assert s["$schema"] == DRAFT_2020_12
                jsonschema.Draft202012Validator.check_schema(s)
                validators[channel.id] = jsonschema.Draft202012Validator(s)
            msg = json.loads(message.data)
            errors = list(validators[channel.id].iter_errors(msg))
            assert not errors, (path.name, channel.topic, msg["t_s"], errors[0].message)
            nulls.update(f"{channel.topic}.{k}" for k, v in msg.items() if v is None)
            count += 1
    return count


def _faults(target: str) -> list[dict[str, Any]]:
    return [
        {"kind": "nan", "target": target, "start_s": 0.05, "end_s": 0.1, "cause": "NaN burst"},
        {"kind": "dropout", "target": target, "start_s": 0.15, "cause": "lost sensor"},
    ]


def test_builtin_logs_match_their_channel_schemas(tmp_path: Path) -> None:
    for name in pneu.scenarios():
        pneu.simulate(name, duration=0.3, out=tmp_path / f"{name}.mcap", signals=False)
    for name, target in [("reference-cylinder", "x"), ("sync-step", "cyl1_x")]:
        out = tmp_path / f"{name}.faults.mcap"
        pneu.simulate(name, {"faults": _faults(target)}, duration=0.3, out=out, signals=False)
    logs = sorted(tmp_path.glob("*.mcap"))
    # Eight soft-rotary cases, one log each.
    assert len(logs) == len(pneu.scenarios()) - 1 + 8 + 2
    nulls: set[str] = set()
    count = sum(_validate(p, nulls) for p in logs)
    assert count > 0
    # The nullable fields are exercised: the 30 Hz ToF between samples, the
    # faulted position, and the diagnostics computed from a lost reading.
    for field in ["/measurement.tof", "/measurement.x", "/measurement.cyl1_x",
                  "/diagnostics.error", "/diagnostics.e_s", "/fault_events.end_s"]:
        assert field in nulls, sorted(nulls)
