"""Scaling benchmark: time, peak memory and links against polygon count.

    .venv/bin/python benchmarks/scaling.py [--boxes 4,16,64,...] [--mesher uniform] [--timeout S]
        [--clustering auto|on|off] [--layout dense|spread] [--json PATH]
    .venv/bin/python benchmarks/scaling.py --studio [--meshers exact-dm,approx-dm-quality]

The scene: a 10 m x 3 m x 10 m room lit by one 1 m square ceiling light, with ``n`` boxes
(five faces each: they stand on the floor) in a jittered grid on its floor, so a scene has
``7 + 5 n`` polygons. ``--layout spread`` makes the room grow with its boxes instead (1 m of
side per box of a row, at least 10 m; ``t x t`` ceiling lights, ``t`` the side in tens of
metres, rounded), so that the boxes' spacing stays the same: a scene that grows in extent rather
than in density (``6 + t^2 + 5 n`` polygons). Each size runs in its own process (``--one N``) at default settings
through the whole pipeline (mesh, solve, quadratic display, render at 128 x 128), under a
wall-clock limit; the sizes go up until one is refused (the solver's up-front memory check),
runs out of time, or is killed. Prints one row per size (element links and cluster links, both
directed; bytes per stored link, everything the links hold included) and the fitted exponent of
links (and of time) against polygons over the sizes that finished.

``--random``: the randomized rooms of :mod:`radiosity.scenes.rooms` (boxes of random footprints,
heights and rotations, on a grid or scattered, in a fixed or a growing room, one or several lights:
:func:`radiosity.scenes.rooms.layout_of_seed`), at each of ``--polygons`` over ``--seeds``; one
row per run and, per size, the worst case over the seeds (time, peak memory, links, bytes per
link), with the exponent of the worst links against polygons. A run that fails (a named
refusal, a crash, the time limit) is the worst case of its size.

``--random --generator office-floor``: floors of an office building instead
(:func:`radiosity.scenes.office_floor.office_floor`: rooms along corridors, workstations, a
ceiling panel per 7 m^2 or so, about ``--polygons`` polygons), drawn from each seed.

``--studio``: a small studio lit by two ceiling lights (14 polygons: six walls, two lights, a
bed of five faces and a table top), solved with each mesher of ``--meshers`` at default settings
in its own process: time, elements, links and peak memory (the discontinuity meshers' many
small elements against few polygons: the other end of the scale).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from radiosity.scenes.rooms import ceiling_light, walls

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

ROOM = (10000.0, 3000.0, 10000.0)  # x, y (up), z in mm
SPREAD_CELL, LIGHT_TILE = 1000.0, 10000.0


def room_with_boxes(n, seed=0, layout="dense"):
    """The scene data (for :func:`radiosity.scene.format.parse_scene`) of the room with ``n`` boxes.

    ``dense``: the 10 m room with one light, whatever ``n`` (the boxes' spacing shrinks as their
    number grows); ``spread``: the room grows with its boxes (sides of ``SPREAD_CELL`` per box
    of a row, at least 10 m), so their spacing and the near field of each stay the same, with a
    ceiling light at the centre of every ``LIGHT_TILE`` square of the ceiling.
    """
    rng = np.random.default_rng(seed)
    g = max(1, math.ceil(math.sqrt(n)))
    X, Y, Z = ROOM
    if layout == "spread":
        X = Z = max(ROOM[0], g * SPREAD_CELL)
    elif layout != "dense":
        raise ValueError(f"layout must be dense or spread, not {layout!r}")
    t = max(1, round(X / LIGHT_TILE)) if layout == "spread" else 1
    polys = walls(X, Y, Z) + [ceiling_light("light" if t == 1 else f"light{i}_{j}", (i + 0.5) * X / t,
                                            (j + 0.5) * Z / t, 500.0, Y) for i in range(t) for j in range(t)]
    boxes = []
    cell = 0.9 * X / g
    for k in range(n):
        i, j = divmod(k, g)
        size = rng.uniform(0.25, 0.6, 3) * cell * np.array([1.0, 0.0, 1.0])
        size += np.array([0, 1, 0]) * rng.uniform(200, 900)  # the height
        cx = 0.05 * X + (i + 0.5) * cell + rng.uniform(-0.1, 0.1) * cell
        cz = 0.05 * Z + (j + 0.5) * cell + rng.uniform(-0.1, 0.1) * cell
        boxes.append({"name": f"box{k}", "material": "grey", "center": [cx, size[1] / 2, cz], "size": size.tolist(),
                      "rotate_y": float(rng.uniform(0, 90)), "faces": ["top", "left", "right", "front", "back"]})
    return {"camera": {"origin": [X / 2, 1600.0, -6000.0], "target": [X / 2, 800.0, Z / 2], "up": [0, 1, 0],
                       "fov": 60.0, "resolution": [128, 128]},
            "materials": {"white": {"reflectance": [0.7, 0.7, 0.7]}, "grey": {"reflectance": [0.5, 0.45, 0.4]},
                          "lamp": {"reflectance": [0.7, 0.7, 0.7], "radiance": [20.0, 20.0, 20.0]}},
            "polygon": polys, "box": boxes}


def studio():
    """The scene data of the studio (:func:`radiosity.scene.format.parse_scene`): 4 m x 2.6 m x 3 m."""
    X, Y, Z = 4000.0, 2600.0, 3000.0
    polys = walls(X, Y, Z) + [ceiling_light(f"light{k}", cx, 1500.0, 250.0, Y) for k, cx in enumerate((1000.0, 3000.0))]
    # a table top facing up (one-sided: it casts the shadows on the floor)
    polys.append({"name": "table", "material": "grey", "vertices": [
        [3600, 750, 600], [2400, 750, 600], [2400, 750, 1400], [3600, 750, 1400]]})
    bed = {"name": "bed", "material": "grey", "center": [1400.0, 250.0, 1800.0], "size": [1400.0, 500.0, 2000.0],
           "rotate_y": 0.0, "faces": ["top", "left", "right", "front", "back"]}
    return {"camera": {"origin": [X / 2, 1600.0, 200.0], "target": [X / 2, 700.0, Z], "up": [0, 1, 0],
                       "fov": 70.0, "resolution": [128, 128]},
            "materials": {"white": {"reflectance": [0.7, 0.7, 0.7]}, "grey": {"reflectance": [0.5, 0.45, 0.4]},
                          "lamp": {"reflectance": [0.7, 0.7, 0.7], "radiance": [20.0, 20.0, 20.0]}},
            "polygon": polys, "box": [bed]}


def one_studio(mesher):
    """Solve the studio with one mesher; prints one JSON line."""
    from radiosity.io.runstats import MemoryMeter
    from radiosity.pipeline import run
    from radiosity.scene.format import parse_scene

    meter = MemoryMeter()
    t0 = time.perf_counter()
    scene = parse_scene(studio(), "studio.toml")
    r = run(scene, mesher, progress=False)
    st = r.stats
    print(json.dumps({"mesher": mesher, "polygons": len(scene.surfaces), "elements": st.solve.elements,
                      "links": st.solve.links, "total_s": round(time.perf_counter() - t0, 1),
                      "peak_mb": round(meter.stats().run_peak_rss_mb)}), flush=True)


def one(n, mesher, clustering="auto", layout="dense"):
    """Run one size; prints one JSON line."""
    from radiosity.io.runstats import MemoryMeter
    from radiosity.pipeline import run
    from radiosity.runtime.resources import SizeError
    from radiosity.scene.format import parse_scene
    from radiosity.solver.options import SolveOptions

    meter = MemoryMeter()
    t0 = time.perf_counter()
    scene = parse_scene(room_with_boxes(n, layout=layout), f"room-{n}-boxes.toml")
    t_load = time.perf_counter() - t0
    row = {"boxes": n, "polygons": len(scene.surfaces), "load_s": round(t_load, 2)}
    try:
        r = run(scene, mesher, options=SolveOptions(clustering=clustering), progress=False)
    except SizeError as e:
        row.update(status="refused", reason=str(e), total_s=round(time.perf_counter() - t0, 1))
        print(json.dumps(row), flush=True)
        return
    st = r.stats
    stored = (st.solve.links + st.solve.cluster_links) // 2
    row.update(status="ok", elements=st.solve.elements, links=st.solve.links, cluster_links=st.solve.cluster_links,
               bytes_per_link=round(st.solve.link_bytes / max(stored, 1)),
               initial_links=getattr(st.solve, "initial_links", None), total_s=round(time.perf_counter() - t0, 1),
               peak_mb=round(meter.stats().run_peak_rss_mb))
    print(json.dumps(row), flush=True)


def one_random(n, seed, mesher, generator="rooms"):
    """Run one randomized room (``generator`` rooms: ``n`` boxes) or office floor (``n`` polygons);
    prints one JSON line."""
    from radiosity.io.runstats import MemoryMeter
    from radiosity.pipeline import run
    from radiosity.runtime.resources import SizeError
    from radiosity.scene.format import parse_scene
    from radiosity.scenes.office_floor import office_floor
    from radiosity.scenes.rooms import boxes_room

    meter = MemoryMeter()
    t0 = time.perf_counter()
    data = office_floor(n, seed) if generator == "office-floor" else boxes_room(n, seed)
    scene = parse_scene(data, f"{generator}-{n}-seed{seed}.toml")
    row = {"boxes": n, "seed": seed, "layout": data["description"], "polygons": len(scene.surfaces)}
    try:
        r = run(scene, mesher, progress=False)
    except (SizeError, MemoryError) as e:
        row.update(status=f"refused: {type(e).__name__}", reason=str(e)[:300],
                   total_s=round(time.perf_counter() - t0, 1), peak_mb=round(meter.stats().run_peak_rss_mb))
        print(json.dumps(row), flush=True)
        return
    st = r.stats
    stored = (st.solve.links + st.solve.cluster_links) // 2
    row.update(status="ok", elements=st.solve.elements, links=st.solve.links, cluster_links=st.solve.cluster_links,
               bytes_per_link=round(st.solve.link_bytes / max(stored, 1)), total_s=round(time.perf_counter() - t0, 1),
               display_s=round(st.time_s.reconstruct, 1), peak_mb=round(meter.stats().run_peak_rss_mb),
               leaf_gather_skipped=st.solve.leaf_gather_skipped)
    print(json.dumps(row), flush=True)


def random_benchmark(args):
    """``--random``: every size over every seed, each run in its own process under the time limit
    and, with ``--memory-limit-gb``, an address-space limit."""
    import resource

    def limit():
        if args.memory_limit_gb:
            b = int(args.memory_limit_gb * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (b, b))

    print(f"{'polygons':>8} {'seed':>4} {'elements':>9} {'links':>10} {'cluster':>9} {'B/link':>6} {'time s':>7} "
          f"{'display s':>9} {'peak MB':>8}  layout / status")
    worst = []
    for target in (int(x) for x in args.polygons.split(",")):
        n = target if args.generator == "office-floor" else max(1, round((target - 7) / 5))
        rows = []
        for seed in (int(x) for x in args.seeds.split(",")):
            cmd = [sys.executable, __file__, "--one-random", str(n), "--seed", str(seed), "--mesher", args.mesher,
                   "--generator", args.generator]
            t0 = time.perf_counter()
            try:
                p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, preexec_fn=limit)
                lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
                row = json.loads(lines[-1]) if lines else {
                    "boxes": n, "seed": seed, "polygons": None,
                    "status": f"failed (exit {p.returncode}): {p.stderr.strip()[-300:]}"}
            except subprocess.TimeoutExpired:
                row = {"boxes": n, "seed": seed, "polygons": None, "status": f"over {args.timeout:.0f} s",
                       "total_s": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(f"{row.get('polygons') or '':>8} {seed:>4} {row.get('elements', ''):>9} {row.get('links', ''):>10} "
                  f"{row.get('cluster_links', ''):>9} {row.get('bytes_per_link', ''):>6} {row.get('total_s', ''):>7} "
                  f"{row.get('display_s', ''):>9} {row.get('peak_mb', ''):>8}  {row.get('layout', '')} "
                  f"{row['status']}" + (" (leaf gather skipped)" if row.get("leaf_gather_skipped") else ""),
                  flush=True)
        ok = [r for r in rows if r["status"] == "ok"]
        w = {"target": target, "boxes": n, "runs": len(rows), "failed": len(rows) - len(ok)}
        if ok:
            w.update(polygons=max(r["polygons"] for r in ok), time_s=max(r["total_s"] for r in ok),
                     peak_mb=max(r["peak_mb"] for r in ok), links=max(r["links"] + r["cluster_links"] for r in ok),
                     bytes_per_link=max(r["bytes_per_link"] for r in ok))
        worst.append(w)
    print("\nworst case per size over the seeds (a failed run makes its size fail):")
    print(f"{'polygons':>8} {'runs':>4} {'failed':>6} {'time s':>7} {'peak MB':>8} {'links':>10} {'B/link':>6}")
    for w in worst:
        print(f"{w.get('polygons', w['target']):>8} {w['runs']:>4} {w['failed']:>6} {w.get('time_s', ''):>7} "
              f"{w.get('peak_mb', ''):>8} {w.get('links', ''):>10} {w.get('bytes_per_link', ''):>6}")
    full = [w for w in worst if "links" in w]
    if len(full) >= 2:
        e = fit([w["polygons"] for w in full], [w["links"] for w in full])
        print(f"links (both kinds, worst) ~ polygons^{e:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"worst": worst}, f, indent=1)


def fit(x, y):
    """Slope of log y over log x."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--boxes", default="4,16,32,64,128,256")
    ap.add_argument("--mesher", default=None, help="default: uniform; with --random the default mesher")
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--clustering", default="auto", choices=("auto", "on", "off"))
    ap.add_argument("--layout", default="dense", choices=("dense", "spread"),
                    help="dense: the 10 m room whatever the boxes; spread: the room grows with them")
    ap.add_argument("--json", default=None)
    ap.add_argument("--studio", action="store_true", help="the studio with each of --meshers")
    ap.add_argument("--meshers", default="exact-dm,approx-dm-quality")
    ap.add_argument("--random", action="store_true", help="the randomized rooms, worst case over --seeds")
    ap.add_argument("--polygons", default="1500,10000", help="with --random: the sizes, in polygons")
    ap.add_argument("--seeds", default="0,1,2,3,4", help="with --random: the layout seeds")
    ap.add_argument("--generator", default="rooms", choices=("rooms", "office-floor"),
                    help="with --random: rooms of boxes, or floors of an office building (rooms, furniture, "
                         "about a ceiling panel per 7 m^2)")
    ap.add_argument("--memory-limit-gb", type=float, default=None, help="with --random: each run's address space")
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--one-random", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--one-studio", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.mesher is None:
        from radiosity.meshers import DEFAULT_MESHER

        args.mesher = DEFAULT_MESHER if (args.random or args.one_random is not None) else "uniform"
    if args.one is not None:
        one(args.one, args.mesher, args.clustering, args.layout)
        return
    if args.one_random is not None:
        one_random(args.one_random, args.seed, args.mesher, args.generator)
        return
    if args.random:
        random_benchmark(args)
        return
    if args.one_studio is not None:
        one_studio(args.one_studio)
        return
    if args.studio:
        print(f"{'mesher':>18} {'polygons':>8} {'elements':>9} {'links':>10} {'time s':>8} {'peak MB':>8}")
        for m in args.meshers.split(","):
            p = subprocess.run([sys.executable, __file__, "--one-studio", m], capture_output=True, text=True,
                               timeout=args.timeout)
            lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
            if not lines:
                print(f"{m:>18} failed (exit {p.returncode}): {p.stderr.strip()[-300:]}")
                continue
            r = json.loads(lines[-1])
            print(f"{m:>18} {r['polygons']:>8} {r['elements']:>9} {r['links']:>10} {r['total_s']:>8} "
                  f"{r['peak_mb']:>8}", flush=True)
        return
    rows = []
    print(f"{'boxes':>6} {'polygons':>8} {'elements':>9} {'links':>10} {'cluster':>9} {'B/link':>6} {'time s':>8} "
          f"{'peak MB':>8}  status")
    for n in (int(x) for x in args.boxes.split(",")):
        cmd = [sys.executable, __file__, "--one", str(n), "--mesher", args.mesher, "--clustering", args.clustering,
               "--layout", args.layout]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
            lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
            row = json.loads(lines[-1]) if lines else {
                "boxes": n, "polygons": None, "status": f"failed (exit {p.returncode}): {p.stderr.strip()[-200:]}"}
        except subprocess.TimeoutExpired:
            row = {"boxes": n, "polygons": None, "status": f"over {args.timeout:.0f} s",
                   "total_s": round(time.perf_counter() - t0, 1)}
        rows.append(row)
        print(f"{row['boxes']:>6} {row['polygons']:>8} {row.get('elements', ''):>9} {row.get('links', ''):>10} "
              f"{row.get('cluster_links', ''):>9} {row.get('bytes_per_link', ''):>6} {row.get('total_s', ''):>8} "
              f"{row.get('peak_mb', ''):>8}  {row['status']}", flush=True)
        if row["status"] != "ok":
            if "reason" in row:
                print(f"        {row['reason']}")
            break
    ok = [r for r in rows if r["status"] == "ok"]
    if len(ok) >= 3:
        P = [r["polygons"] for r in ok]
        e_links = fit(P, [r["links"] + r["cluster_links"] for r in ok])
        e_time = fit(P, [r["total_s"] for r in ok])
        print(f"fitted exponents over {P[0]}..{P[-1]} polygons: links (both kinds) ~ polygons^{e_links:.2f}, "
              f"time ~ polygons^{e_time:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
