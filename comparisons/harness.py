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

from radiosity.options import DEFAULT_DISPLAY

from . import metrics as M
from . import registry
from .masks import shadow_masks
from .pathtracing import (  # noqa: F401 - the harness's API
    DEFAULT_PT_SPP,
    DenoiserError,
    equal_time,
    fit_curve,
    path_tracing_assemble,
    path_tracing_curve,
    path_tracing_points,
)
from .variants import Variant

#: bf_eps factors of each variant's error curve (the default point is the variant's own bf_eps)
DEFAULT_SWEEP = (10.0, 3.0)
#: the display of the comparison, unless told otherwise (radiosity.display.reconstruct.display_names)
#: shadow rays per link of the breakdown's visibility run (against the variant's own, 16 by default)
BREAKDOWN_RAYS = 128
#: how much of the breakdown to compute: nothing; every display of the variant's own solution
#: (cheap: no new solve); also the same mesh solved with BREAKDOWN_RAYS rays per link
BREAKDOWNS = ("none", "displays", "full")
DEFAULT_BREAKDOWN = "displays"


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


def prepare(scene, *, reference=None, variant=None, draw_surface=None, warm=True) -> Context:
    """Load the reference (a clear error when missing or stale) and build the masks; ``warm``:
    also compile the solver's kernels in this process (:func:`warm_up`)."""
    from radiosity.display.image import surface_labels
    from radiosity.references.render import load_reference

    t0 = time.perf_counter()
    ref = reference if reference is not None else load_reference(scene)
    h, w = ref.image.shape[:2]
    if tuple(scene.camera.resolution) != (w, h):
        from radiosity.references.render import ReferenceError, regenerate_command, scene_argument

        raise ReferenceError(f"reference {ref.path} is {w}x{h} but scene {scene.name!r} renders at "
                             f"{scene.camera.resolution[0]}x{scene.camera.resolution[1]}; render it again with: "
                             f"{regenerate_command(scene_argument(scene))}")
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
    if warm:
        warm_up(scene, variant)
    return Context(scene, ref, labels, masks, M.flip_parameters(ref.image), exclude, region, ref_edges,
                   int(draw_surface), time.perf_counter() - t0)


def warm_up(scene, mitsuba_variant=None):
    """One coarse solve and render, so that no variant's time includes compiling the kernels (Dr.Jit's,
    and the compiled loops of the solver and the display, or loading them from their cache); the
    triangulating meshers' loops on two crossing segments."""
    from radiosity.meshers.cdt import split_segments
    from radiosity.pipeline import run
    from radiosity.solver.options import SolveOptions

    run(scene, "uniform", options=SolveOptions(bf_eps=1e-2, max_rounds=1, variant=mitsuba_variant), spp=4,
        progress=False)
    split_segments(np.array([[[0.0, 0.0], [1.0, 1.0]], [[1.0, 0.0], [0.0, 1.0]]]), 1e-9)


def score(ctx: Context, image, *, full=True):
    """Metrics of ``image`` against the reference.

    Returns
    -------
    metrics : dict
        ``image``, ``penumbra``, ``umbra`` (each :func:`comparisons.metrics.image_metrics`),
        ``boundary`` (:func:`comparisons.metrics.boundary_distances`) and ``per_emitter``
        (penumbra and umbra relMSE and FLIP of each emitter cluster), ``bias``
        (:func:`comparisons.metrics.bias_figures`, with each surface's name). With ``full=False``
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
    out["bias"] = M.bias_figures(ref, image, ctx.labels, penumbra=pen)
    for srf in out["bias"]["surfaces"]:
        srf["name"] = ctx.scene.surfaces[srf["surface"]].name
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
    from radiosity.solver.options import SolveOptions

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
    solution shown by every display of :func:`radiosity.display.reconstruct.display_names`; with ``"full"``,
    also the same mesh solved with :data:`BREAKDOWN_RAYS` shadow rays per link (shown by
    ``display``); each scored by the relMSE of the image and of the penumbra (and their
    bias-corrected values).

    Returns
    -------
    dict
        ``name``, ``mesher``, ``options``, ``solver``, ``description``, ``status``
        (``"ok"`` or ``"failed"``), ``error`` (when failed), ``metrics``, ``mesh``,
        ``time_s``, ``memory`` (:class:`radiosity.io.runstats.MemoryStats` of the variant's own run),
        ``sweep`` (the error curve over bf_eps; a point that failed has an ``error``), ``files``.
    """
    from radiosity.io.files import write_exr, write_json, write_png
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
            if _draw_mesh(ctx, res.mesh, d / "mesh.png", label=variant.name):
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

    from radiosity.display.image import render_reconstruction
    from radiosity.display.reconstruct import display_names, reconstruct
    from radiosity.pipeline import run

    out = {"display": {}, "rays": {}, "main_display": display}
    for d in display_names():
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


def at_equal_elements(records, *, key="penumbra_relmse_unbiased"):
    """Each variant's ``key`` against the uniform grid's at the same number of elements.

    ``key`` is a metric of the registry (:data:`comparisons.registry.METRICS`) that the error curve's
    points also hold under its name: ``penumbra_relmse_unbiased`` (the default) or ``penumbra_relmse``.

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
        pts = sorted((p["elements"], p[key]) for p in u["sweep"] if "error" not in p and p.get(key, 0) > 0)
        if len(pts) < 2:
            continue
        x = np.log([p[0] for p in pts])
        y = np.log([p[1] for p in pts])
        n = r["mesh"]["elements"]
        lx = math.log(n)
        j = int(np.clip(np.searchsorted(x, lx), 1, len(x) - 1))
        val = math.exp(y[j - 1] + (y[j] - y[j - 1]) * (lx - x[j - 1]) / max(x[j] - x[j - 1], 1e-12))
        own = registry.number(r, key)
        own = float("nan") if own is None else own
        r["vs_uniform"] = {"baseline": u["name"], "elements": n, "uniform": val,
                           "ratio": own / val if val > 0 else float("nan"),
                           "inside": bool(x[0] <= lx <= x[-1])}


def _draw_mesh(ctx, mesh, path, label=None):
    """A variant's initial mesh on the report's surface, with its shadows, as a PNG titled ``label``."""
    from radiosity.display import drawing

    d = drawing.surface_drawing(ctx.scene, mesh, ctx.draw_surface, label=label)
    drawing.to_png(d, path, 520)
    return path


def versions():
    """The report's versions: Python, the platform, this package, every library that shapes results
    (:data:`radiosity.runtime.backend.RESULT_LIBRARIES`, the list the sweep's cache key hashes) and the tools
    that draw and distribute."""
    import importlib.metadata as md

    from radiosity.runtime.backend import library_versions

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("radiosity", "matplotlib", "dask", "distributed"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return {**out, **library_versions()}


# ----------------------------------------------------------------------------
# Tasks (run on the executor's workers)
# ----------------------------------------------------------------------------

_warm = set()


def _warm_once(ctx, mitsuba_variant):
    """:func:`warm_up` once per worker process, scene and Mitsuba variant (not in any task's time)."""
    key = (ctx.scene.digest, mitsuba_variant)
    if key not in _warm:
        warm_up(ctx.scene, mitsuba_variant)
        _warm.add(key)


def variant_task(ctx, variant, kwargs):
    """:func:`run_variant` on a worker: ``-> (record, files)``, ``files`` the bytes of the
    variant's output files by their path under the report folder (written by the client, so
    that workers need no shared file system)."""
    import tempfile

    _warm_once(ctx, kwargs.get("mitsuba_variant"))
    with tempfile.TemporaryDirectory(prefix="radiosity-variant-") as tmp:
        rec = run_variant(ctx, variant, out_dir=tmp, **kwargs)
        files = {p.relative_to(tmp).as_posix(): p.read_bytes() for p in sorted(Path(tmp).rglob("*")) if p.is_file()}
    return rec, files


def path_tracing_task(ctx, spp_list, indices, kwargs):
    """:func:`path_tracing_points` on a worker (its kernels compiled once per process)."""
    return path_tracing_points(ctx, spp_list, indices, **kwargs)


def _equal_times(rec, curve, dcurve):
    """``rec["equal_time"]`` and ``rec["equal_time_denoised"]``: for the image's and the penumbra's
    noise-corrected relMSE, :func:`equal_time` with the speed-up over the variant's total time and,
    where path tracing had not reached the variant's error by its last point, the measured lower
    bound of the speed-up."""
    for field, c in (("equal_time", curve), ("equal_time_denoised", dcurve)):
        if c is None:
            continue
        rec[field] = {}
        total = rec["time_s"]["total"]
        for key, where in (("relmse", "image"), ("penumbra_relmse", "penumbra")):
            et = equal_time(c, key, (rec["metrics"][where] or {}).get("relmse_unbiased", math.nan))
            sec = et["seconds"]
            et["speedup"] = sec / total if math.isfinite(sec) else sec
            lb = et.get("lower_bound_seconds")
            et["speedup_lower_bound"] = lb / total if lb is not None else None
            rec[field][key] = et


def _assess(ctx, records, files, log):
    """:func:`comparisons.uncertainty.assess` of the records, from the images in ``files``; a
    failure is the assessment's own (``{"error": ...}``), never the report's."""
    import tempfile

    from radiosity.io.files import read_exr

    from .uncertainty import assess

    try:
        images = {}
        with tempfile.TemporaryDirectory(prefix="radiosity-assess-") as tmp:
            for r in records:
                data = files.get(f"variants/{r['name']}/image.exr") if r["status"] == "ok" else None
                if data:
                    path = Path(tmp) / f"{len(images)}.exr"
                    path.write_bytes(data)
                    images[r["name"]] = read_exr(path)
        return assess(ctx, records, images)
    except Exception as e:  # the intervals are lost, not the report
        log(f"[compare] the intervals failed: {type(e).__name__}: {e}")
        return {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc(limit=8)}


def _write_files(out_dir, files):
    from radiosity.io.files import atomic_path

    for rel, data in files.items():
        path = Path(out_dir) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(data)


def _previous_costs(out_dir):
    """Task key -> seconds it took in the report already in ``out_dir`` (the order of this run)."""
    import json

    try:
        old = json.loads((Path(out_dir) / "report.json").read_text(encoding="utf-8"))
        return {k: float(v) for k, v in (old.get("executor") or {}).get("task_seconds", {}).items()}
    except (OSError, ValueError, TypeError, AttributeError):
        return {}


def _task_info(outcome):
    return {"host": outcome.host, "cores": outcome.cores, "shared_cores": outcome.shared, "wall_s": outcome.wall_s}


def _failed_record(variant, outcome):
    return {"name": variant.name, "mesher": variant.mesher, "options": dict(variant.options),
            "solver": dict(variant.solver), "description": variant.description, "status": "failed",
            "error": outcome.error, "traceback": outcome.traceback, "task": _task_info(outcome)}


def _say(message):
    print(message, flush=True)


def _log_record(log, rec, wall):
    if rec["status"] == "ok":
        m = rec["metrics"]
        log(f"[compare]   {rec['name']}: {rec['mesh']['elements']} elements, {rec['mesh']['links']} links, "
            f"relMSE {m['image']['relmse']:.3g}, "
            f"penumbra relMSE {(m['penumbra'] or {}).get('relmse', math.nan):.3g}, "
            f"FLIP {m['image']['flip']:.3g}, {wall:.1f} s")
    else:
        log(f"[compare]   {rec['name']}: failed: {rec['error']}")


def seed_task(ctx, variant, kwargs):
    """One more seed of a variant on a worker: its default point only, no files: ``-> (seed's
    figures, None)`` (:func:`seed_figures`)."""
    _warm_once(ctx, kwargs.get("mitsuba_variant"))
    rec = run_variant(ctx, variant, **dict(kwargs, sweep=(), breakdown="none"))
    if rec["status"] != "ok":
        raise RuntimeError(rec["error"])
    return seed_figures(rec), None


def seed_figures(rec):
    """The figures of a variant's record that the seeds' spread is given for."""
    m = rec["metrics"]
    return {"penumbra": (m.get("penumbra") or {}).get("relmse_unbiased"),
            "umbra": (m.get("umbra") or {}).get("relmse_unbiased"),
            "image": m["image"].get("relmse_unbiased"), "flip": m["image"].get("flip"),
            "hd95_px": (m.get("boundary") or {}).get("hd95_px"), "elements": rec["mesh"]["elements"],
            "total_s": rec["time_s"]["total"]}


#: the seeds of a comparison: the first is solved in full (error curves, breakdown, files), the
#: others at each variant's default point, for the spread over seeds
DEFAULT_SEEDS = (0, 1, 2)


def compare(scene, variants, out_dir, *, pt_spp=DEFAULT_PT_SPP, sweep=None, seed=0, mitsuba_variant=None,
            display=DEFAULT_DISPLAY, progress=True, variants_file=None, log=None, breakdown=DEFAULT_BREAKDOWN,
            executor=None, reference=None, denoise=True, overwrite=False, seeds=None, default_variant=None,
            thresholds=None):
    """Run every variant, score it, time path tracing, and write the report into ``out_dir``.

    ``seeds``: the seeds every variant runs at (default ``(seed,)``); the first is the main one
    (error curves, breakdown, images), the others give each headline figure's spread over seeds.
    The main seed's images give the intervals and the verdicts (:mod:`comparisons.uncertainty`).

    ``out_dir`` is checked first and written whole at the end (:func:`radiosity.io.files.atomic_dir`): a
    folder holding files this project did not write is refused unless ``overwrite``, and those
    files are never removed.

    Every variant and each path-tracing curve (plain, and denoised unless ``denoise`` is False)
    is a task of ``executor`` (an entered :class:`comparisons.executor.Executor`; None: in this
    process, one after another). The metrics do not depend on the executor; the timings are
    those of each task on its worker's cores (the report says how many). A task that fails, or
    whose worker dies, is a failed row of the report; the report is written whatever happens.

    ``reference``: a :class:`radiosity.references.render.Reference` to score against instead
    of the committed one (:func:`load_user_reference`).

    ``thresholds``: ``(variant name, [Limit], source)`` (:func:`comparisons.thresholds.load_thresholds`):
    the limits are held against that variant's record, ``data["thresholds"]`` says which hold,
    and ``thresholds.xml`` (JUnit) is written beside the report.

    Returns
    -------
    dict
        The content of ``report.json``.
    """
    from radiosity.io.files import atomic_dir, check_output_folder
    from radiosity.runtime import backend

    from . import report
    from .executor import Executor, Task

    t_start = time.perf_counter()
    out_dir = check_output_folder(out_dir, overwrite=overwrite)
    log = log or _say
    ex = Executor(workers=0) if executor is None else executor
    log(f"[compare] {scene.name}: loading the reference and rendering shadow masks")
    ctx = prepare(scene, reference=reference, variant=mitsuba_variant, warm=ex.local)
    costs = _previous_costs(out_dir)
    log(f"[compare] {len(variants)} variants{' and path tracing' if pt_spp else ''} on {ex.describe()}")
    shared = ex.share(ctx)
    kw = dict(sweep=sweep, seed=seed, mitsuba_variant=mitsuba_variant, display=display, breakdown=breakdown,
              progress=progress and ex.local)
    seeds = [int(seed)] if seeds is None else [int(x) for x in seeds]
    seed = seeds[0]
    kw["seed"] = seed
    tasks = [Task(f"variant:{v.name}", variant_task, (shared, v, kw), cost=costs.get(f"variant:{v.name}", 10.0))
             for v in variants]
    for s_ in seeds[1:]:
        tasks += [Task(f"seed:{s_}:{v.name}", seed_task, (shared, v, dict(kw, seed=s_, progress=False)),
                       cost=costs.get(f"seed:{s_}:{v.name}", 5.0)) for v in variants]
    pt_kinds = [("path_tracing", False)] + ([("path_tracing_denoised", True)] if denoise else []) if pt_spp else []
    spp_list = list(pt_spp or [])
    # one task per sample count (both curves from the same render): the long renders spread over the workers
    for k, n in enumerate(spp_list):
        tasks.append(Task(f"pt:{n}", path_tracing_task,
                          (shared, spp_list, [k], dict(mitsuba_variant=mitsuba_variant, denoise=denoise)),
                          cost=costs.get(f"pt:{n}", 0.3 * n)))
    by_key = {f"variant:{v.name}": v for v in variants}

    def done(o):
        if o.key in by_key:
            if o.ok:
                _log_record(log, o.value[0], o.wall_s or math.nan)
            else:
                log(f"[compare]   {by_key[o.key].name}: failed: {o.error}")
        elif o.key.startswith("seed:"):
            if not o.ok:
                log(f"[compare]   {o.key[5:]}: failed: {o.error}")
        else:
            what = f"path tracing{' (and denoised)' if denoise else ''} at {o.key[3:]} spp"
            log(f"[compare]   {what}: failed: {o.error}" if not o.ok else f"[compare]   {what}: {o.wall_s:.1f} s")

    outcomes = ex.run(tasks, label="compare", progress=None if progress and not ex.local else False, on_done=done)
    records, files, extra = [], {}, {}
    points, pt_errors, compile_s = {}, {}, {}
    for t, o in zip(tasks, outcomes):
        if t.key.startswith("seed:"):
            _, s_, name = t.key.split(":", 2)
            extra.setdefault(name, {})[int(s_)] = o.value[0] if o.ok else {"error": o.error}
            continue
        if t.key in by_key:
            if o.ok:
                rec, written = o.value
                files.update(written)
                rec["task"] = _task_info(o)
            else:
                rec = _failed_record(by_key[t.key], o)
            records.append(rec)
            continue
        n = t.key[3:]
        for kind, dn in pt_kinds:
            if o.ok:
                points.setdefault(kind, []).extend(o.value[0]["denoised" if dn else "plain"])
                compile_s[kind] = max(compile_s.get(kind, 0.0), o.value[1])
            else:
                pt_errors.setdefault(kind, []).append(f"{n} spp: {o.error}")
    # every part after the tasks is guarded: a part that fails is named in the report, which is written
    failures = {}

    def guard(part, fn, *a):
        try:
            return fn(*a)
        except Exception as e:
            failures[part] = f"{type(e).__name__}: {e}"
            log(f"[compare] {part} failed: {failures[part]}")
            return None

    curves = {}
    for kind, dn in pt_kinds:
        if len(points.get(kind, [])) >= 2:  # a curve with a missing point still stands; the report says so
            c = guard(f"the {kind.replace('_', ' ')} curve", path_tracing_assemble, ctx, points[kind],
                      compile_s[kind], dn)
            if c is not None:
                curves[kind] = c
    pt_errors = {k: "; ".join(v) for k, v in pt_errors.items()}
    for rec in records:
        if rec["status"] == "ok":
            rec["seeds"] = {seed: seed_figures(rec), **extra.get(rec["name"], {})}
    guard("the comparison at equal elements", at_equal_elements, records)
    assessment = _assess(ctx, records, files, log)
    curve = curves.get("path_tracing")
    dcurve = curves.get("path_tracing_denoised")
    for rec in records:
        if rec["status"] == "ok":
            guard(f"the equal times of {rec['name']}", _equal_times, rec, curve, dcurve)
    ref = ctx.reference
    cores = sorted({o.cores for o in outcomes if o.cores})
    data = {
        "scene": scene.name,
        "scene_hash": scene.digest,
        "reference": {"path": str(ref.path), "spp": ref.meta.get("spp"), "resolution": ref.meta.get("resolution"),
                      "sampler": ref.meta.get("sampler"), "passes": ref.meta.get("passes"),
                      "noise": {"penumbra": M.reference_relvar(ref.image, ref.variance, mask=ctx.masks.any_penumbra)
                                if ctx.masks.penumbra else None,
                                "image": M.reference_relvar(ref.image, ref.variance)},
                      "rel_stderr": ref.meta.get("rel_stderr"), "render_time_s": ref.meta.get("render_time_s"),
                      "scene_hash": ref.meta.get("scene_hash"),
                      "hash_checked": ref.meta.get("hash_checked", True),
                      "committed": ref.meta.get("committed", True)},
        "settings": {"seed": seed, "seeds": seeds, "default_variant": default_variant, "display": display,
                     "sweep_factors": None if sweep is None else list(sweep), "pt_spp": list(pt_spp or []),
                     "denoise": bool(denoise and pt_spp),
                     "mitsuba_variant": mitsuba_variant or backend.DEFAULT_VARIANT,
                     "variants_file": str(variants_file) if variants_file else None,
                     "flip_parameters": ctx.flip_params},
        "executor": {"where": ex.describe(), "workers": None if ex.local else len(ex.placement),
                     "cores_per_task": cores,
                     "timing": "each task timed by the wall clock on its worker's own cores (disjoint per worker "
                               "on each machine), one task per worker at a time",
                     "task_seconds": {o.key: o.wall_s for o in outcomes if o.ok and o.wall_s is not None},
                     "failed_tasks": {o.key: o.error for o in outcomes if not o.ok}},
        "formulas": M.FORMULAS,
        "masks": {"method": ctx.masks.method, "note": ctx.masks.note, "emitters": ctx.masks.summary(),
                  "penumbra_pixels": int(ctx.masks.any_penumbra.sum()) if ctx.masks.penumbra else 0,
                  "umbra_pixels": int(ctx.masks.any_umbra.sum()) if ctx.masks.umbra else 0,
                  "reference_boundary_pixels": int(ctx.reference_edges.sum()),
                  "drawn_surface": scene.surfaces[ctx.draw_surface].name},
        "versions": versions(),
        "variants": records,
        "path_tracing": curve,
        "path_tracing_error": pt_errors.get("path_tracing"),
        "path_tracing_denoised": dcurve,
        "path_tracing_denoised_error": pt_errors.get("path_tracing_denoised"),
        "uncertainty": assessment,
        "failures": failures,
        "time_s": {"prepare": ctx.seconds, "total": time.perf_counter() - t_start},
    }
    junit = None
    if thresholds is not None:
        from .thresholds import evaluate, junit_xml

        tv, limits, source = thresholds
        rec = next((r for r in records if r["name"] == tv), None)
        why = None if rec is not None and rec["status"] == "ok" else \
            f"variant {tv!r} " + ("did not run" if rec is None else f"failed: {rec.get('error')}")
        results = evaluate(rec, limits, missing=why)
        data["thresholds"] = {"variant": tv, "source": str(source), "results": results,
                              "passed": all(r["passed"] for r in results)}
        junit = junit_xml(scene.name, tv, results, source)
    with atomic_dir(out_dir, overwrite=overwrite, command="compare") as stage:
        _write_files(stage, files)
        if junit is not None:
            (Path(stage) / "thresholds.xml").write_text(junit, encoding="utf-8")
        report.write_report(data, ctx, stage)
    data["time_s"]["total"] = time.perf_counter() - t_start
    return data
