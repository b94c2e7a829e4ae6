"""Solve a scene with every variant, score each against the committed reference, write a report.

One :class:`Context` holds what every variant is scored against (the reference,
its surface labels, the shadow masks, HDR-FLIP's exposure range, the reference's
shadow boundaries); :func:`score` turns one image into the metrics of the
report; :func:`compare` runs everything and writes ``report.html``,
``report.json`` and ``report.md``.
"""

from __future__ import annotations

import math
import platform
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

from . import metrics as M
from .masks import shadow_masks
from .variants import Variant

#: bf_eps factors of each variant's error curve (the default point is the variant's own bf_eps)
DEFAULT_SWEEP = (10.0, 3.0)
#: the display of the comparison, unless told otherwise (radiosity.reconstruct.DISPLAYS)
DEFAULT_DISPLAY = "quadratic"
#: shadow rays per link of the breakdown's visibility run (against the variant's own, 16 by default)
BREAKDOWN_RAYS = 128
#: how much of the breakdown to compute: nothing; every display of the variant's own solution
#: (cheap: no new solve); also the same mesh solved with BREAKDOWN_RAYS rays per link
BREAKDOWNS = ("none", "displays", "full")
DEFAULT_BREAKDOWN = "displays"
#: path-tracing sample counts of the equal-time curve
DEFAULT_PT_SPP = (1, 2, 4, 8, 16, 32, 64, 128, 256)


# ----------------------------------------------------------------------------
# What every variant is scored against
# ----------------------------------------------------------------------------

@dataclass
class Context:
    scene: object
    reference: object  #: radiosity.references.render.Reference
    labels: np.ndarray  #: (h, w) int surface per pixel
    masks: object  #: ShadowMasks
    flip_params: dict
    exclude: np.ndarray  #: (h, w) bool geometric edges, never a shadow boundary
    boundary_region: np.ndarray  #: (h, w) bool where shadow boundaries are looked for
    reference_edges: np.ndarray  #: (h, w) bool
    draw_surface: int  #: surface whose mesh the report draws
    seconds: float

    @property
    def image(self):
        return self.reference.image


def prepare(scene, *, reference=None, variant=None, draw_surface=None) -> Context:
    """Load the reference (a clear error when missing or stale) and build the masks."""
    from radiosity.references.render import load_reference
    from radiosity.render import surface_labels

    t0 = time.perf_counter()
    ref = reference if reference is not None else load_reference(scene)
    h, w = ref.image.shape[:2]
    if tuple(scene.camera.resolution) != (w, h):
        from radiosity.references.render import ReferenceError, regenerate_command

        raise ReferenceError(f"reference {ref.path} is {w}x{h} but scene {scene.name!r} renders at "
                             f"{scene.camera.resolution[0]}x{scene.camera.resolution[1]}; render it again with: "
                             f"{regenerate_command(scene.name)}")
    labels = surface_labels(scene, variant=variant)
    masks = shadow_masks(scene, variant=variant)
    # shadow boundaries are looked for in the penumbrae, dilated: there the light changes
    pen = masks.any_penumbra if masks.penumbra else np.zeros((h, w), bool)
    region = binary_dilation(pen, iterations=4) if pen.any() else pen
    exclude = M.geometric_edges(labels)
    ref_edges = M.shadow_edges(ref.image, region, exclude=exclude)
    if draw_surface is None:
        counts = np.bincount(labels[pen & (labels >= 0)], minlength=len(scene.surfaces))
        draw_surface = int(np.argmax(counts)) if counts.any() else 0
    warm_up(scene, variant)
    return Context(scene, ref, labels, masks, M.flip_parameters(ref.image), exclude, region, ref_edges,
                   int(draw_surface), time.perf_counter() - t0)


def warm_up(scene, mitsuba_variant=None):
    """One coarse solve and render, so that no variant's time includes compiling the kernels."""
    from radiosity.pipeline import run
    from radiosity.solver import SolveOptions

    run(scene, "uniform", options=SolveOptions(bf_eps=1e-2, max_rounds=1, variant=mitsuba_variant), spp=4,
        progress=False)


def score(ctx: Context, image, *, full=True):
    """Metrics of ``image`` against the reference.

    Returns
    -------
    metrics : dict
        ``image``, ``penumbra``, ``umbra`` (each :func:`comparisons.metrics.image_metrics`),
        ``boundary`` (:func:`comparisons.metrics.boundary_distances`) and ``per_emitter``
        (penumbra and umbra relMSE and FLIP of each emitter cluster). With ``full=False``
        only the relMSE of the image and of the penumbra (for error curves).
    flip_image : (h, w, 3) uint8 or None
        FLIP's false-colour error map.
    """
    ref = ctx.image
    pen, umb = ctx.masks.any_penumbra, ctx.masks.any_umbra
    var = ctx.reference.variance
    if not full:
        return {"image": {"relmse": M.relmse(ref, image),
                          "relmse_unbiased": M.relmse_unbiased(ref, image, variance=var)},
                "penumbra": {"relmse": M.relmse(ref, image, mask=pen) if pen is not None else float("nan"),
                             "relmse_unbiased": M.relmse_unbiased(ref, image, variance=var, mask=pen)
                             if pen is not None else float("nan")}}, None
    emap, ecol = M.flip_map(ref, image, parameters=ctx.flip_params)
    smap = M.ssim_map(ref, image)
    kw = dict(variance=var, flip_error=emap, ssim_values=smap)
    out = {"image": M.image_metrics(ref, image, **kw)}
    for key, mask in (("penumbra", pen), ("umbra", umb)):
        out[key] = M.image_metrics(ref, image, mask=mask, **kw) if mask is not None else None
    test_edges = M.shadow_edges(image, ctx.boundary_region, exclude=ctx.exclude)
    out["boundary"] = M.boundary_distances(ctx.reference_edges, test_edges)
    out["per_emitter"] = []
    for k, (names, p) in enumerate(zip(ctx.masks.clusters, ctx.masks.penumbra)):
        u = ctx.masks.near_umbra(k)
        out["per_emitter"].append({
            "emitters": list(names),
            "penumbra_relmse": M.relmse(ref, image, mask=p), "penumbra_flip": _masked_mean(emap, p),
            "umbra_relmse": M.relmse(ref, image, mask=u), "umbra_flip": _masked_mean(emap, u)})
    return out, ecol


def _masked_mean(values, mask):
    return float(values[mask].mean()) if mask.any() else float("nan")


# ----------------------------------------------------------------------------
# Variants
# ----------------------------------------------------------------------------

def solver_options(variant: Variant, *, seed=0, mitsuba_variant=None, **override):
    from radiosity.solver import SolveOptions

    kw = dict(variant.solver)
    kw.update(override)
    return SolveOptions(seed=seed, variant=mitsuba_variant, **kw)


def run_variant(ctx: Context, variant: Variant, *, out_dir=None, sweep=None, seed=0, mitsuba_variant=None,
                display=DEFAULT_DISPLAY, progress=False, breakdown=DEFAULT_BREAKDOWN):
    """Mesh, solve, render and score one variant; a failure is recorded, not raised.

    The variant is meshed once; its error curve's points (``sweep``: bf_eps factors; None: the
    variant's own, ``sweep`` in the variants file, else :data:`DEFAULT_SWEEP`), its breakdown and
    the drawing of its mesh reuse that mesh.

    ``breakdown`` (one of :data:`BREAKDOWNS`): what the reconstruction and the visibility each
    contribute, apart from the mesh (``rec["breakdown"]``): with ``"displays"``, the same
    solution shown by every display of :data:`radiosity.reconstruct.DISPLAYS`; with ``"full"``,
    also the same mesh solved with :data:`BREAKDOWN_RAYS` shadow rays per link (shown by
    ``display``); each scored by the relMSE of the image and of the penumbra (and their
    bias-corrected values).

    Returns
    -------
    dict
        ``name``, ``mesher``, ``options``, ``solver``, ``description``, ``status``
        (``"ok"`` or ``"failed"``), ``error`` (when failed), ``metrics``, ``mesh``,
        ``time_s``, ``memory`` (:class:`radiosity.stats.MemoryStats` of the variant's own run),
        ``sweep`` (the error curve over bf_eps; a point that failed has an ``error``), ``files``.
    """
    from radiosity.io import write_exr, write_json, write_png
    from radiosity.pipeline import run

    if breakdown not in BREAKDOWNS:
        raise ValueError(f"breakdown must be one of {', '.join(BREAKDOWNS)}, not {breakdown!r}")
    rec = {"name": variant.name, "mesher": variant.mesher, "options": dict(variant.options),
           "solver": dict(variant.solver), "description": variant.description, "status": "ok"}
    try:
        opts = solver_options(variant, seed=seed, mitsuba_variant=mitsuba_variant)
        res = run(ctx.scene, variant.mesher, mesher_options=variant.options, options=opts, display=display,
                  progress=progress)
        st = res.stats
        rec["memory"] = st.memory.to_json()
        t_score = time.perf_counter()
        metrics, flip_img = score(ctx, res.image)
        t_score = time.perf_counter() - t_score
        rec["metrics"] = metrics
        q = st.mesh.quality
        rec["mesh"] = {
            "initial_elements": q.get("elements"),
            "elements": st.solve.elements, "links": st.solve.links, "rays": st.solve.rays,
            "slivers": q.get("slivers"), "min_angle": q.get("min_angle"), "max_angle": q.get("max_angle"),
            "median_radius_ratio": q.get("median_radius_ratio"),
            "min_angle_histogram": q.get("min_angle_histogram"),
            "render_nonfinite_pixels": st.display.nonfinite_pixels,
        }
        if "segments" in st.mesh.details:
            rec["mesh"]["segments"] = st.mesh.details["segments"]
        rec["time_s"] = st.time_s.to_json()
        rec["time_s"]["score"] = t_score
        rec["energy"] = st.solve.energy.to_json()
        rec["bf_eps"] = opts.bf_eps
        files = {}
        if out_dir is not None:
            d = Path(out_dir) / "variants" / variant.name
            write_exr(d / "image.exr", res.image, header={"scene": ctx.scene.name, "variant": variant.name})
            write_png(d / "image.png", res.image)
            write_png(d / "flip.png", flip_img)
            write_json(d / "stats.json", st.to_json())
            files = {"image": f"variants/{variant.name}/image.png", "exr": f"variants/{variant.name}/image.exr",
                     "flip": f"variants/{variant.name}/flip.png", "stats": f"variants/{variant.name}/stats.json"}
            if _draw_mesh(ctx, res.mesh, d / "mesh.png"):
                files["mesh"] = f"variants/{variant.name}/mesh.png"
        rec["files"] = files
    except Exception as e:  # a failing variant is reported; the others still run
        rec["status"] = "failed"
        rec["error"] = f"{type(e).__name__}: {e}"
        rec["traceback"] = traceback.format_exc(limit=8)
        return rec
    if breakdown != "none":
        try:
            rec["breakdown"] = _breakdown(ctx, res, opts, display, metrics, mitsuba_variant,
                                          rays=breakdown == "full")
        except Exception as e:  # the variant's own result stands; the breakdown says what failed
            rec["breakdown"] = {"error": f"{type(e).__name__}: {e}"}
    rec["sweep"] = [_curve_point(opts.bf_eps, st, metrics)]
    if sweep is None:
        sweep = variant.sweep if variant.sweep is not None else DEFAULT_SWEEP
    for factor in sweep:
        o = solver_options(variant, seed=seed, mitsuba_variant=mitsuba_variant, bf_eps=opts.bf_eps * factor)
        try:
            r2 = run(ctx.scene, res.mesh, options=o, display=display, progress=False)
            m2, _ = score(ctx, r2.image, full=False)
            rec["sweep"].append(_curve_point(o.bf_eps, r2.stats, m2))
        except Exception as e:  # the variant's own result stands; the point is reported
            rec["sweep"].append({"bf_eps": o.bf_eps, "error": f"{type(e).__name__}: {e}"})
    rec["sweep"].sort(key=lambda p: (p.get("elements", math.inf), p["bf_eps"]))
    return rec


def _short(metrics):
    pen = metrics["penumbra"] or {}
    return {"relmse": metrics["image"]["relmse"], "relmse_unbiased": metrics["image"].get("relmse_unbiased"),
            "penumbra_relmse": pen.get("relmse", float("nan")),
            "penumbra_relmse_unbiased": pen.get("relmse_unbiased", float("nan"))}


def _breakdown(ctx, res, opts, display, metrics, mitsuba_variant, rays=True):
    """The breakdown of :func:`run_variant`: ``display`` (each display's scores, the same
    solution) and ``rays`` (the rays per link -> scores with ``display``; the variant's own
    count only, unless ``rays``)."""
    import dataclasses

    from radiosity.pipeline import run
    from radiosity.reconstruct import DISPLAYS, reconstruct
    from radiosity.render import render_reconstruction

    out = {"display": {}, "rays": {}, "main_display": display}
    for d in DISPLAYS:
        if d == display:
            out["display"][d] = _short(metrics)
            continue
        img, _ = render_reconstruction(ctx.scene, reconstruct(res.solution, d), spp=16, seed=opts.seed,
                                       variant=mitsuba_variant)
        out["display"][d] = _short(score(ctx, img, full=False)[0])
    out["rays"][str(opts.rays_per_link)] = _short(metrics)
    if rays and opts.rays_per_link != BREAKDOWN_RAYS:
        r2 = run(ctx.scene, res.mesh, options=dataclasses.replace(opts, rays_per_link=BREAKDOWN_RAYS),
                 display=display, progress=False)
        out["rays"][str(BREAKDOWN_RAYS)] = dict(_short(score(ctx, r2.image, full=False)[0]),
                                                elements=r2.stats.solve.elements, links=r2.stats.solve.links,
                                                time_s=r2.stats.time_s.total)
    return out


def _curve_point(bf_eps, stats, metrics):
    pen = metrics["penumbra"] or {}
    return {"bf_eps": bf_eps, "elements": stats.solve.elements, "links": stats.solve.links,
            "time_s": stats.time_s.total, "relmse": metrics["image"]["relmse"],
            "relmse_unbiased": metrics["image"].get("relmse_unbiased", float("nan")),
            "penumbra_relmse": pen.get("relmse", float("nan")),
            "penumbra_relmse_unbiased": pen.get("relmse_unbiased", float("nan"))}


def at_equal_elements(records, *, key="penumbra_relmse"):
    """Each variant's ``key`` against the uniform grid's at the same number of elements.

    The baseline is the ``uniform`` variant with the same solver settings but bf_eps (the same
    visibility and reconstruction; else the plain one); its error curve over bf_eps is
    interpolated in log-log at the variant's element count. Sets ``rec["vs_uniform"]`` =
    {``baseline``, ``elements``, ``uniform``, ``ratio`` (variant / uniform; below 1: the variant
    is better), ``inside`` (whether the count lies within the uniform curve's range, else the value is extrapolated)}.
    """
    ok = [r for r in records if r["status"] == "ok"]
    uniforms = [r for r in ok if r["mesher"] == "uniform" and not r["options"]]
    def settings(rec):
        return {k: v for k, v in rec["solver"].items() if k != "bf_eps"}

    for r in ok:
        cands = [u for u in uniforms if settings(u) == settings(r)] or [u for u in uniforms if not settings(u)]
        if not cands:
            continue
        u = cands[0]
        pts = sorted((p["elements"], p[key]) for p in u["sweep"] if "error" not in p and p[key] > 0)
        if len(pts) < 2:
            continue
        x = np.log([p[0] for p in pts])
        y = np.log([p[1] for p in pts])
        n = r["mesh"]["elements"]
        lx = math.log(n)
        j = int(np.clip(np.searchsorted(x, lx), 1, len(x) - 1))
        val = math.exp(y[j - 1] + (y[j] - y[j - 1]) * (lx - x[j - 1]) / max(x[j] - x[j - 1], 1e-12))
        own = get_metric(r, key)
        r["vs_uniform"] = {"baseline": u["name"], "elements": n, "uniform": val,
                           "ratio": own / val if val > 0 else float("nan"),
                           "inside": bool(x[0] <= lx <= x[-1])}


def get_metric(rec, key):
    where, name = ("penumbra", "relmse") if key == "penumbra_relmse" else ("image", key)
    return (rec["metrics"].get(where) or {}).get(name, float("nan"))


def _draw_mesh(ctx, mesh, path):
    """A variant's initial mesh on the report's surface, with its shadows, as a PNG."""
    from radiosity import drawing

    d = drawing.surface_drawing(ctx.scene, mesh, ctx.draw_surface)
    drawing.to_png(d, path, 520)
    return path


# ----------------------------------------------------------------------------
# Equal-time path tracing
# ----------------------------------------------------------------------------

def path_tracing_curve(ctx: Context, spp_list=DEFAULT_PT_SPP, *, seed=1000, mitsuba_variant=None, progress=False,
                       repeats=2, repeat_below_s=2.0):
    """Time Mitsuba path tracing of the scene at each sample count and score it.

    Seeds differ from the reference's, so the errors are those of independent images. A
    1-spp render first compiles the kernels; its time is reported apart. A count whose render
    takes under ``repeat_below_s`` seconds is rendered ``repeats`` times and timed by the
    fastest (a busy machine only slows a render down, and short renders suffer most).

    Returns
    -------
    dict
        ``points``: list of {``spp``, ``seconds``, ``relmse``, ``penumbra_relmse``, their
        bias-corrected values ``relmse_unbiased`` and ``penumbra_relmse_unbiased``, ``flip``};
        ``fit`` (see :func:`fit_curve`); ``compile_s``; ``reference_relvar`` (the reference's
        own relative variance over the image and over the penumbra).
    """
    from radiosity import backend
    from radiosity.mitsuba_scene import path_scene, render
    from radiosity.progress import Progress

    mi = backend.mitsuba(mitsuba_variant)
    ms = path_scene(mi, ctx.scene, 1)
    t0 = time.perf_counter()
    render(mi, ms, seed=seed - 1, spp=1)
    compile_s = time.perf_counter() - t0
    pts = []
    pen = ctx.masks.any_penumbra
    var = ctx.reference.variance
    with Progress("path tracing", len(spp_list), enabled=None if progress else False) as bar:
        for k, spp in enumerate(spp_list):
            sec = math.inf
            for _rep in range(max(1, repeats)):
                t0 = time.perf_counter()
                img = render(mi, ms, seed=seed + k, spp=int(spp))
                sec = min(sec, time.perf_counter() - t0)
                if sec >= repeat_below_s:
                    break
            pts.append({"spp": int(spp), "seconds": sec, "relmse": M.relmse(ctx.image, img),
                        "relmse_unbiased": M.relmse_unbiased(ctx.image, img, variance=var),
                        "penumbra_relmse": M.relmse(ctx.image, img, mask=pen) if pen is not None else float("nan"),
                        "penumbra_relmse_unbiased": M.relmse_unbiased(ctx.image, img, variance=var, mask=pen)
                        if pen is not None else float("nan"),
                        "flip": M.flip(ctx.image, img, parameters=ctx.flip_params)})
            bar.update(k + 1, f"{spp} spp")
    relvar = {"image": M.reference_relvar(ctx.image, var),
              "penumbra": M.reference_relvar(ctx.image, var, mask=pen) if pen is not None else float("nan")}
    return {"points": pts, "compile_s": compile_s, "fit": fit_curve(pts), "reference_relvar": relvar}


def fit_curve(points):
    """Models of path tracing's error and time against the sample count ``n``.

    * error: ``relMSE_unbiased = c / n`` (Monte Carlo: the variance falls as 1/n; the
      reference's own noise removed), ``c`` by least squares in log space over the points
      with a positive value, for ``relmse`` and ``penumbra_relmse``;
    * time: ``seconds = a + b n`` by least squares;
    * for the plots, the free log-log slope of relMSE against seconds over the larger half of
      the sample counts (about -1; below 8 spp a render's fixed cost bends it).

    Returns
    -------
    dict
        ``time`` {``a``, ``b``}; per key {``c``, ``slope``, ``intercept``}.
    """
    pts = sorted(points, key=lambda p: p["spp"])
    n = np.array([p["spp"] for p in pts], dtype=float)
    t = np.array([p["seconds"] for p in pts], dtype=float)
    out = {}
    if len(pts) >= 2:
        b, a = np.polyfit(n, t, 1)
        out["time"] = {"a": float(max(a, 0.0)), "b": float(b)}
    upper = pts[len(pts) // 2:] if len(pts) >= 4 else pts
    for key in ("relmse", "penumbra_relmse"):
        e = np.array([p.get(key + "_unbiased", p[key]) for p in pts], dtype=float)
        ok = np.isfinite(e) & (e > 0)
        if not ok.any():
            continue
        entry = {"c": float(np.exp(np.mean(np.log(e[ok] * n[ok]))))}
        eu = np.array([p[key] for p in upper], dtype=float)
        tu = np.array([p["seconds"] for p in upper], dtype=float)
        okk = np.isfinite(eu) & (eu > 0)
        if okk.sum() >= 2:
            slope, icpt = np.polyfit(np.log(tu[okk]), np.log(eu[okk]), 1)
            entry.update(slope=float(slope), intercept=float(icpt))
        out[key] = entry
    return out


def equal_time(curve, key, value):
    """Seconds of path tracing for ``key`` (``relmse`` or ``penumbra_relmse``) to reach ``value``.

    ``value`` is a bias-corrected error (the reference's own noise removed); the sample count
    that reaches it is ``c / value`` and its time ``a + b n`` (:func:`fit_curve`).
    ``extrapolated`` says whether that count lies outside the measured ones; a value at or
    below zero (within the reference's noise) needs unbounded time.
    """
    fit = curve["fit"].get(key)
    tm = curve["fit"].get("time")
    if fit is None or tm is None or not math.isfinite(value):
        return {"seconds": float("nan"), "spp": float("nan"), "extrapolated": True}
    if value <= 0:
        return {"seconds": math.inf, "spp": math.inf, "extrapolated": True}
    n = fit["c"] / value
    spps = [p["spp"] for p in curve["points"]]
    return {"seconds": tm["a"] + tm["b"] * n, "spp": n, "extrapolated": not (min(spps) <= n <= max(spps))}


def versions():
    import importlib.metadata as md

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("radiosity", "mitsuba", "drjit", "numpy", "scipy", "manifold3d", "triangle", "scikit-image",
                "flip-evaluator", "matplotlib"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def compare(scene, variants, out_dir, *, pt_spp=DEFAULT_PT_SPP, sweep=None, seed=0, mitsuba_variant=None,
            display=DEFAULT_DISPLAY, progress=True, variants_file=None, log=print, breakdown=DEFAULT_BREAKDOWN):
    """Run every variant, score it, time path tracing, and write the report into ``out_dir``.

    Returns
    -------
    dict
        The content of ``report.json``.
    """
    from radiosity import backend

    from . import report

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    log(f"[compare] {scene.name}: loading the reference and rendering shadow masks")
    ctx = prepare(scene, variant=mitsuba_variant)
    records = []
    for n, v in enumerate(variants):
        log(f"[compare] variant {n + 1}/{len(variants)}: {v.name} ({v.label()})")
        t0 = time.perf_counter()
        rec = run_variant(ctx, v, out_dir=out_dir, sweep=sweep, seed=seed, mitsuba_variant=mitsuba_variant,
                          display=display, progress=progress, breakdown=breakdown)
        if rec["status"] == "ok":
            m = rec["metrics"]
            log(f"[compare]   {rec['mesh']['elements']} elements, {rec['mesh']['links']} links, "
                f"relMSE {m['image']['relmse']:.3g}, "
                f"penumbra relMSE {(m['penumbra'] or {}).get('relmse', math.nan):.3g}, "
                f"FLIP {m['image']['flip']:.3g}, {time.perf_counter() - t0:.1f} s")
        else:
            log(f"[compare]   failed: {rec['error']}")
        records.append(rec)
    at_equal_elements(records)
    curve, pt_error = None, None
    if pt_spp:
        log(f"[compare] timing path tracing at {', '.join(map(str, pt_spp))} spp")
        try:
            curve = path_tracing_curve(ctx, pt_spp, mitsuba_variant=mitsuba_variant, progress=progress)
        except Exception as e:  # the variants' results stand; the report says what failed
            pt_error = f"{type(e).__name__}: {e}"
            log(f"[compare]   path tracing failed: {pt_error}")
        for rec in records if curve else ():
            if rec["status"] != "ok":
                continue
            rec["equal_time"] = {}
            for key, where in (("relmse", "image"), ("penumbra_relmse", "penumbra")):
                et = equal_time(curve, key, (rec["metrics"][where] or {}).get("relmse_unbiased", math.nan))
                sec = et["seconds"]
                et["speedup"] = sec / rec["time_s"]["total"] if math.isfinite(sec) else sec
                rec["equal_time"][key] = et
    ref = ctx.reference
    data = {
        "scene": scene.name,
        "scene_hash": scene.digest,
        "reference": {"path": str(ref.path), "spp": ref.meta.get("spp"), "resolution": ref.meta.get("resolution"),
                      "rel_stderr": ref.meta.get("rel_stderr"), "render_time_s": ref.meta.get("render_time_s")},
        "settings": {"seed": seed, "display": display,
                     "sweep_factors": None if sweep is None else list(sweep), "pt_spp": list(pt_spp or []),
                     "mitsuba_variant": mitsuba_variant or backend.DEFAULT_VARIANT,
                     "variants_file": str(variants_file) if variants_file else None,
                     "flip_parameters": ctx.flip_params},
        "formulas": M.FORMULAS,
        "masks": {"method": ctx.masks.method, "note": ctx.masks.note, "emitters": ctx.masks.summary(),
                  "penumbra_pixels": int(ctx.masks.any_penumbra.sum()) if ctx.masks.penumbra else 0,
                  "umbra_pixels": int(ctx.masks.any_umbra.sum()) if ctx.masks.umbra else 0,
                  "reference_boundary_pixels": int(ctx.reference_edges.sum()),
                  "drawn_surface": scene.surfaces[ctx.draw_surface].name},
        "versions": versions(),
        "variants": records,
        "path_tracing": curve,
        "path_tracing_error": pt_error,
        "time_s": {"prepare": ctx.seconds, "total": time.perf_counter() - t_start},
    }
    report.write_report(data, ctx, out_dir)
    data["time_s"]["total"] = time.perf_counter() - t_start
    return data
