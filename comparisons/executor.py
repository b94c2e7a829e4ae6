"""The executor every comparison runs through: tasks on a Dask (``dask.distributed``) cluster.

A comparison is a list of :class:`Task`; :meth:`Executor.run` runs them on the cluster's workers
and returns one :class:`Outcome` per task, in the tasks' order, whatever the order they finished
in. ``Executor(workers=N)`` starts a local cluster of N worker processes (default: the usable
cores); ``Executor(scheduler="tcp://host:8786")`` uses an existing cluster (``dask scheduler``,
then ``dask worker tcp://host:8786`` on each machine); ``Executor(workers=0)`` runs the tasks in
this process, one after another, with no cluster (for debugging and profiling).

**Timings.** Tasks that share a machine must not slow each other down, or a variant that ran
beside another would look slow. So each worker process gets a set of cores of its own, disjoint
from the other workers' on its machine (``os.sched_setaffinity`` on every thread of the worker,
Dr.Jit's thread pool sized to the set, as many BLAS threads), and a worker runs one task at a
time. A task is timed by the wall clock on its own cores; :attr:`Outcome.cores` says how many. A
local cluster gives each worker ``cores_per_worker`` cores (default 1, and as many workers as the
machine has usable cores), so a task's time does not depend on how many workers there are: with
one worker or with two, a path-tracing render and a variant each run on one core, and the report's
equal-time speed-ups are the same (``--workers 1`` on two cores leaves one idle; ``--cores-per-worker
2`` gives it both). Workers of a cluster of one's own split each machine's cores evenly, unless
``cores_per_worker`` is given. The report states the cores per task. A machine with fewer cores
than its workers ask for cannot be split; its workers share all its cores and their outcomes say
``shared=True``.

**Faults.** An exception inside a task is its outcome's ``error``. A worker that dies (killed,
crashed, or stopped by the nanny for exceeding its memory limit) has its task retried on another
worker, ``retries`` times (default 2) for a local cluster (the scheduler's ``allowed-failures``; an external
scheduler uses its own setting); after that the outcome reports the death, and every other task
still completes.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable

#: worker deaths a task survives on a local cluster before it is reported as failed
DEFAULT_RETRIES = 2
#: the Dask resource of which each worker has one and each task takes one (``dask worker ...
#: --resources radiosity_slot=1`` on a cluster of one's own), so that the scheduler never gives a
#: worker a second task, not even while re-placing the tasks of a worker that died
SLOT = "radiosity_slot"


class ExecutorError(RuntimeError):
    """The cluster cannot be started or reached."""


@dataclass
class Task:
    """One unit of work: ``fn(*args, **kwargs)`` on some worker.

    ``fn`` must be importable by the workers (a module-level function); ``args`` may hold
    futures from :meth:`Executor.share`. ``cost`` is an estimate in seconds: the most costly
    tasks start first, so that a long one does not start last and leave the other workers idle.
    """

    key: str
    fn: Callable
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    cost: float = 1.0


@dataclass
class Outcome:
    """What became of a :class:`Task`."""

    key: str
    ok: bool
    value: Any = None
    error: str | None = None
    traceback: str | None = None
    host: str | None = None
    cores: int | None = None  #: cores the task ran on (its worker's set)
    shared: bool = False  #: whether those cores were shared with other workers
    wall_s: float | None = None  #: the task's wall time on its worker
    worker_died: bool = False


@dataclass(frozen=True)
class _Shared:
    """A handle of an object sent to the workers (:meth:`Executor.share`)."""

    id: int


def usable_cores():
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def split_cores(cores, n, per_worker=None):
    """The cores of one machine given to its ``n`` workers: ``-> [(cores, shared)] * n``.

    ``per_worker`` cores each (the first ``n * per_worker`` of ``cores``, in order); None: all of
    them split evenly. A machine with fewer cores than that cannot be split: every worker gets all
    of them, ``shared``.
    """
    cores = sorted(cores)
    if per_worker is None:
        if n > len(cores):
            return [(cores, True)] * n
        return [(cores[i * len(cores) // n:(i + 1) * len(cores) // n], False) for i in range(n)]
    if n * per_worker > len(cores):
        return [(cores, True)] * n
    return [(cores[i * per_worker:(i + 1) * per_worker], False) for i in range(n)]


# ----------------------------------------------------------------------------
# Worker side
# ----------------------------------------------------------------------------

_worker = {"cores": None, "shared": False}
_one_at_a_time = threading.Lock()


def _thread_ids():
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def _pin_threads():
    """Every thread of this process onto the worker's cores (new threads inherit it)."""
    cores = _worker["cores"]
    if cores is None or _worker["shared"] or not hasattr(os, "sched_setaffinity"):
        return
    for tid in _thread_ids():
        try:
            os.sched_setaffinity(tid, cores)
        except OSError:  # a thread that ended meanwhile
            pass


def _set_thread_count():
    n = len(_worker["cores"]) if _worker["cores"] else usable_cores()
    dr = sys.modules.get("drjit")
    if dr is not None:
        dr.set_thread_count(n)


def _available():
    """(host, the cores this worker process may use) — run on each worker."""
    try:
        cores = sorted(os.sched_getaffinity(0))
    except AttributeError:
        cores = list(range(os.cpu_count() or 1))
    return socket.gethostname(), cores


#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def _tune_malloc():
    """Large blocks from the heap, as glibc's adaptive threshold would settle on, whatever the
    worker's environment (a Dask worker started with MALLOC_TRIM_THRESHOLD_ set, as ``dask
    worker`` does by default, would otherwise map and unmap every large array afresh)."""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)  # glibc's adaptive maximum on 64-bit machines
        libc.mallopt(_M_TRIM_THRESHOLD, 64 << 20)
    except (OSError, AttributeError):  # not glibc
        pass


def _assign(cores, shared):
    """Give this worker process its cores — run on each worker once the cluster is up."""
    from radiosity.runtime import backend

    _tune_malloc()
    _worker["cores"] = set(cores)
    _worker["shared"] = bool(shared)
    backend.configure_llvm()  # before Dr.Jit is imported, as everywhere
    import drjit  # noqa: F401 - its thread pool, sized and pinned now

    _set_thread_count()
    _pin_threads()


def _placement_plugin(plan):
    """A worker plugin that gives each worker, by name, its cores from ``plan`` (name -> (cores,
    shared)) when it starts, and again when its nanny restarts it."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Placement(WorkerPlugin):
        name = "radiosity-placement"

        def __init__(self, plan):
            self.plan = plan

        def setup(self, worker):
            got = self.plan.get(str(worker.name))
            if got is not None:
                _assign(*got)

    return Placement(plan)


def _call(fn, args, kwargs):
    """Run one task on a worker, alone, on the worker's cores, timed."""
    with _one_at_a_time:
        _pin_threads()
        t0 = time.perf_counter()
        value = fn(*args, **kwargs)
        wall = time.perf_counter() - t0
        cores = len(_worker["cores"]) if _worker["cores"] else usable_cores()
        return value, {"host": socket.gethostname(), "cores": cores, "shared": _worker["shared"],
                       "wall_s": wall}


# ----------------------------------------------------------------------------
# Client side
# ----------------------------------------------------------------------------

class Executor:
    """Runs :class:`Task` lists on a Dask cluster (see the module's docstring).

    Use as a context manager: ``with Executor(workers=2) as ex: outcomes = ex.run(tasks)``.
    """

    def __init__(self, workers=None, scheduler=None, *, cores_per_worker=None, retries=DEFAULT_RETRIES,
                 memory_limit="auto", connect_timeout=30):
        if workers is not None and scheduler is not None:
            raise ValueError("give either a number of local workers or a scheduler's address, not both")
        if workers is not None and workers < 0:
            raise ValueError(f"workers must be 0 (in this process) or more, not {workers}")
        if cores_per_worker is not None and cores_per_worker < 1:
            raise ValueError(f"cores per worker must be 1 or more, not {cores_per_worker}")
        #: cores each worker gets (None: a machine's cores split evenly among its workers)
        self.cores_per_worker = cores_per_worker if cores_per_worker is not None or scheduler is not None else 1
        self.workers = max(1, usable_cores() // self.cores_per_worker) if workers is None and scheduler is None \
            else workers
        self.scheduler = scheduler
        self.retries = retries
        self.memory_limit = memory_limit
        self.connect_timeout = connect_timeout
        self.client = None
        self.cluster = None
        self.placement = {}  #: worker address -> (host, cores, shared)
        self._shared = {}  #: id -> [object, its future]
        self._slots = False  #: whether every worker has a SLOT resource
        self._idle = {}  #: host -> cores no worker was given

    # -- life cycle --------------------------------------------------------
    @property
    def local(self):
        """Whether tasks run in this process (no cluster)."""
        return self.scheduler is None and self.workers == 0

    def describe(self):
        """A line for the report: where the tasks ran."""
        if self.local:
            return f"in one process (no cluster), {usable_cores()} cores"
        hosts = {}
        for host, cores, shared in self.placement.values():
            hosts.setdefault(host, []).append((len(cores), shared))
        parts = []
        for host, ws in hosts.items():
            sizes = sorted({c for c, _ in ws})
            shared = any(s for _, s in ws)
            idle = self._idle.get(host, 0)
            parts.append(f"{host}: {len(ws)} worker{'s' if len(ws) != 1 else ''} of "
                         f"{'/'.join(map(str, sizes))} core{'s' if sizes != [1] else ''} each"
                         + (" (sharing the machine's cores: timings not comparable)" if shared else "")
                         + (f" ({idle} of its cores idle)" if idle else ""))
        kind = "local cluster" if self.scheduler is None else f"cluster at {self.scheduler}"
        return f"Dask {kind}; " + "; ".join(parts)

    def __enter__(self):
        if self.local:
            return self
        import dask
        from distributed import Client, LocalCluster

        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        if self.scheduler is None:
            k = str(self.cores_per_worker if self.workers * self.cores_per_worker <= usable_cores()
                    else max(1, usable_cores() // max(self.workers, 1)))
            # Dask's nanny sets MALLOC_TRIM_THRESHOLD_ in its workers by default, which turns off glibc's
            # adaptive mmap threshold: every large NumPy array is then a fresh mmap, and the solver runs
            # about 1.7 times slower (system time six-fold). Left out here; see also _tune_malloc.
            environ = {"OMP_NUM_THREADS": k, "OPENBLAS_NUM_THREADS": k, "MKL_NUM_THREADS": k}
            with dask.config.set({"distributed.scheduler.allowed-failures": self.retries,
                                  "distributed.nanny.pre-spawn-environ": environ}):
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, memory_limit=self.memory_limit,
                                            silence_logs=logging.CRITICAL, resources={SLOT: 1})
                self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError, ValueError) as e:
                raise ExecutorError(f"cannot reach the Dask scheduler at {self.scheduler}: {e}") from None
        try:
            self._place()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def _place(self):
        """Split each machine's cores among its workers (see the module's docstring). The split
        is kept by worker name in a worker plugin, so a worker that its nanny restarts after a
        death takes its cores again."""
        self.client.wait_for_workers(1, timeout=120)
        avail = self.client.run(_available)
        names = {a: w["name"] for a, w in self.client.scheduler_info()["workers"].items()}
        by_host = {}
        for addr, (host, cores) in sorted(avail.items(), key=lambda kv: (kv[1][0], str(names.get(kv[0])))):
            by_host.setdefault(host, []).append((addr, cores))
        plan = {}
        for host, ws in by_host.items():
            cores = sorted(set().union(*(set(c) for _, c in ws)))
            split = split_cores(cores, len(ws), self.cores_per_worker)
            for (addr, _), (mine, shared) in zip(ws, split):
                plan[str(names.get(addr, addr))] = (mine, shared)
                self.placement[addr] = (host, mine, shared)
            self._idle[host] = len(set(cores).difference(*(m for m, _ in split)))
        self.client.register_plugin(_placement_plugin(plan))
        workers = self.client.scheduler_info()["workers"].values()
        self._slots = all(SLOT in (w.get("resources") or {}) for w in workers)

    # -- work --------------------------------------------------------------
    def share(self, obj):
        """``obj`` sent once to every worker; pass the result as a task argument (at the top level
        of ``Task.args``). Should every worker holding it die, it is sent again."""
        if self.local:
            return obj
        token = _Shared(len(self._shared))
        self._shared[token.id] = [obj, self._scatter(obj)]
        return token

    def _scatter(self, obj):
        """``obj`` on every worker, or None when the workers died taking it (a worker whose memory
        limit is below what unpacking it needs): the tasks then carry it themselves, and their
        workers' deaths are the tasks' outcomes."""
        from distributed.comm import CommClosedError

        try:
            return self.client.scatter(obj, broadcast=True, hash=False)
        except (CommClosedError, OSError, TimeoutError):
            return None

    def _resolve(self, args):
        out = []
        for a in args:
            if isinstance(a, _Shared):
                entry = self._shared[a.id]
                if entry[1] is None or entry[1].status != "finished":  # every copy lost with its workers
                    entry[1] = self._scatter(entry[0])
                a = entry[0] if entry[1] is None else entry[1]
            out.append(a)
        return tuple(out)

    def run(self, tasks, *, label="tasks", progress=None, on_done=None):
        """Run ``tasks``; return their :class:`Outcome` in the tasks' order.

        ``progress`` (None: when standard error is a terminal) shows a bar that counts the tasks
        done; ``on_done(outcome)`` is called as each one finishes.
        """
        from radiosity.runtime.progress import Progress

        keys = [t.key for t in tasks]
        if len(set(keys)) != len(keys):
            raise ValueError("task keys must be unique")
        out = {}
        with Progress(label, len(tasks), enabled=progress) as bar:
            if self.local:
                for t in sorted(tasks, key=lambda t: -t.cost):
                    out[t.key] = self._run_here(t)
                    bar.update(len(out), t.key, force=True)
                    if on_done:
                        on_done(out[t.key])
            else:
                from distributed import as_completed

                # as many tasks in flight as there are workers, the costliest first: a worker holds only
                # the task it runs, so a worker's death is counted against that task alone
                queue = sorted(tasks, key=lambda t: -t.cost)[::-1]
                futs, lost = {}, {}

                def submit(t):
                    f = self.client.submit(_call, t.fn, self._resolve(t.args), t.kwargs,
                                           key=f"{t.key}-{os.urandom(6).hex()}", pure=False, retries=0,
                                           resources={SLOT: 1} if self._slots else None)
                    futs[f] = t
                    return f

                pending = as_completed([submit(queue.pop())
                                        for _ in range(min(len(queue), max(1, len(self.placement))))])
                for f in pending:
                    t = futs[f]
                    if f.status == "cancelled" and lost.get(t.key, 0) <= self.retries:
                        # a shared argument was lost with the workers holding it: send it again, rerun
                        lost[t.key] = lost.get(t.key, 0) + 1
                        f.release()
                        pending.add(submit(t))
                        continue
                    if queue:
                        pending.add(submit(queue.pop()))
                    out[t.key] = self._collect(t.key, f)
                    bar.update(len(out), t.key, force=True)
                    if on_done:
                        on_done(out[t.key])
        return [out[k] for k in keys]

    def _run_here(self, t):
        t0 = time.perf_counter()
        try:
            value = t.fn(*t.args, **t.kwargs)
        except Exception as e:  # reported as the task's outcome; the other tasks still run
            return Outcome(t.key, False, error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(limit=8),
                           host=socket.gethostname(), cores=usable_cores(), wall_s=time.perf_counter() - t0)
        return Outcome(t.key, True, value, host=socket.gethostname(), cores=usable_cores(),
                       wall_s=time.perf_counter() - t0)

    def _collect(self, key, fut):
        from distributed import KilledWorker

        try:
            value, info = fut.result()
        except KilledWorker:
            tries = self.retries + 1 if self.scheduler is None else "several"
            return Outcome(key, False, worker_died=True,
                           error=f"its worker died each time it ran it ({tries} tries): killed, crashed, or "
                                 "stopped for exceeding its memory limit")
        except Exception as e:  # raised inside the task on the worker
            return Outcome(key, False, error=f"{type(e).__name__}: {e}",
                           traceback="".join(traceback.format_tb(fut.traceback(), limit=8)))
        finally:
            fut.release()
        return Outcome(key, True, value, **info)
