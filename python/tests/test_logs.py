"""pneu.read_mcap with the official mcap reader: channels, schemas, message
counts (one per tick) and the round trip of a
simulated log against the in-memory recording and the command's log."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import pneu

DROPOUT = {"faults": [{"kind": "dropout", "target": "x", "start_s": 0.1, "end_s": 0.15}]}


def assert_same_signals(a: dict[str, np.ndarray], b: pneu.McapLog | dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)  # NaN == NaN here


def test_round_trip_channels_schemas_counts(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    r = pneu.simulate("reference-cylinder", DROPOUT, duration=0.3, out=out)
    assert r.logs == [str(out)]
    log = pneu.read_mcap(out)
    numeric = ["/reference", "/measurement", "/plant", "/command", "/diagnostics", "/faults"]
    assert list(log.channels) == numeric
    assert set(log.message_counts) == {*numeric, "/fault_events"}
    # One message per channel per tick; one event per fault transition.
    for topic in numeric:
        assert log.message_counts[topic] == r.ticks == 300, topic
    assert log.message_counts["/fault_events"] == len(r.faults) == 2
    for topic in numeric:
        s = log.schemas[topic]
        assert log.schema_names[topic] == "pneu." + topic[1:]
        assert s["type"] == "object" and s["title"] == topic and s["additionalProperties"] is False
        assert s["required"][0] == "t_s"
        assert sorted(s["required"]) == sorted(s["properties"])
        # Null only where a value can be missing: the position under the
        # dropout, and the PD's diagnostics computed from it.
        nullable = sorted(k for k, p in s["properties"].items() if p["type"] == ["number", "null"])
        assert nullable == {"/measurement": ["x"], "/diagnostics": ["error", "u_unclamped"]}.get(topic, []), topic
        assert all(p["type"] in ("number", ["number", "null"]) for p in s["properties"].values())
    assert list(log.channels["/plant"]) == ["t_s", "x", "v", "p_a", "p_b"]
    assert list(log.channels["/command"]) == ["t_s", "u", "u_applied"]
    # The log holds exactly the recorded signals (null read back as NaN).
    assert_same_signals(r.signals, log)
    assert np.isnan(log["measurement.x"]).sum() == 50
    # Events: the summary's fault records.
    assert [e[2] for e in log.events] == r.faults
    assert [e[1] for e in log.events] == [f["t_s"] for f in r.faults]
    meta = log.metadata["pneu.scenario"]
    assert meta["scenario"] == "reference-cylinder" and meta["ticks"] == "300"
    assert log.library.startswith("pneu-sim ")


def test_a_log_of_the_command_reads_back_like_simulate(pneu_sim_bin: Path, tmp_path: Path) -> None:
    out = tmp_path / "cli.mcap"
    summary = tmp_path / "s.json"
    p = subprocess.run(
        [str(pneu_sim_bin), "run", "sync-step", "--duration", "0.4", "--out", str(out), "--summary", str(summary)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    ticks = json.loads(summary.read_text())["ticks"]
    log = pneu.read_mcap(out)
    assert ticks == 400
    assert all(n == ticks for n in log.message_counts.values()), log.message_counts
    r = pneu.simulate("sync-step", duration=0.4)
    assert_same_signals(r.signals, log)


def test_multi_case_logs_are_one_file_per_case_named_like_the_command(tmp_path: Path) -> None:
    out = tmp_path / "soft.mcap"
    r = pneu.simulate("soft-rotary", duration=0.02, out=out)
    assert r.logs == [str(tmp_path / f"soft.{c}.mcap") for c in r.cases]
    for case, path in zip(r.cases, r.logs):
        assert_same_signals(r.case(case), pneu.read_mcap(path))


def test_read_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        pneu.read_mcap(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(pneu.LogError) as info:
        pneu.read_mcap(junk)
    assert "junk.mcap" in str(info.value)
    assert isinstance(info.value, OSError)
