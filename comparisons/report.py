"""``report.json``, ``report.md`` and ``report.html`` (with its images and plots) of a comparison.

The HTML page needs no server and no network: every image is a file beside it,
styles and the image/reference toggle are inline.
"""

from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import numpy as np

from radiosity.io import atomic_path, tonemap, write_json, write_png


def speedup_text(et):
    """A speed-up as the table shows it: measured (path tracing reached the variant's error within its
    points); past the last point, the measured lower bound ``>= X`` and the extrapolation beside it,
    which says how far past the last measured sample count it lies when that is more than
    :data:`comparisons.pathtracing.EXTRAPOLATION_LIMIT` times."""
    from .pathtracing import EXTRAPOLATION_LIMIT

    if not et:
        return "\u2013"
    if et.get("measured", not et.get("extrapolated")):
        return _fmt(et.get("speedup"), ".3g")
    if et.get("upper_bound"):  # path tracing reached the error at its first point already
        return "\u2264 " + _fmt(et.get("speedup"), ".3g")
    lb, ex, beyond = et.get("speedup_lower_bound"), et.get("speedup"), et.get("beyond")
    if lb is None:
        return _fmt(ex, ".3g") + " (extr.)"
    far = beyond is not None and (not math.isfinite(beyond) or beyond > EXTRAPOLATION_LIMIT)
    how = f"extr. {_fmt(ex, '.3g')}" + (f", {_fmt(beyond, '.0f')}x past the last point" if far else "")
    return f"\u2265 {_fmt(lb, '.3g')} ({how})"


def _equal_time(rec, field="equal_time"):
    et = get(rec, (field, "penumbra_relmse"))
    if not et:
        return None, False
    if et.get("measured", not et.get("extrapolated")):
        return et.get("speedup"), False
    return (et.get("speedup_lower_bound") if et.get("speedup_lower_bound") is not None else et.get("speedup")), True


def _equal_time_denoised(rec):
    return _equal_time(rec, "equal_time_denoised")


def _interval(rec, region="penumbra"):
    u = get(rec, ("uncertainty", region))
    if not u:
        return None, False
    return u["interval"], False


def _hd95(rec):
    b = get(rec, ("metrics", "boundary"))
    if not b:
        return None, False
    return b.get("hd95_px"), bool(b.get("empty"))


#: the metric table: (key, header, where: a path into a variant record or a function giving
#: (value, flagged), better ("min" | "max" | None), format); a flagged value (extrapolated, or a
#: boundary missing from an image) is shown with a mark and never marked best
COLUMNS = [
    ("initial", "initial elements", ("mesh", "initial_elements"), None, "d"),
    ("elements", "elements", ("mesh", "elements"), None, "d"),
    ("links", "links", ("mesh", "links"), None, "d"),
    ("rays", "rays", ("mesh", "rays"), None, "d"),
    ("slivers10", "min angle <10\u00b0", ("mesh", "slivers", "min_angle_lt_10", "count"), "min", "d"),
    ("slivers20", "<20\u00b0", ("mesh", "slivers", "min_angle_lt_20", "count"), "min", "d"),
    ("obtuse150", "max angle >150\u00b0", ("mesh", "slivers", "max_angle_gt_150", "count"), "min", "d"),
    ("radius_ratio", "median radius ratio", ("mesh", "median_radius_ratio"), "max", ".3f"),
    ("pen_relmse_unbiased", "penumbra relMSE \u2212 var(ref)", ("metrics", "penumbra", "relmse_unbiased"), "min",
     ".3g"),
    ("pen_interval", "its 95 % interval", _interval, None, "interval"),
    ("pen_vs_uniform", "penumbra relMSE \u2212 var(ref) / uniform's at equal elements", ("vs_uniform", "ratio"),
     "min", ".2f"),
    ("umb_relmse_unbiased", "umbra relMSE \u2212 var(ref)", ("metrics", "umbra", "relmse_unbiased"), "min", ".3g"),
    ("relmse_unbiased", "relMSE \u2212 var(ref)", ("metrics", "image", "relmse_unbiased"), "min", ".3g"),
    ("rmse", "RMSE", ("metrics", "image", "rmse"), "min", ".3g"),
    ("relmse", "relMSE (raw)", ("metrics", "image", "relmse"), "min", ".3g"),
    ("mape", "MAPE", ("metrics", "image", "mape"), "min", ".3g"),
    ("flip", "HDR-FLIP", ("metrics", "image", "flip"), "min", ".4f"),
    ("ssim", "SSIM", ("metrics", "image", "ssim"), "max", ".4f"),
    ("pen_relmse", "penumbra relMSE (raw)", ("metrics", "penumbra", "relmse"), "min", ".3g"),
    ("pen_flip", "penumbra FLIP", ("metrics", "penumbra", "flip"), "min", ".4f"),
    ("umb_relmse", "umbra relMSE (raw)", ("metrics", "umbra", "relmse"), "min", ".3g"),
    ("chamfer", "boundary Chamfer px", ("metrics", "boundary", "chamfer_px"), "min", ".2f"),
    ("hd95", "boundary HD95 px", _hd95, "min", ".2f"),
    ("time_mesh", "mesh s", ("time_s", "mesh"), "min", ".2f"),
    ("time_total", "total s", ("time_s", "total"), "min", ".2f"),
    ("pt_speedup", "speed-up over path tracing (penumbra)", _equal_time, "max", ".3g"),
    ("dn_speedup", "speed-up over denoised path tracing (penumbra)", _equal_time_denoised, "max", ".3g"),
    ("mem", "memory +MB", ("memory", "run_increase_mb"), "min", ".0f"),
]


def get(rec, path):
    x = rec
    for k in path:
        if not isinstance(x, dict) or k not in x or x[k] is None:
            return None
        x = x[k]
    return x


def cell_value(rec, where):
    """``(value, flagged)`` of a column for a variant record."""
    if callable(where):
        return where(rec)
    return get(rec, where), False


def _finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def best_per_column(records):
    """Column key -> value of the best variant (only columns with a direction; flagged values
    never win)."""
    out = {}
    ok = [r for r in records if r["status"] == "ok"]
    for key, _, where, better, _ in COLUMNS:
        vals = [cell_value(r, where) for r in ok]
        vals = [v for v, flag in vals if _finite(v) and not flag]
        if better and vals:
            out[key] = min(vals) if better == "min" else max(vals)
    return out


def tied_columns(records):
    """The columns whose best value is tied with another (several variants share it, or, for the
    noise-corrected errors, the best one's interval overlaps another's): no best is marked there."""
    out = set()
    ok = [r for r in records if r["status"] == "ok"]
    best = best_per_column(records)
    for key, _, where, _better, _ in COLUMNS:
        if key not in best:
            continue
        vals = [cell_value(r, where)[0] for r in ok]
        if sum(1 for v in vals if _finite(v) and v == best[key]) > 1:
            out.add(key)
    for key, region in (("pen_relmse_unbiased", "penumbra"), ("umb_relmse_unbiased", "umbra"),
                        ("relmse_unbiased", "image")):
        ivs = {r["name"]: get(r, ("uncertainty", region, "interval")) for r in ok}
        top = [r for r in ok if key in best and get(r, ("uncertainty", region, "value")) == best[key]]
        if top and ivs.get(top[0]["name"]):
            lo, hi = ivs[top[0]["name"]]
            if any(iv and iv[0] <= hi and n != top[0]["name"] for n, iv in ivs.items()):
                out.add(key)
    return out


def _fmt(v, f):
    if v is None:
        return "\u2013"
    if f == "interval":
        return f"[{_fmt(v[0], '.3g')}, {_fmt(v[1], '.3g')}]"
    if isinstance(v, float) and math.isinf(v):
        return "\u221e"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    if f == "d":
        return f"{int(v)}"
    text = format(v, f)
    # a value rounded to zero from below prints as 0, not -0
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def table_rows(records):
    """``(header list, rows)``; each row is ``(name, cells, error)`` with cells a list of
    ``(text, is_best)``; a failed variant has no cells and its error."""
    best = best_per_column(records)
    tied = tied_columns(records)
    header = ["variant"] + [c[1] for c in COLUMNS]
    rows = []
    for r in records:
        if r["status"] != "ok":
            rows.append((r["name"], None, r.get("error", "failed")))
            continue
        cells = []
        for key, _, where, better, f in COLUMNS:
            v, flag = cell_value(r, where)
            if key.endswith("_speedup"):
                text = speedup_text(get(r, ("equal_time" if key == "pt_speedup" else "equal_time_denoised",
                                            "penumbra_relmse")))
            else:
                text = _fmt(v, f) + (" (none)" if flag else "")
            win = better is not None and not flag and _finite(v) and key in best and v == best[key]
            cells.append((text, win and key not in tied))
        rows.append((r["name"], cells, None))
    return header, rows


def _md_text(text):
    """One line of text safe inside Markdown (and a table cell): HTML escaped (Markdown passes raw HTML
    through), ``|`` and Markdown's emphasis and code characters escaped, control characters as ``?``."""
    text = str(text).splitlines()[0] if str(text) else ""
    text = html.escape("".join(c if c.isprintable() else "?" for c in text), quote=False)
    return re.sub(r"([|*_`\\\[\]])", r"\\\1", text)


def per_emitter_rows(records):
    """``(header, rows)`` of penumbra and umbra relMSE per emitter cluster and variant."""
    ok = [r for r in records if r["status"] == "ok"]
    if not ok:
        return [], []
    clusters = [" + ".join(p["emitters"]) for p in ok[0]["metrics"]["per_emitter"]]
    header = ["variant"] + [f"{c} {w}" for c in clusters for w in ("penumbra relMSE", "umbra relMSE")]
    rows = []
    for r in ok:
        cells = []
        for p in r["metrics"]["per_emitter"]:
            cells += [_fmt(p["penumbra_relmse"], ".3g"), _fmt(p["umbra_relmse"], ".3g")]
        rows.append([r["name"]] + cells)
    return header, rows


def breakdown_rows(records):
    """``(header, rows)`` of what each part contributes, per variant: the penumbra relMSE of the
    same solution in every display, of the same mesh with more shadow rays, and against the
    uniform grid at the same element count (the mesh's part)."""
    ok = [r for r in records if r["status"] == "ok" and isinstance(r.get("breakdown"), dict)
          and "display" in r["breakdown"]]
    if not ok:
        return [], []
    displays = list(ok[0]["breakdown"]["display"])
    rays = sorted({int(k) for r in ok for k in r["breakdown"]["rays"]})
    if len(rays) < 2:  # only the variants' own count: the main display's column says it
        rays = []
    main = ok[0]["breakdown"]["main_display"]
    header = (["variant", "elements"] + [f"{d} display" for d in displays]
              + [f"{n} rays/link ({main})" for n in rays] + ["/ uniform at equal elements"])
    rows = []
    for r in ok:
        b = r["breakdown"]
        cells = [r["name"], _fmt(r["mesh"]["elements"], "d")]
        cells += [_fmt(b["display"][d]["penumbra_relmse"], ".3g") for d in displays]
        cells += [_fmt(b["rays"].get(str(n), {}).get("penumbra_relmse"), ".3g") for n in rays]
        vs = r.get("vs_uniform") or {}
        cells.append(_fmt(vs.get("ratio"), ".2f") + ("" if vs.get("inside", True) else " (extrapolated)"))
        rows.append(cells)
    return header, rows


BREAKDOWN_NOTE = ("Penumbra relMSE, per variant: the same solution shown by each display (the reconstruction's "
                  "part), the same mesh solved with more shadow rays per link (the visibility's part; "
                  "`radiosity compare --breakdown full`), and the variant's error over the uniform grid's at the "
                  "same element count with the same settings (the mesh's part; below 1 the mesh pays).")


def verdict_lines(data):
    """The answers at the top of the report, one line each: the reference's noise against the best
    error, which variant has the lowest penumbra error and which it is tied with, the default variant
    against each other one, against the uniform grid at equal elements, and the equal-time races;
    every error noise-corrected, with its interval."""
    from .uncertainty import best, verdict

    recs = [r for r in data["variants"] if r["status"] == "ok"]
    if not recs:
        return ["No variant ran."]
    out = []
    un = data.get("uncertainty") or {}
    if un.get("error"):
        out.append(f"The intervals could not be computed ({un['error']}); no variant is ranked.")
    level = int(round(100 * un.get("level", 0.95)))
    names = [r["name"] for r in recs]
    by = {r["name"]: r for r in recs}

    def value(name, region="penumbra"):
        u = get(by[name], ("uncertainty", region))
        if u:
            return f"{_fmt(u['value'], '.3g')} [{_fmt(u['interval'][0], '.3g')}, {_fmt(u['interval'][1], '.3g')}]"
        return _fmt(get(by[name], ("metrics", region, "relmse_unbiased")), ".3g")

    top, tied = best(un, "penumbra", names)
    ref = data["reference"]
    noise = (ref.get("noise") or {}).get("penumbra")
    if top and noise is not None:
        v = get(by[top], ("metrics", "penumbra", "relmse_unbiased"))
        out.append(f"Reference: its noise over the penumbra is {noise:.3g} in relMSE units, "
                   f"{_fmt(noise / v if v and v > 0 else None, '.2g')} times the lowest penumbra error "
                   f"({ref.get('sampler') or 'independent'} sampler, {ref.get('spp')} spp).")
    if top:
        seeds = data["settings"].get("seeds") or [data["settings"].get("seed")]
        line = (f"Lowest penumbra error (relMSE with the reference's noise removed, {level} % interval, "
                f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''}): {top}, {value(top)}")
        line += f"; tied with {', '.join(tied)} (no winner among them)." if tied else \
            ", lower than every other variant's with confidence."
        out.append(line)
    default = data["settings"].get("default_variant")
    if default in by:
        for n in names:
            if n == default or by[n]["mesher"] == "uniform":
                continue
            p = verdict(un, "penumbra", default, n)
            if not p:
                continue
            sign = 1 if p["a"] == default else -1
            d = sign * p["difference"]
            lo, hi = sorted(sign * x for x in p["interval"])
            who = ("tied" if p["verdict"] == "tied" else f"{p['verdict']} lower")
            out.append(f"{default} against {n} in the penumbra: {default} {value(default)}, {n} {value(n)}; "
                       f"difference {_fmt(d, '.3g')} [{_fmt(lo, '.3g')}, {_fmt(hi, '.3g')}]: {who}"
                       + ("" if p["seeds_agree"] else " (the seeds disagree)") + ".")
        vs = by[default].get("vs_uniform")
        if vs:
            out.append(f"{default} at equal elements: {vs['ratio']:.2f} times the uniform grid's penumbra error "
                       f"({'pays' if vs['ratio'] < 1 else 'loses'}"
                       f"{'' if vs['inside'] else '; outside the grid curve, extrapolated'}).")
        for field, what in (("equal_time", "path tracing"), ("equal_time_denoised", "denoised path tracing")):
            et = get(by[default], (field, "penumbra_relmse"))
            pt = data.get("path_tracing" if field == "equal_time" else "path_tracing_denoised") or {}
            if et:
                out.append(f"{default} against {what} ({pt.get('sampler', 'independent')} sampler) at equal time in "
                           f"the penumbra: {speedup_text(et)} times faster.")
    th = data.get("thresholds")
    if th:
        bad = [r for r in th["results"] if not r["passed"]]
        out.append(f"Thresholds ({th['source']}, {th['variant']}): {len(th['results']) - len(bad)} of "
                   f"{len(th['results'])} limits hold" + (": " + "; ".join(r["message"] for r in bad) if bad else "")
                   + " (thresholds.xml: JUnit).")
    if data.get("failures"):
        out.append("Parts that failed: " + "; ".join(f"{k}: {v}" for k, v in data["failures"].items()) + ".")
    return out


def reference_note(data):
    """What the reference is, and whether its scene hash was checked."""
    ref = data["reference"]
    if ref.get("committed", True):
        return "the committed reference, its scene hash checked"
    if ref.get("hash_checked"):
        return f"a user's reference ({ref['path']}), its sidecar's scene hash checked"
    return (f"a user's reference ({ref['path']}) with no scene hash beside it (no sidecar JSON naming one): "
            "NOT checked against the scene")


def markdown(data):
    """The metric table (and the equal-time finding) as Markdown."""
    header, rows = table_rows(data["variants"])
    lines = [f"# {_md_text(data['scene'])}: meshing variants against the path-traced reference", "",
             f"Reference: {data['reference']['spp']} spp, {data['reference']['resolution']}; "
             f"scene hash {data['scene_hash']}; {_md_text(reference_note(data))}. Best value per column in **bold** "
             "(none where the best is tied).",
             "", "Verdict:", ""] + [f"- {_md_text(x)}" for x in verdict_lines(data)] + [
             "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, cells, err in rows:
        if cells is None:
            lines.append(f"| {_md_text(name)} | failed: {_md_text(err)} |" + " |" * (len(header) - 2))
        else:
            lines.append("| " + " | ".join([_md_text(name)] + [f"**{t}**" if b else t for t, b in cells]) + " |")
    eh, erows = per_emitter_rows(data["variants"])
    if erows:
        lines += ["", "Per emitter (each cluster's own penumbra and umbra masks):", "",
                  "| " + " | ".join([eh[0]] + [_md_text(x) for x in eh[1:]]) + " |", "|" + "---|" * len(eh)]
        lines += ["| " + " | ".join([_md_text(r[0])] + r[1:]) + " |" for r in erows]
    bh, brows = breakdown_rows(data["variants"])
    if brows:
        lines += ["", "What each part contributes. " + BREAKDOWN_NOTE, "",
                  "| " + " | ".join(bh) + " |", "|" + "---|" * len(bh)]
        lines += ["| " + " | ".join([_md_text(r[0])] + r[1:]) + " |" for r in brows]
    lines += ["", "Formulas:", ""]
    lines += [f"- {k}: {v}" for k, v in data["formulas"].items()]
    lines += ["", *equal_elements_lines(data), "", *equal_time_lines(data), "", *equal_time_denoised_lines(data)]
    if data.get("executor"):
        lines += ["", executor_line(data)]
    for key, title in (("path_tracing", "Path tracing (Mitsuba, same camera), error against time:"),
                       ("path_tracing_denoised", "Denoised path tracing (the same renders, OIDN), error "
                                                 "against time:")):
        pt = data.get(key)
        if not pt:
            continue
        lines += ["", title, "",
                  "| spp | seconds | relMSE | relMSE \u2212 var(ref) | penumbra relMSE "
                  "| penumbra relMSE \u2212 var(ref) "
                  "| HDR-FLIP |", "|---|---|---|---|---|---|---|"]
        for p in pt["points"]:
            lines.append(f"| {p['spp']} | {p['seconds']:.3g} | {p['relmse']:.3g} | {p['relmse_unbiased']:.3g} | "
                         f"{p['penumbra_relmse']:.3g} | {p['penumbra_relmse_unbiased']:.3g} | {p['flip']:.4f} |")
    return "\n".join(lines) + "\n"


def equal_elements_lines(data):
    """The finding at equal element count, one line per variant."""
    out = ["At equal element count: each variant's penumbra relMSE against the uniform grid's at the same "
           "number of elements (interpolated on the uniform variant's error curve over bf_eps; below 1 the "
           "variant is better):", ""]
    for r in data["variants"]:
        vs = r.get("vs_uniform")
        if r["status"] != "ok" or not vs or r["mesher"] == "uniform":
            continue
        out.append(f"- {_md_text(r['name'])}: {vs['ratio']:.2f} x {_md_text(vs['baseline'])}'s at "
                   f"{vs['elements']} elements"
                   f"{'' if vs['inside'] else ' (outside the uniform curve: extrapolated)'}")
    return out


def equal_time_denoised_lines(data):
    pt = data.get("path_tracing_denoised")
    if not pt:
        err = data.get("path_tracing_denoised_error")
        if not data["settings"].get("denoise"):
            return ["Denoised path tracing was left out (--no-denoise)."]
        return [f"Denoised path tracing was not timed{': ' + err if err else ''}."]
    out = [f"Equal time against denoised path tracing ({pt.get('denoiser', 'OIDN')}): the same renders, "
           "denoised; a point's time is the render's, the albedo and normal pass's and the denoiser's. Its error does "
           "not fall as 1 / spp (the denoiser trades noise for bias), so the time to reach each variant's penumbra "
           "relMSE (the reference's noise removed) is interpolated between the measured points, log-log "
           "(extrapolated past the last point along its last segment):", ""]
    if data.get("path_tracing_denoised_error"):
        out[0] += f" Some points failed: {data['path_tracing_denoised_error']}."
    return out + _equal_time_items(data, "equal_time_denoised", "denoised path tracing")


def _equal_time_items(data, field, what):
    """One line per variant: the sample count and time ``what`` needs to reach its penumbra relMSE."""
    out = []
    for r in data["variants"]:
        if r["status"] == "ok" and field in r:
            et = r[field]["penumbra_relmse"]
            out.append(f"- {_md_text(r['name'])}: {_fmt(et['spp'], '.0f')} spp, {_fmt(et['seconds'], '.3g')} s of "
                       f"{what}{' (extrapolated)' if et['extrapolated'] else ''} against "
                       f"{r['time_s']['total']:.2f} s for the variant: {_fmt(et['speedup'], '.3g')} times faster")
    return out


def executor_line(data):
    ex = data.get("executor")
    if not ex:
        return ""
    cores = "/".join(map(str, ex.get("cores_per_task") or [])) or "?"
    if ex.get("workers") is None:
        line = (f"Tasks ran {ex['where']}, one after another: every time in this report is a task's wall clock "
                f"on the process's {cores} cores.")
    else:
        line = (f"Tasks ran on: {ex['where']}. Every time in this report is a task's wall clock on its own "
                f"{cores} core(s) (each machine's cores split among its workers, one task per worker at a time), "
                "so tasks that ran side by side do not slow each other's figures.")
    if ex.get("failed_tasks"):
        line += " Failed tasks: " + "; ".join(f"{k}: {v}" for k, v in ex["failed_tasks"].items()) + "."
    return line


def equal_time_lines(data):
    pt = data.get("path_tracing")
    if not pt:
        err = data.get("path_tracing_error")
        return [f"Path tracing was not timed{': ' + err if err else ''}."]
    fit = pt["fit"]
    rv = pt.get("reference_relvar", {})
    out = [f"Equal time: the sample count path tracing needs to reach each variant's penumbra relMSE (both with "
           f"the reference's own noise, relative variance {rv.get('penumbra', float('nan')):.2g} in the penumbra, "
           f"removed), from the model relMSE = c / spp fitted to the path-traced images, and its time from "
           f"seconds = a + b spp (a = {fit['time']['a']:.3g} s, b = {fit['time']['b']:.3g} s per spp); the free "
           f"log-log slope of relMSE against time is {fit.get('relmse', {}).get('slope', float('nan')):.2f} "
           f"(-1 for Monte Carlo; RMSE goes as time^-1/2):", ""]
    return out + _equal_time_items(data, "equal_time", "path tracing")


# ----------------------------------------------------------------------------
# Plots
# ----------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_MARKERS = "os^Dv<>phX*P"


def _style(n):
    """A distinct colour and marker for the n-th variant (more than matplotlib's 10 colours)."""
    from matplotlib import colormaps

    return {"color": colormaps["tab20"](((2 * n) % 20 + (2 * n) // 20) / 20 + 0.025),
            "marker": _MARKERS[n % len(_MARKERS)]}


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    _plt().close(fig)


def _variant_curves(ax, data, xkey, key):
    """Each variant's error curve over bf_eps: ``key`` against ``xkey`` of its sweep points."""
    for n, r in enumerate(data["variants"]):
        if r["status"] != "ok":
            continue
        pts = sorted((p[xkey], p[key]) for p in r["sweep"] if "error" not in p and _finite(p[key]) and p[key] > 0)
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, "-", label=r["name"], ms=5, **_style(n))


def _error_axes(fig, axes, path, xlabel, title):
    for ax, what in zip(axes, ("whole image", "penumbra")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("relMSE")
        ax.set_title(f"{title}: {what}")
        ax.grid(True, which="both", alpha=0.3)
    if axes[1].get_legend_handles_labels()[0]:
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    _save(fig, path)


def plot_error_vs_elements(data, path):
    fig, axes = _plt().subplots(1, 2, figsize=(11, 4.2))
    for ax, key in zip(axes, ("relmse", "penumbra_relmse")):
        _variant_curves(ax, data, "elements", key)
    _error_axes(fig, axes, path, "elements (leaves)", "relMSE against elements")


def plot_error_vs_time(data, path):
    fig, axes = _plt().subplots(1, 2, figsize=(11, 4.2))
    pt = data.get("path_tracing")
    for ax, key in zip(axes, ("relmse", "penumbra_relmse")):
        if pt:
            x = [p["seconds"] for p in pt["points"]]
            y = [p[key] for p in pt["points"]]
            fit = pt["fit"].get(key)
            lab = "path tracing" + (f" (slope {fit['slope']:.2f})" if fit else "")
            ax.plot(x, y, "k^--", label=lab, ms=5)
            for p in pt["points"]:
                ax.annotate(f"{p['spp']}", (p["seconds"], p[key]), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        dn = data.get("path_tracing_denoised")
        if dn:
            ax.plot([p["seconds"] for p in dn["points"]], [p[key] for p in dn["points"]], "s-", color="0.45",
                    label="path tracing + OIDN", ms=4)
        _variant_curves(ax, data, "time_s", key)
    _error_axes(fig, axes, path, "seconds (solve + render; path tracing: render)", "error against time")


def plot_slivers(data, path):
    plt = _plt()
    ok = [(n, r) for n, r in enumerate(data["variants"])
          if r["status"] == "ok" and get(r, ("mesh", "min_angle_histogram"))]
    fig, ax = plt.subplots(figsize=(11, 3.8))
    if ok:
        width = 5.0 / (len(ok) + 1)
        for m, (n, r) in enumerate(ok):
            h = r["mesh"]["min_angle_histogram"]
            counts = np.asarray(h["counts"], dtype=float)
            edges = np.arange(len(counts)) * h["bin_deg"]
            ax.bar(edges + m * width, counts, width=width, align="edge", label=r["name"], color=_style(n)["color"])
        ax.set_yscale("symlog", linthresh=1)
    ax.axvline(10, color="r", lw=0.8, ls=":")
    ax.axvline(20, color="orange", lw=0.8, ls=":")
    ax.set_xlabel("smallest angle of an initial-mesh element (degrees)")
    ax.set_ylabel("elements")
    ax.set_title("sliver histogram of each mesher's initial mesh")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)
    _save(fig, path)


# ----------------------------------------------------------------------------
# HTML
# ----------------------------------------------------------------------------

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; background: #fafafa; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.82em; background: white; }
th, td { border: 1px solid #ccc; padding: 3px 6px; text-align: right; white-space: nowrap; }
th { background: #eee; position: sticky; top: 0; } td:first-child, th:first-child { text-align: left; }
td.best { background: #d6f5d6; font-weight: bold; } tr.failed td { color: #a00; text-align: left; }
.cards { display: flex; flex-wrap: wrap; gap: 14px; }
.card { background: white; border: 1px solid #ccc; padding: 8px; width: 1090px; }
.card h3 { margin: 0 0 4px 0; font-size: 1em; } .card p { margin: 2px 0 6px 0; font-size: 0.85em; color: #555; }
.row { display: flex; gap: 8px; align-items: flex-start; }
.swap { position: relative; width: 350px; height: 350px; cursor: pointer; }
.swap img { position: absolute; left: 0; top: 0; width: 350px; height: 350px; image-rendering: pixelated; }
.swap .ref { opacity: 0; } .swap.showref .ref { opacity: 1; }
.swap .tag { position: absolute; left: 4px; bottom: 4px; background: rgba(0,0,0,.6); color: #fff;
             font-size: 11px; padding: 1px 4px; z-index: 2; }
.fig img { width: 350px; } .plots img { max-width: 100%; } .small { font-size: 0.8em; color: #555; }
code { background: #eee; padding: 0 3px; }
"""

_JS_HEAD = """
window.__reportErrors = [];
window.addEventListener('error', function (e) {
  var what = e.target && e.target.src ? ('failed to load ' + e.target.src) : (e.message || 'error');
  window.__reportErrors.push(what);
  document.documentElement.setAttribute('data-report-errors', window.__reportErrors.length);
}, true);
"""

_JS_BODY = """
document.querySelectorAll('.swap').forEach(function (el) {
  el.addEventListener('click', function () {
    el.classList.toggle('showref');
    var tag = el.querySelector('.tag');
    if (tag) tag.textContent = el.classList.contains('showref') ? tag.dataset.ref : tag.dataset.test;
  });
});
document.documentElement.setAttribute('data-report-ready', '1');
"""


def _e(x):
    return html.escape(str(x))


def html_page(data):
    header, rows = table_rows(data["variants"])
    pt = data.get("path_tracing")
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             f"<title>{_e(data['scene'])}: meshing comparison</title>",
             f"<script>{_JS_HEAD}</script><style>{_CSS}</style></head><body>",
             f"<h1>{_e(data['scene'])}: meshing variants against the path-traced reference</h1>",
             f"<p class='small'>Reference <code>{_e(Path(data['reference']['path']).name)}</code>: "
             f"{_e(data['reference']['spp'])} spp, {_e(data['reference']['resolution'])}, scene hash "
             f"<code>{_e(data['scene_hash'])}</code>; {_e(reference_note(data))}. "
             f"Shadow masks ({_e(data['masks']['method'])}"
             f"{'; ' + _e(data['masks']['note']) if data['masks'].get('note') else ''}): "
             f"{data['masks']['penumbra_pixels']} penumbra and {data['masks']['umbra_pixels']} umbra pixels; "
             "the mesh drawings show surface "
             f"<code>{_e(data['masks']['drawn_surface'])}</code>. Best value per column in green (none where "
             "the best is tied).</p>",
             "<h2>Verdict</h2><ul id='verdict'>" + "".join(f"<li>{_e(x)}</li>" for x in verdict_lines(data)) + "</ul>",
             "<h2>Metrics</h2><div style='overflow-x:auto'><table id='metrics'><thead><tr>"]
    parts += [f"<th>{_e(h)}</th>" for h in header]
    parts.append("</tr></thead><tbody>")
    for name, cells, err in rows:
        if cells is None:
            parts.append(f"<tr class='failed'><td>{_e(name)}</td><td colspan='{len(header) - 1}'>failed: "
                         f"{_e(err)}</td></tr>")
            continue
        parts.append(f"<tr><td><a href='#v-{_e(name)}'>{_e(name)}</a></td>")
        parts += [f"<td class='best'>{_e(t)}</td>" if b else f"<td>{_e(t)}</td>" for t, b in cells]
        parts.append("</tr>")
    parts.append("</tbody></table></div>")
    eh, erows = per_emitter_rows(data["variants"])
    if erows:
        parts.append("<h3>Per emitter</h3><table><thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in eh) +
                     "</tr></thead><tbody>")
        parts += ["<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in erows]
        parts.append("</tbody></table>")
    bh, brows = breakdown_rows(data["variants"])
    if brows:
        parts.append(f"<h3>What each part contributes</h3><p class='small'>{_e(BREAKDOWN_NOTE)}</p><table><thead><tr>"
                     + "".join(f"<th>{_e(h)}</th>" for h in bh) + "</tr></thead><tbody>")
        parts += ["<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in brows]
        parts.append("</tbody></table>")
    parts.append("<h2>Plots</h2><div class='plots'>"
                 "<p><img src='plots/error_vs_time.png' alt='error against time'></p>"
                 "<p><img src='plots/error_vs_elements.png' alt='error against elements'></p>"
                 "<p><img src='plots/slivers.png' alt='sliver histograms'></p></div>")
    parts.append("<h2>Equal element count</h2>")
    lines = equal_elements_lines(data)
    parts.append(f"<p>{_e(lines[0])}</p><ul>")
    parts += [f"<li>{_e(x[2:])}</li>" for x in lines[2:]]
    parts.append("</ul><h2>Equal time</h2>")
    lines = equal_time_lines(data)
    parts.append(f"<p>{_e(lines[0])}</p><ul>")
    parts += [f"<li>{_e(x[2:])}</li>" for x in lines[2:]]
    parts.append("</ul>")
    lines = equal_time_denoised_lines(data)
    parts.append(f"<p>{_e(lines[0])}</p><ul>")
    parts += [f"<li>{_e(x[2:])}</li>" for x in lines[2:]]
    parts.append("</ul>")
    if data.get("executor"):
        parts.append(f"<p class='small'>{_e(executor_line(data))}</p>")
    if pt:
        parts.append(f"<p class='small'>Path-tracing kernels compile once in {pt['compile_s']:.2f} s (not counted; "
                     f"the solver's are compiled by a warm-up solve before the first variant).</p>")
    parts.append("<h2>Variants</h2><p class='small'>Click an image to switch between the variant and the "
                 "reference.</p>"
                 "<div class='cards'>")
    for r in data["variants"]:
        parts.append(f"<div class='card' id='v-{_e(r['name'])}'><h3>{_e(r['name'])}</h3>"
                     f"<p>{_e(r['mesher'])} {_e(json.dumps(r['options']) if r['options'] else '')} "
                     f"{_e(json.dumps(r['solver']) if r['solver'] else '')} \u2014 {_e(r['description'])}</p>")
        if r["status"] != "ok":
            parts.append(f"<pre>{_e(r.get('error'))}</pre></div>")
            continue
        f = r["files"]
        m = r["metrics"]
        parts.append("<div class='row'>"
                     f"<div class='swap'><img class='test' src='{_e(f['image'])}' alt='{_e(r['name'])}'>"
                     "<img class='ref' src='reference.png' alt='reference'>"
                     f"<span class='tag' data-test='{_e(r['name'])}' data-ref='reference'>{_e(r['name'])}</span></div>"
                     f"<div class='fig'><img src='{_e(f['flip'])}' alt='FLIP error map'><br>"
                     f"<span class='small'>HDR-FLIP error map (mean {m['image']['flip']:.4f})</span></div>")
        if "mesh" in f:
            parts.append(f"<div class='fig'><img src='{_e(f['mesh'])}' alt='mesh'><br><span class='small'>initial "
                         f"mesh of {_e(data['masks']['drawn_surface'])} (penumbra blue, umbra red)</span></div>")
        parts.append("</div></div>")
    parts.append("</div>")
    parts.append("<h2>Formulas</h2><ul class='small'>")
    parts += [f"<li><b>{_e(k)}</b>: {_e(v)}</li>" for k, v in data["formulas"].items()]
    parts.append("</ul><h2>Settings and versions</h2><pre class='small'>")
    parts.append(_e(json.dumps({"settings": data["settings"], "versions": data["versions"],
                                "reference": data["reference"], "masks": data["masks"]}, indent=1)))
    parts.append(f"</pre><script>{_JS_BODY}</script></body></html>")
    return "\n".join(parts)


def _clean(o):
    """NaN and infinities become None, so report.json is strict JSON."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def write_report(data, ctx, out_dir):
    """Write ``report.json``, ``report.md``, ``report.html``, ``reference.png`` and ``plots/`` into ``out_dir``.

    ``report.json`` comes first, whatever happens to the rest; a part that fails (a plot, a page) is
    named in ``data["failures"]`` (and in ``report.json``, written again), and the other parts are
    written all the same.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    failures = data.setdefault("failures", {})
    write_json(out / "report.json", _clean(data))  # every number first, whatever happens to the pictures

    def text(path, make):
        with atomic_path(path) as tmp:
            Path(tmp).write_text(make(), encoding="utf-8")

    parts = (("reference.png", lambda: write_png(out / "reference.png", tonemap(ctx.image))),
             ("plots/error_vs_time.png", lambda: plot_error_vs_time(data, out / "plots" / "error_vs_time.png")),
             ("plots/error_vs_elements.png",
              lambda: plot_error_vs_elements(data, out / "plots" / "error_vs_elements.png")),
             ("plots/slivers.png", lambda: plot_slivers(data, out / "plots" / "slivers.png")),
             ("report.md", lambda: text(out / "report.md", lambda: markdown(data))),
             ("report.html", lambda: text(out / "report.html", lambda: html_page(data))))
    before = dict(failures)
    for name, make in parts:
        try:
            make()
        except Exception as e:  # the report stands without this part
            failures[name] = f"{type(e).__name__}: {e}"
    if failures != before:
        write_json(out / "report.json", _clean(data))
    return out
