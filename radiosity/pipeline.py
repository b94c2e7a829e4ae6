"""Mesh, solve, render and write: the one path every command and the comparison harness take."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .display import display_mesh, render_solution
from .io import tonemap, write_exr, write_json, write_ply, write_png
from .solver import SolveOptions, Solution, peak_rss_mb, solve


@dataclass
class Result:
    solution: Solution
    image: np.ndarray  #: (h, w, 3) float32 linear radiance through the scene camera
    stats: dict


def run(scene, *, mesher="uniform", mesher_options=None, options=None, display="gouraud", spp=16,
        progress=True) -> Result:
    """Solve ``scene`` and render it through its camera.

    Returns
    -------
    Result
        ``stats`` is the content of ``stats.json``.
    """
    t0 = time.perf_counter()
    sol = solve(scene, mesher, mesher_options, options or SolveOptions(), progress=progress)
    t1 = time.perf_counter()
    img, nonfinite = render_solution(sol, display, spp=spp, seed=sol.options.seed, variant=sol.options.variant,
                                     return_nonfinite=True)
    t_render = time.perf_counter() - t1
    st = sol.stats
    st["display"] = display
    st["render_spp"] = spp
    st["render_nonfinite_pixels"] = nonfinite
    st["time_s"]["render"] = t_render
    if sol.options.exact_direct:
        st["exact_direct"] = sol.cache["exact_direct_stats"]
    st["time_s"]["total"] = time.perf_counter() - t0
    st["peak_rss_mb"] = peak_rss_mb()
    st["mesh"] = {k: v for k, v in sol.mesh_stats.items() if k != "options"}
    return Result(sol, img, st)


def write(result: Result, out_dir):
    """Write ``image.exr``, ``image.png``, ``mesh.ply`` and ``stats.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sol = result.solution
    write_exr(out / "image.exr", result.image, header={"scene": sol.scene.name, "scene_hash": sol.scene.digest})
    write_png(out / "image.png", tonemap(result.image))
    v, f, c, per_vertex = display_mesh(sol, result.stats["display"])
    col = tonemap(c / math.pi)
    if per_vertex:
        write_ply(out / "mesh.ply", v, f, colors=col)
    else:
        write_ply(out / "mesh.ply", v, f, face_colors=col)
    write_json(out / "stats.json", result.stats)
    return out


def summary(stats) -> str:
    """A one-screen summary of a solve."""
    t = stats["time_s"]
    e = stats["energy"]
    lines = [
        f"scene     {stats['scene']}  (hash {stats['scene_hash']})",
        f"mesher    {stats['mesher']}  display {stats['display']}",
        f"elements  {stats['elements']}   links {stats['links']}   rays {stats['rays']}",
        f"solve     {stats['iterations']} Jacobi iterations over {len(stats['rounds'])} rounds, "
        f"residual {stats['residual']:.2e}",
        f"energy    emitted {max(e['emitted']):.4g}, escaped fraction "
        f"{', '.join(f'{x:.3f}' for x in e['escaped_fraction'])} (R, G, B)",
        f"time      mesh {t['mesh']:.2f} s, refine {t['refine']:.2f} s, solve {t['solve']:.2f} s, "
        f"render {t['render']:.2f} s, total {t['total']:.2f} s;  peak memory {stats['peak_rss_mb']:.0f} MB",
        "surfaces  (area-weighted radiosity B, R G B)",
    ]
    if "exact_direct" in stats:
        x = stats["exact_direct"]
        lines.insert(-1, f"direct    exact at {x['points']} points in {x['time_s']:.2f} s; displayed values "
                         f"change by {100 * x['vertex_change']:.2f} % (sum of |change| over sum of values)")
    for name, s in stats["surfaces"].items():
        b = s["radiosity"]
        lines.append(f"  {name:24s} {s['elements']:6d} elements  B = {b[0]:9.4g} {b[1]:9.4g} {b[2]:9.4g}")
    return "\n".join(lines)
