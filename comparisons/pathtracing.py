"""Path tracing in the equal-time race: Mitsuba's path tracer at a list of sample counts, plain and
denoised by Intel Open Image Denoise, each point timed and scored against the reference
(a :class:`comparisons.harness.Context`); the model of its error and time; the time it needs to
reach a given error.
"""

from __future__ import annotations

import math
import time

import numpy as np

from . import metrics as M

#: path-tracing sample counts of the equal-time curve (squares: the sampler's own grids)
DEFAULT_PT_SPP = (1, 4, 16, 64, 256, 1024)
#: an equal time whose sample count lies more than this many times past the last measured one is
#: said to be so in the report (it gives the measured lower bound first)
EXTRAPOLATION_LIMIT = 4.0


def pt_sampler():
    """The path tracer's pixel sampler: the references' (:data:`radiosity.references.render.SAMPLER`),
    the best unbiased one measured; the race is against path tracing as one would run it today."""
    from radiosity.references.render import SAMPLER

    return SAMPLER


def path_tracing_curve(ctx, spp_list=DEFAULT_PT_SPP, *, seed=1000, mitsuba_variant=None, progress=False,
                       repeats=2, repeat_below_s=2.0, denoise=False):
    """Time Mitsuba path tracing of the scene at each sample count and score it.

    Seeds differ from the reference's, so the errors are those of independent images. A
    1-spp render first compiles the kernels; its time is reported apart. A count whose render
    takes under ``repeat_below_s`` seconds is rendered ``repeats`` times and timed by the
    fastest (a busy machine only slows a render down, and short renders suffer most).

    ``denoise``: the curve of the competitor a renderer would use today instead: the same
    renders denoised by Intel Open Image Denoise (:mod:`pyoidn`, HDR) with albedo and normal
    images from a first-hit pass at the same spp (prefiltered by OIDN itself); a point's time
    is the render's, the auxiliary pass's and the denoiser's. (:func:`path_tracing_points`
    gives both curves from the same renders.)

    Returns
    -------
    dict
        ``points``: list of {``spp``, ``seconds``, ``relmse``, ``penumbra_relmse``, their
        bias-corrected values ``relmse_unbiased`` and ``penumbra_relmse_unbiased``, ``flip``};
        with ``denoise`` also ``render_s`` and ``denoise_s`` (the pass and the denoiser) per
        point; ``fit`` (see :func:`fit_curve`; for the denoised curve only its time model is
        meaningful, its errors are interpolated by :func:`equal_time`); ``compile_s``;
        ``reference_relvar`` (the reference's own relative variance over the image and over the
        penumbra); ``denoised``.
    """
    pts, compile_s = path_tracing_points(ctx, spp_list, range(len(spp_list)), seed=seed,
                                         mitsuba_variant=mitsuba_variant, progress=progress, repeats=repeats,
                                         repeat_below_s=repeat_below_s, denoise=denoise)
    kind = "denoised" if denoise else "plain"
    return path_tracing_assemble(ctx, pts[kind], compile_s, denoise)


_pt_scenes = {}


def _pt_scene(ctx, mitsuba_variant, denoise, seed):
    """The Mitsuba scene (and AOV integrator) of ``ctx``, loaded and compiled once per process:
    ``-> (mi, mscene, integrator, oidn, compile_s)``; ``compile_s`` is the first render's time
    (kernels compiled), 0 when it was done before."""
    from radiosity.runtime import backend
    from radiosity.scene.mitsuba_scene import aov_integrator, path_scene, render

    key = (ctx.scene.digest, mitsuba_variant, bool(denoise))
    if key in _pt_scenes:
        return (*_pt_scenes[key], 0.0)
    mi = backend.mitsuba(mitsuba_variant)
    ms = path_scene(mi, ctx.scene, 1, sampler=pt_sampler())
    integrator = aov_integrator(mi) if denoise else None
    oidn = _oidn() if denoise else None
    t0 = time.perf_counter()
    first = render(mi, ms, seed=seed - 1, spp=1)
    if denoise:
        _denoise(oidn, first, render(mi, ms, seed=seed - 1, spp=1, integrator=integrator))
    _pt_scenes[key] = (mi, ms, integrator, oidn)
    return mi, ms, integrator, oidn, time.perf_counter() - t0


def _pt_point(ctx, spp, img, seconds):
    pen = ctx.masks.any_penumbra
    var = ctx.reference.variance
    return {"spp": spp, "seconds": seconds, "relmse": M.relmse(ctx.image, img),
            "relmse_unbiased": M.relmse_unbiased(ctx.image, img, variance=var),
            "penumbra_relmse": M.relmse(ctx.image, img, mask=pen) if pen is not None else float("nan"),
            "penumbra_relmse_unbiased": M.relmse_unbiased(ctx.image, img, variance=var, mask=pen)
            if pen is not None else float("nan"),
            "flip": M.flip(ctx.image, img, parameters=ctx.flip_params)}


def path_tracing_points(ctx, spp_list, indices, *, seed=1000, mitsuba_variant=None, progress=False,
                        repeats=2, repeat_below_s=2.0, denoise=False):
    """The points of :func:`path_tracing_curve` for ``spp_list[k]``, ``k`` in ``indices`` (sample
    count ``k`` renders with seed ``seed + k``, so a point is the same whichever task computes
    it), plain and, with ``denoise``, denoised from the same renders: ``-> ({"plain": points,
    "denoised": points or None}, compile_s)``."""
    from radiosity.runtime.progress import Progress
    from radiosity.scene.mitsuba_scene import render

    mi, ms, integrator, oidn, compile_s = _pt_scene(ctx, mitsuba_variant, denoise, seed)
    plain, denoised = [], [] if denoise else None
    indices = list(indices)
    with Progress("path tracing", len(indices), enabled=None if progress else False) as bar:
        for n, k in enumerate(indices):
            spp = int(spp_list[k])
            sec, extra = math.inf, math.inf
            for _rep in range(max(1, repeats)):
                t0 = time.perf_counter()
                img = render(mi, ms, seed=seed + k, spp=spp)
                t1 = time.perf_counter()
                if denoise:
                    den = _denoise(oidn, img, render(mi, ms, seed=seed + k, spp=spp, integrator=integrator))
                    extra = min(extra, time.perf_counter() - t1)
                sec = min(sec, t1 - t0)
                if sec >= repeat_below_s:
                    break
            plain.append(_pt_point(ctx, spp, img, sec))
            if denoise:
                denoised.append(dict(_pt_point(ctx, spp, den, sec + extra), render_s=sec, denoise_s=extra))
            bar.update(n + 1, f"{spp} spp")
    return {"plain": plain, "denoised": denoised}, compile_s


def path_tracing_assemble(ctx, points, compile_s, denoise):
    """The curve of :func:`path_tracing_curve` from its points (any order)."""
    pen = ctx.masks.any_penumbra
    var = ctx.reference.variance
    pts = sorted(points, key=lambda p: p["spp"])
    relvar = {"image": M.reference_relvar(ctx.image, var),
              "penumbra": M.reference_relvar(ctx.image, var, mask=pen) if pen is not None else float("nan")}
    out = {"points": pts, "compile_s": compile_s, "fit": fit_curve(pts), "reference_relvar": relvar,
           "denoised": bool(denoise), "sampler": pt_sampler()}
    if denoise:
        out["denoiser"] = f"Intel Open Image Denoise through pyoidn {_version('pyoidn')} (RT filter, HDR, " \
                          "quality high; albedo and normal from a first-hit pass at the same spp)"
    return out


class DenoiserError(RuntimeError):
    """No working OIDN binding."""


def _oidn():
    try:
        import pyoidn
    except ImportError as e:
        raise DenoiserError(f"denoised path tracing needs the pyoidn package (Intel Open Image Denoise): {e}; "
                            "install it with: pip install pyoidn") from None
    return pyoidn


def _denoise(oidn, color, aux):
    """``color`` (h, w, 3) denoised with ``aux`` (h, w, 6), albedo and normal of
    :func:`radiosity.scene.mitsuba_scene.aov_integrator`."""
    c = np.ascontiguousarray(color[..., 0:3], dtype=np.float32)
    albedo = np.ascontiguousarray(np.clip(aux[..., 0:3], 0.0, 1.0), dtype=np.float32)
    normal = np.ascontiguousarray(np.clip(aux[..., 3:6], -1.0, 1.0), dtype=np.float32)
    return np.asarray(oidn.denoise(np.maximum(c, 0.0), albedo, normal, hdr=True), dtype=np.float32)


def _version(pkg):
    import importlib.metadata as md

    try:
        return md.version(pkg)
    except md.PackageNotFoundError:
        return None


def fit_curve(points):
    """Models of path tracing's error and time against the sample count ``n``.

    * error: ``relMSE_unbiased = c n^-alpha`` (the reference's own noise removed), by least squares
      in log space over the larger half of the sample counts with a positive value (a stratified
      sampler's error falls faster than the independent one's ``1 / n`` at first, then as ``1 / n``);
      ``alpha`` is kept in [0.5, 2];
    * time: ``seconds = a + b n`` by least squares;
    * for the plots, the free log-log slope of relMSE against seconds over the same points.

    Returns
    -------
    dict
        ``time`` {``a``, ``b``}; per key {``c``, ``alpha``, ``slope``, ``intercept``}.
    """
    pts = sorted(points, key=lambda p: p["spp"])
    n = np.array([p["spp"] for p in pts], dtype=float)
    t = np.array([p["seconds"] for p in pts], dtype=float)
    out = {}
    if len(pts) >= 2:
        b, a = np.polyfit(n, t, 1)
        out["time"] = {"a": float(max(a, 0.0)), "b": float(max(b, 0.0))}
    upper = slice(len(pts) // 2, None) if len(pts) >= 4 else slice(None)
    for key in ("relmse", "penumbra_relmse"):
        e = np.array([p.get(key + "_unbiased", p[key]) for p in pts], dtype=float)[upper]
        nn, tt = n[upper], t[upper]
        ok = np.isfinite(e) & (e > 0)
        if not ok.any():
            continue
        if ok.sum() >= 2:
            slope_n, icpt_n = np.polyfit(np.log(nn[ok]), np.log(e[ok]), 1)
            alpha = float(np.clip(-slope_n, 0.5, 2.0))
        else:
            alpha = 1.0
        entry = {"alpha": alpha, "c": float(np.exp(np.mean(np.log(e[ok]) + alpha * np.log(nn[ok]))))}
        if ok.sum() >= 2:
            slope, icpt = np.polyfit(np.log(tt[ok]), np.log(e[ok]), 1)
            entry.update(slope=float(slope), intercept=float(icpt))
        out[key] = entry
    return out


def equal_time(curve, key, value):
    """Seconds of path tracing for ``key`` (``relmse`` or ``penumbra_relmse``) to reach ``value``.

    ``value`` is a noise-corrected error (the reference's own noise removed). Between measured
    points the sample count and the time are interpolated log-log (``measured``). Past the last
    point the count is extrapolated, by the error model ``c n^-alpha`` of :func:`fit_curve` for plain
    path tracing, along the last segment's log-log slope of error against time for the denoised
    curve, which has no model (``extrapolated``); ``lower_bound_seconds`` is then the last point's
    time, which path tracing needs at least, and ``beyond`` how many times past the last measured
    count the extrapolation lies. An error at or below zero (within the reference's noise) needs
    unbounded time; one above the first point's error is reached within its time (an upper
    bound, ``upper_bound``, marked as extrapolated).

    Returns
    -------
    dict
        ``seconds``, ``spp``, ``extrapolated``, ``measured``, ``lower_bound_seconds``, ``beyond``.
    """
    nan = {"seconds": float("nan"), "spp": float("nan"), "extrapolated": True, "measured": False,
           "lower_bound_seconds": None, "beyond": None}
    pts = sorted((p["spp"], p["seconds"], p.get(key + "_unbiased", math.nan)) for p in curve["points"])
    pts = [x for x in pts if math.isfinite(x[2])]
    if not pts or not math.isfinite(value):
        return nan
    if value <= 0:
        return dict(nan, seconds=math.inf, spp=math.inf, lower_bound_seconds=pts[-1][1])
    if pts[0][2] <= value:  # reached within the first point: its time is an upper bound, marked
        return dict(nan, seconds=pts[0][1], spp=pts[0][0], upper_bound=True)
    for (n0, t0, e0), (n1, t1, e1) in zip(pts, pts[1:]):
        if e1 <= value < e0 and e1 > 0:
            f = math.log(e0 / value) / math.log(e0 / e1)
            return dict(nan, seconds=math.exp(math.log(t0) + f * math.log(t1 / t0)),
                        spp=math.exp(math.log(n0) + f * math.log(n1 / n0)), extrapolated=False, measured=True)
    n_last, t_last, _ = pts[-1]
    out = dict(nan, lower_bound_seconds=t_last)
    if not curve.get("denoised"):
        fit, tm = curve["fit"].get(key), curve["fit"].get("time")
        if fit is None or tm is None:
            return out
        log_n = (math.log(fit["c"]) - math.log(value)) / fit["alpha"]
        n = _exp(log_n)
        out.update(spp=n, seconds=tm["a"] + tm["b"] * n if math.isfinite(n) else math.inf)
    else:
        if len(pts) < 2:
            return dict(out, seconds=math.inf, spp=math.inf)
        (n0, t0, e0), (n1, t1, e1) = pts[-2], pts[-1]
        if not (0 < e1 < e0):
            return dict(out, seconds=math.inf, spp=math.inf)
        f = math.log(e0 / value) / math.log(e0 / e1)
        out.update(seconds=_exp(math.log(t0) + f * math.log(t1 / t0)), spp=_exp(math.log(n0) + f * math.log(n1 / n0)))
    out["beyond"] = out["spp"] / n_last if math.isfinite(out["spp"]) else math.inf
    return out


def _exp(x):
    """``exp(x)``, infinite instead of an overflow."""
    return math.exp(x) if x < 700 else math.inf
