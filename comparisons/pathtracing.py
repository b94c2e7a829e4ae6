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

#: path-tracing sample counts of the equal-time curve
DEFAULT_PT_SPP = (1, 2, 4, 8, 16, 32, 64, 128, 256)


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
    from radiosity import backend
    from radiosity.mitsuba_scene import aov_integrator, path_scene, render

    key = (ctx.scene.digest, mitsuba_variant, bool(denoise))
    if key in _pt_scenes:
        return (*_pt_scenes[key], 0.0)
    mi = backend.mitsuba(mitsuba_variant)
    ms = path_scene(mi, ctx.scene, 1)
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
    from radiosity.mitsuba_scene import render
    from radiosity.progress import Progress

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
           "denoised": bool(denoise)}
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
    :func:`radiosity.mitsuba_scene.aov_integrator`."""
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
    if curve.get("denoised"):
        return _equal_time_measured(curve, key, value)
    fit = curve["fit"].get(key)
    tm = curve["fit"].get("time")
    if fit is None or tm is None or not math.isfinite(value):
        return {"seconds": float("nan"), "spp": float("nan"), "extrapolated": True}
    if value <= 0:
        return {"seconds": math.inf, "spp": math.inf, "extrapolated": True}
    n = fit["c"] / value
    spps = [p["spp"] for p in curve["points"]]
    return {"seconds": tm["a"] + tm["b"] * n, "spp": n, "extrapolated": not (min(spps) <= n <= max(spps))}


def _equal_time_measured(curve, key, value):
    """:func:`equal_time` for a curve without a model (denoised path tracing: its error does not fall
    as 1 / spp): the time where the measured points' bias-corrected error, interpolated log-log in
    seconds, first falls to ``value``. Past the last point it is extrapolated along the last
    segment (``extrapolated``; unbounded when that segment does not descend); a ``value`` above the
    first point's error is reached by the first point's time, at most (``extrapolated`` too)."""
    pts = sorted((p["seconds"], p["spp"], p.get(key + "_unbiased", math.nan)) for p in curve["points"])
    pts = [p for p in pts if math.isfinite(p[2])]
    nan = {"seconds": float("nan"), "spp": float("nan"), "extrapolated": True}
    if not pts or not math.isfinite(value):
        return nan
    if value <= 0:
        return {"seconds": math.inf, "spp": math.inf, "extrapolated": True}
    if pts[0][2] <= value:
        return {"seconds": pts[0][0], "spp": pts[0][1], "extrapolated": True}
    for (t0, n0, e0), (t1, n1, e1) in zip(pts, pts[1:]):
        if e1 <= value < e0 and e1 > 0:
            f = math.log(e0 / value) / math.log(e0 / e1)
            return {"seconds": math.exp(math.log(t0) + f * math.log(t1 / t0)),
                    "spp": math.exp(math.log(n0) + f * math.log(n1 / n0)), "extrapolated": False}
    if len(pts) < 2:
        return {"seconds": math.inf, "spp": math.inf, "extrapolated": True}
    (t0, n0, e0), (t1, n1, e1) = pts[-2], pts[-1]
    if not (0 < e1 < e0):
        return {"seconds": math.inf, "spp": math.inf, "extrapolated": True}
    f = math.log(e0 / value) / math.log(e0 / e1)
    return {"seconds": math.exp(math.log(t0) + f * math.log(t1 / t0)),
            "spp": math.exp(math.log(n0) + f * math.log(n1 / n0)), "extrapolated": True}
