"""Parallel benchmark: ``radiosity compare`` with 1 worker, then with N, in one run.

    .venv/bin/python benchmarks/workers.py [--scene vega-room] [--workers 1,2,1x2] [--repeat 2] [--out DIR]
        [compare flags ...]

Each worker count runs ``radiosity compare SCENE --workers N`` in its own process (``NxK``: N
workers of K cores each, ``--cores-per-worker K``; by default a worker has one core), into a fresh
output folder (so no earlier report orders the tasks); the counts alternate (1, 2, 1, 2, ...)
``--repeat`` times, and each count is timed by its fastest run (a busy machine only slows a run
down). Prints every run's wall time, each count's best and its ratio to the first count's best,
the sum of the tasks' own times and where they ran, and whether the metrics of every variant and
path-traced point agree between all the runs (they must). Extra arguments go to ``radiosity
compare``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path


def metrics_of(report):
    out = {}
    for r in report["variants"]:
        out[r["name"]] = r.get("metrics") if r["status"] == "ok" else r["status"]
    for key in ("path_tracing", "path_tracing_denoised"):
        curve = report.get(key) or {}
        out[key] = [{k: v for k, v in p.items() if k not in ("seconds", "render_s", "denoise_s")}
                    for p in curve.get("points", [])]
    return json.dumps(out, sort_keys=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="vega-room")
    ap.add_argument("--workers", default="1,2",
                    help="worker counts, in order, each N or NxK for N workers of K cores (default 1,2)")
    ap.add_argument("--repeat", type=int, default=2, help="runs per worker count, alternating (default 2)")
    ap.add_argument("--out", type=Path, default=Path("out") / "bench-workers")
    args, rest = ap.parse_known_args(argv)
    counts = [x.strip() for x in args.workers.split(",")]
    exe = [sys.executable, "-m", "radiosity"]
    env = dict(os.environ, RADIOSITY_PROGRESS="0")
    runs = []
    for rep in range(args.repeat):
        for n in counts:
            out = args.out / f"workers-{n}"
            shutil.rmtree(out, ignore_errors=True)
            flags = ["--workers", n.split("x")[0]] + (["--cores-per-worker", n.split("x")[1]] if "x" in n else [])
            t0 = time.perf_counter()
            proc = subprocess.run(exe + ["compare", args.scene, *flags, "--out", str(out), *rest],
                                  env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if proc.returncode not in (0, 1):
                print(proc.stderr[-2000:], file=sys.stderr)
                raise SystemExit(f"compare with {n} workers failed (status {proc.returncode})")
            rep_data = json.loads((out / "report.json").read_text())
            runs.append((n, wall, sum(rep_data["executor"]["task_seconds"].values()), rep_data["executor"]["where"],
                         metrics_of(rep_data)))
            print(f"run {rep + 1}, {n} worker(s): {wall:.1f} s", flush=True)
    best = {n: min((r for r in runs if r[0] == n), key=lambda r: r[1]) for n in counts}
    base = best[counts[0]][1]
    print(f"radiosity compare {args.scene}, {os.cpu_count()} CPUs, best of {args.repeat} alternating runs")
    print("| workers | wall s (best) | all runs s | speed-up over the first | sum of task times s | where |")
    print("| ---: | ---: | --- | ---: | ---: | --- |")
    for n in counts:
        _, wall, tasks, where, _ = best[n]
        every = ", ".join(f"{r[1]:.1f}" for r in runs if r[0] == n)
        print(f"| {n} | {wall:.1f} | {every} | {base / wall:.2f} | {tasks:.1f} | {where} |")
    same = all(r[4] == runs[0][4] for r in runs)
    print(f"metrics identical across the runs: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
