"""The executor on a real local Dask cluster (no mocks): the same metrics whatever the number of
workers, disjoint cores per worker, and a killed worker's task retried or reported."""

import json
import os

import pytest

from helpers import task_affinity, task_die, task_die_once, task_raise, task_square
from radiosity.comparisons.executor import Executor, Task, usable_cores
from radiosity.comparisons.harness import compare
from radiosity.comparisons.variants import Variant
from radiosity.scene.format import load_scene


def test_killed_worker_task_is_retried_or_reported(tmp_path):
    """A task whose worker dies once succeeds on the retry, beside tasks that run normally; a
    task's own exception is its error while the others complete, with their values in the tasks'
    order; a task that kills every worker it runs on is reported as failed after its retries, the
    worker's death named."""
    with Executor(workers=2, retries=1) as ex:
        once = [Task("die-once", task_die_once, (str(tmp_path / "marker"),), cost=4.0)]
        once += [Task(f"sq{i}", task_square, (i,)) for i in range(4)]
        out = ex.run(once, progress=False)
        assert all(o.ok for o in out), [o.error for o in out]
        assert (tmp_path / "marker").exists() and [o.value for o in out[1:]] == [0, 1, 4, 9]
        tasks = [Task("raises", task_raise, cost=3.0)] + [Task(f"sq{i}", task_square, (i,)) for i in range(6)]
        out = ex.run(tasks, progress=False)
        assert [o.key for o in out] == [t.key for t in tasks]
        assert not out[0].ok and not out[0].worker_died and out[0].error == "ValueError: a task's own error"
        assert [o.value for o in out[1:]] == [i * i for i in range(6)]
        (dead,) = ex.run([Task("die-always", task_die)], progress=False)
    assert not dead.ok and dead.worker_died
    assert "died" in dead.error and "2 tries" in dead.error


def test_workers_get_disjoint_cores():
    """Two workers on this machine get a core each, disjoint (each task runs on its worker's
    set only); a task's cores do not depend on the number of workers."""
    n = min(2, usable_cores())
    with Executor(workers=n) as ex:
        sets = [tuple(c) for _, c, shared in ex.placement.values()]
        assert not any(shared for *_, shared in ex.placement.values())
        out = ex.run([Task(f"a{i}", task_affinity) for i in range(8)], progress=False)
    assert len(sets) == n and all(len(c) == 1 for c in sets)
    flat = [c for s in sets for c in s]
    assert len(flat) == len(set(flat))  # disjoint
    assert set(flat) <= set(os.sched_getaffinity(0))
    assert all(tuple(o.value) in sets for o in out)
    assert all(o.cores == 1 for o in out)
    with Executor(workers=1) as ex:
        (o,) = ex.run([Task("one", task_affinity)], progress=False)
        assert o.cores == 1 and len(o.value) == 1
        if usable_cores() > 1:
            assert f"({usable_cores() - 1} of its cores idle)" in ex.describe()


def test_cores_are_split_by_the_rule_stated():
    """``split_cores``: K cores per worker in order, an even split without K, every worker on all
    cores (shared) when the machine has too few."""
    from radiosity.comparisons.executor import split_cores

    assert split_cores([3, 1, 2, 0], 2, 1) == [([0], False), ([1], False)]
    assert split_cores([0, 1, 2, 3], 2, 2) == [([0, 1], False), ([2, 3], False)]
    assert split_cores([0, 1, 2], 2) == [([0], False), ([1, 2], False)]
    assert split_cores([0, 1], 3) == [([0, 1], True)] * 3
    assert split_cores([0, 1], 1, 3) == [([0, 1], True)]
    with pytest.raises(ValueError, match="1 or more"):
        Executor(workers=1, cores_per_worker=0)


def _metrics(data):
    recs = {r["name"]: r for r in data["variants"]}
    out = {}
    for name, r in recs.items():
        assert r["status"] == "ok", r.get("error")
        out[name] = (r["metrics"], r["mesh"], [{k: v for k, v in p.items() if k != "time_s"} for p in r["sweep"]])
    for key in ("path_tracing", "path_tracing_denoised"):
        out[key] = [{k: v for k, v in p.items() if k not in ("seconds", "render_s", "denoise_s")}
                    for p in data[key]["points"]]
    return json.loads(json.dumps(out, sort_keys=True))


def test_metrics_are_the_same_with_one_and_two_workers(tmp_path, tiny):
    """Every variant's metrics, mesh figures and error-curve points, and every path-traced point
    (plain and denoised), are identical whether one worker ran everything on all the cores or two
    workers shared the tasks on one core each (the small room of the command tests, its box's
    shadow meshed by exact-dm; two seeds, for the seeds' tasks)."""
    from radiosity.references.render import load_user_reference

    s = load_scene(tiny[0])
    ref = load_user_reference(s, tiny[1])
    variants = [Variant("coarse", "uniform", solver={"bf_eps": 3e-3}),
                Variant("dm", "exact-dm", solver={"bf_eps": 3e-3})]
    runs = {}
    for n in (1, 2):
        with Executor(workers=n, cores_per_worker=usable_cores() if n == 1 else None) as ex:
            runs[n] = compare(s, variants, tmp_path / f"w{n}", pt_spp=(1, 4), sweep=(3.0,), breakdown="none",
                              executor=ex, log=lambda *a: None, progress=False, reference=ref, seeds=(0, 1))
        assert runs[n]["executor"]["workers"] == n
    assert _metrics(runs[1]) == _metrics(runs[2])
    assert (tmp_path / "w2" / "report.html").exists() and (tmp_path / "w2" / "variants" / "dm" / "image.exr").exists()


def test_a_comparison_whose_workers_run_out_of_memory_still_writes_its_report(tmp_path):
    """Workers with a memory limit below what a solve needs are stopped by their nanny; every task
    is then a failed row of the report, which is still written whole."""
    s = load_scene("triangle-occluder")
    with Executor(workers=1, memory_limit="200MB", retries=0) as ex:
        data = compare(s, [Variant("uniform", "uniform")], tmp_path, pt_spp=(1, 2), breakdown="none", sweep=(),
                       executor=ex, log=lambda *a: None, progress=False, denoise=False)
    rec = data["variants"][0]
    assert rec["status"] == "failed" and "died" in rec["error"]
    saved = json.loads((tmp_path / "report.json").read_text())
    assert saved["variants"][0]["status"] == "failed"
    assert saved["path_tracing"] is None and "died" in saved["path_tracing_error"]
    assert (tmp_path / "report.html").exists()


def test_both_workers_and_scheduler_is_refused():
    with pytest.raises(ValueError, match="not both"):
        Executor(workers=2, scheduler="tcp://127.0.0.1:1")


def test_an_existing_cluster_is_used_by_its_address():
    """``--scheduler ADDRESS``: the executor connects to a running scheduler (here one started
    beside the test, as ``dask scheduler`` and ``dask worker`` would), places its workers on
    disjoint cores and runs the tasks there; an address with nothing behind it is a named error."""
    from distributed import LocalCluster

    from radiosity.comparisons.executor import ExecutorError

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Executor(scheduler=cluster.scheduler_address) as ex:
            assert len(ex.placement) == 2 and ex.describe().startswith(f"Dask cluster at {cluster.scheduler_address}")
            out = ex.run([Task(f"sq{i}", task_square, (i,)) for i in range(4)], progress=False)
    assert [o.value for o in out] == [0, 1, 4, 9] and all(o.ok for o in out)
    with pytest.raises(ExecutorError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        Executor(scheduler="tcp://127.0.0.1:9", connect_timeout=2).__enter__()
