"""pneu.sweep: threads (default), any concurrent.futures executor, and a
Dask distributed LocalCluster give the metrics of the sequential runs."""

from __future__ import annotations

from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

import pytest

import pneu

CONFIGS: list[Any] = [
    ("reference-cylinder", {"plant.mass": m, "reference.amplitude": a})
    for m in (1.0, 2.0, 3.0)
    for a in (0.05, 0.1)
] + ["sync-step"]
DURATION = 0.3


def sequential() -> list[dict[str, float]]:
    out = []
    for c in CONFIGS:
        s, o = c if isinstance(c, tuple) else (c, None)
        out.append(pneu.simulate(s, o, duration=DURATION, signals=False).metrics)
    return out


class Counting(Executor):
    """Delegates to a thread pool and counts what it was given."""

    def __init__(self) -> None:
        self.inner = ThreadPoolExecutor(2)
        self.submitted = 0

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        self.submitted += 1
        return self.inner.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.inner.shutdown(wait=wait, cancel_futures=cancel_futures)


def test_threads_equal_sequential() -> None:
    want = sequential()
    got = pneu.sweep(CONFIGS, duration=DURATION, progress=False)
    assert [r.metrics for r in got] == want
    assert all(r.signals == {} for r in got)


def test_any_executor_is_used_and_results_keep_order() -> None:
    ex = Counting()
    got = pneu.sweep(CONFIGS, executor=ex, duration=DURATION, progress=True)
    ex.shutdown()
    assert ex.submitted == len(CONFIGS)
    assert [r.metrics for r in got] == sequential()


def test_files_are_sent_as_text(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(pneu.scenario_toml("reference-cylinder"))
    a, b = pneu.sweep([f, (str(f), {"plant.mass": 2.0})], duration=DURATION, progress=False, signals=True)
    assert a.metrics == pneu.simulate("reference-cylinder", duration=DURATION).metrics
    assert len(b.signals["t"]) == 300


def test_dask_local_cluster_gives_the_sequential_metrics() -> None:
    distributed = pytest.importorskip("distributed")
    want = sequential()
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        with distributed.get_task_stream(client) as stream:
            got = pneu.sweep(CONFIGS, executor=client.get_executor(), duration=DURATION, progress=False)
        # Every run went through the cluster's workers.
        ran = [t for t in stream.data if "_run_one" in str(t.get("key", ""))]
        assert len(ran) == len(CONFIGS), stream.data
        assert {t["worker"] for t in ran} <= set(client.scheduler_info()["workers"])
    assert [r.metrics for r in got] == want


def test_failures_raise_the_runs_exception() -> None:
    with pytest.raises(pneu.ConfigError) as info:
        pneu.sweep(["reference-cylinder", ("reference-cylinder", {"plant.mass": -1.0})], progress=False)
    assert info.value.key == "plant.mass"
    with pytest.raises(pneu.ScenarioNotFound):
        pneu.sweep(["no-such"], progress=False)


@pytest.mark.parametrize(
    "bad",
    [[42], [("reference-cylinder",)], [("reference-cylinder", [1, 2])], [None]],
    ids=["int", "1-tuple", "list-overrides", "none"],
)
def test_bad_configs_raise_type_error_naming_the_entry(bad: list[Any]) -> None:
    with pytest.raises(TypeError, match=r"configs\[0\]"):
        pneu.sweep(bad, progress=False)


def test_process_pool_gets_plain_picklable_tasks() -> None:
    """Processes receive the (scenario, overrides) data and send SimResults
    back by pickle: the same metrics as in this process."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    configs = CONFIGS[:3]
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        got = pneu.sweep(configs, executor=pool, duration=DURATION, progress=False, signals=True)
    assert [r.metrics for r in got] == sequential()[:3]
    assert all(len(r.signals["t"]) == 300 for r in got)
