"""Solver benchmark: figures per built-in scene, ray throughput, and link growth on the Vega room.

    .venv/bin/python benchmarks/solver.py [--scenes a,b] [--repeat N] [--sweep] [--meshers [--mesh-repeat N]]
        [--json PATH]

Prints, for each scene at default settings: time per phase, elements, links, rays,
the solver's shadow-ray throughput (its visibility calls, conversion included: as measured
inside the solve, and its calls replayed in the same batches) beside raw ``ray_test``
throughput on the very same rays given all at once in full batches (``--repeat`` solves,
each followed by the raw and replayed tracing of its rays; the best of each, in the same
process), and peak memory. With ``--sweep``, the Vega
room's links against elements in three sweeps (``--bf-eps`` down under the default oracle;
``--a-eps`` down at the default ``--bf-eps``; ``--a-eps`` down under Hanrahan, Salzman and
Aupperle's form-factor oracle) with the growth exponent of each (the slope of log links over
log elements). With ``--meshers``, every mesher
on every scene: mesh time (the best of ``--mesh-repeat`` builds, and the one inside the solve),
mesh elements, slivers (elements whose best triangulation has an angle under 10 and 20 degrees),
smallest angle, solved elements, links, total time.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.io.runstats import MemoryMeter  # noqa: E402
from radiosity.meshers import build_mesh, mesher_names  # noqa: E402
from radiosity.pipeline import run  # noqa: E402
from radiosity.scene.format import builtin_scenes, load_scene  # noqa: E402
from radiosity.solver.hierarchical import solve
from radiosity.solver.options import SolveOptions  # noqa: E402
from radiosity.visibility.rays import Visibility  # noqa: E402


def scene_row(name, options=None, repeat=3):
    """Default solves of one scene; its shadow rays are recorded and traced again in full batches.

    The load of a shared machine varies by the second, so the solve runs ``repeat`` times, each
    followed by its own rays traced again all at once and by its visibility calls replayed in the
    same batches; each throughput is the best of ``repeat``. Phase times are the first solve's.
    """
    scene = load_scene(name)
    recorded = []
    original = Visibility.launch

    def recording(self, origins, targets):
        if hasattr(self, "compile_seconds"):  # not the kernel warm-up in the constructor
            recorded.append((np.array(origins), np.array(targets)))
        return original(self, origins, targets)

    solver = replay = raw = 0.0
    vis = Visibility(scene)
    st = None
    for _ in range(repeat):
        recorded.clear()
        Visibility.launch = recording
        try:
            res = run(scene, "uniform", options=options or SolveOptions(), progress=False)
        finally:
            Visibility.launch = original
        st = st or res.stats
        solver = max(solver, res.stats.solve.visibility.rays_per_s)
        o = np.concatenate([r[0] for r in recorded])
        t = np.concatenate([r[1] for r in recorded])
        assert len(o) == res.stats.solve.rays
        t0 = time.perf_counter()
        vis.occluded(o, t)
        raw = max(raw, len(o) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for ro, rt in recorded:
            vis.occluded(ro, rt)
        replay = max(replay, len(o) / (time.perf_counter() - t0))
    tm = st.time_s
    return {
        "scene": name, "elements": st.solve.elements, "links": st.solve.links, "rays": st.solve.rays,
        "mesh_s": tm.mesh, "refine_s": tm.refine, "solve_s": tm.solve, "render_s": tm.reconstruct + tm.render,
        "total_s": tm.total, "solver_rays_per_s": solver, "replay_rays_per_s": replay,
        "raw_rays_per_s": raw,
        "ray_batches": st.solve.visibility.batches, "run_peak_rss_mb": st.memory.run_peak_rss_mb,
    }


def mesher_table(scenes, repeat=5):
    """Per scene and mesher: mesh time (the best of ``repeat`` builds, and the build inside the
    solve), mesh elements, slivers, solved elements, links, total time."""
    variants = [(m, {}) for m in mesher_names()]
    variants += [("seed-split-umbra", {"hierarchy": "tree"}), ("approx-dm", {"hierarchy": "flat"}),
                 ("approx-dm-quality", {"hierarchy": "flat"})]
    print(f"\n{'scene':26s} {'mesher':34s} {'best s':>6s} {'mesh s':>6s} {'mesh el':>7s} {'<10deg':>6s} {'<20deg':>6s} "
          f"{'min deg':>7s} {'elements':>8s} {'links':>9s} {'total s':>7s}")
    rows = []
    for name in scenes:
        for m, opts in variants:
            label = m + "".join(f" {k}={v}" for k, v in opts.items())
            flat_quality = m == "approx-dm-quality" and opts.get("hierarchy") == "flat"
            if flat_quality and not name.startswith("triangle-occluder"):
                print(f"{name:26s} {label:34s} skipped: every one of several thousand triangles linked with "
                      "every other")
                continue
            scene = load_scene(name)
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                build_mesh(scene, m, **opts)
                best = min(best, time.perf_counter() - t0)
            r = run(scene, m, mesher_options=opts, progress=False)
            st, q = r.stats, r.stats.mesh.quality
            row = {"scene": name, "mesher": label, "mesh_best_s": best, "mesh_s": st.time_s.mesh,
                   "mesh_elements": q["elements"],
                   "lt10": q["slivers"]["min_angle_lt_10"]["count"], "lt20": q["slivers"]["min_angle_lt_20"]["count"],
                   "min_angle": q["min_angle"], "elements": st.solve.elements, "links": st.solve.links,
                   "total_s": st.time_s.total,
                   "after_each_emitter": st.mesh.details.get("elements_after_each_emitter"),
                   "segments": st.mesh.details.get("segments")}
            rows.append(row)
            print(f"{name:26s} {label:34s} {best:6.3f} {row['mesh_s']:6.2f} {row['mesh_elements']:7d} {row['lt10']:6d} "
                  f"{row['lt20']:6d} {row['min_angle']:7.2f} {row['elements']:8d} {row['links']:9d} "
                  f"{row['total_s']:7.2f}" + (f"  pieces after each emitter {row['after_each_emitter']}"
                                              if row["after_each_emitter"] else "")
                  + (f"  segments D0 {row['segments']['D0']} D1 {row['segments']['D1']} D2 {row['segments']['D2']}"
                     if row["segments"] else ""))
    return rows


def _exponent(rows):
    """Slope of log links over log elements."""
    return float(np.polyfit(np.log([r["elements"] for r in rows]), np.log([r["links"] for r in rows]), 1)[0])


def link_growth():
    """Links against elements on the Vega room, in three sweeps.

    1. ``--bf-eps`` down two decades under the default B F A oracle.
    2. ``--a-eps`` down at the default ``--bf-eps``: the element floor sets the element count.
    3. Hanrahan, Salzman and Aupperle's own regime: a fixed form-factor oracle (``--f-eps 0.05``,
       the B F A test off) with ``--a-eps`` setting the element count, where their analysis gives
       O(n) links.
    """
    scene = load_scene("vega-room")
    mesh = build_mesh(scene, "uniform")
    out = {}
    print("\nvega-room, uniform mesher: links against elements")
    print(f"{'sweep':28s} {'value':>8s} {'elements':>8s} {'links':>9s} {'links/el':>8s} {'links*bf_eps':>12s} "
          f"{'solve s':>8s}")
    sweeps = {
        "bf_eps (B F A oracle)": [dict(bf_eps=e) for e in (1e-3, 3e-4, 1e-4, 3e-5, 1e-5)],
        "a_eps at bf_eps 1e-4": [dict(a_eps=a) for a in (1e-3, 3e-4, 1e-4, 3e-5)],
        "a_eps, f_eps 0.05 (HSA)": [dict(bf_eps=1e30, f_eps=0.05, a_eps=a) for a in (1e-3, 3e-4, 1e-4, 3e-5, 1e-5)],
    }
    for label, settings in sweeps.items():
        rows = []
        for kw in settings:
            t0 = time.perf_counter()
            st = solve(scene, mesh, SolveOptions(**kw), progress=False).stats
            value = kw.get("a_eps", kw.get("bf_eps"))
            bf = kw.get("bf_eps", SolveOptions().bf_eps)
            rows.append({**kw, "elements": st.elements, "links": st.links, "solve_s": time.perf_counter() - t0})
            prod = f"{st.links * bf:12.1f}" if bf < 1 else f"{'':12s}"
            print(f"{label:28s} {value:8.0e} {st.elements:8d} {st.links:9d} {st.links / st.elements:8.1f} "
                  f"{prod} {rows[-1]['solve_s']:8.2f}")
        k = _exponent(rows)
        print(f"{label:28s} growth exponent of links against elements: {k:.2f}")
        out.setdefault("link_growth", {})[label] = {"rows": rows, "exponent": k}
    out["sweep"] = out["link_growth"]["bf_eps (B F A oracle)"]["rows"]
    out["links_growth_exponent"] = out["link_growth"]["bf_eps (B F A oracle)"]["exponent"]
    print("(1 = linear, 2 = all pairs. Under B F A every accepted link carries a fixed share of the threshold,\n"
          " so links go as 1 / bf_eps while elements go as about bf_eps^-1/2: the exponent tends to 2.\n"
          " With the link test fixed and the element floor setting the count, links grow linearly.)")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(builtin_scenes()))
    ap.add_argument("--sweep", action="store_true", help="links against elements on the Vega room, in three sweeps")
    ap.add_argument("--meshers", action="store_true", help="every mesher on every scene, and flat against tree")
    ap.add_argument("--mesh-repeat", type=int, default=5,
                    help="with --meshers: builds per mesh, the best time is shown")
    ap.add_argument("--repeat", type=int, default=3, help="solves per scene for the ray throughput (best of)")
    ap.add_argument("--json", default=None, help="also write the figures as JSON")
    args = ap.parse_args(argv)

    meter = MemoryMeter()
    rows = [scene_row(n, repeat=args.repeat) for n in args.scenes.split(",") if n]
    head = (f"{'scene':26s} {'elements':>8s} {'links':>8s} {'rays':>9s} {'mesh':>6s} {'refine':>7s} {'solve':>6s} "
            f"{'render':>7s} {'total':>7s} {'solver Mray/s':>13s} {'replay':>7s} {'raw Mray/s':>10s} {'ratio':>6s} "
            f"{'replay':>6s} {'MB':>6s}")
    print(head)
    for r in rows:
        print(f"{r['scene']:26s} {r['elements']:8d} {r['links']:8d} {r['rays']:9d} {r['mesh_s']:6.2f} "
              f"{r['refine_s']:7.2f} {r['solve_s']:6.2f} {r['render_s']:7.2f} {r['total_s']:7.2f} "
              f"{r['solver_rays_per_s'] / 1e6:13.2f} {r['replay_rays_per_s'] / 1e6:7.2f} "
              f"{r['raw_rays_per_s'] / 1e6:10.2f} {r['solver_rays_per_s'] / r['raw_rays_per_s']:6.2f} "
              f"{r['replay_rays_per_s'] / r['raw_rays_per_s']:6.2f} "
              f"{r['run_peak_rss_mb']:6.0f}")
    out = {"scenes": rows}

    if args.sweep:
        out.update(link_growth())
    if args.meshers:
        out["meshers"] = mesher_table(args.scenes.split(","), repeat=args.mesh_repeat)
    out["memory"] = meter.stats().to_json()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
