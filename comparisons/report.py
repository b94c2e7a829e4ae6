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

from radiosity.io.files import atomic_path, tonemap, write_json, write_png

from .inspector import write_inspector
from .plots import plot_error_vs_elements, plot_error_vs_time, plot_slivers
from .registry import FORMATS, FULL_COLUMNS, KEY_COLUMNS, KEY_HEADERS, METRICS, finite, fmt_value, get


def speedup_parts(et):
    """A speed-up as the tables show it, ``(main text, note or None)``: measured (path tracing reached
    the variant's error within its points); past the last point, the measured lower bound ``>= X``
    with the extrapolation as the note, which says how far past the last measured sample count it
    lies when that is more than :data:`comparisons.pathtracing.EXTRAPOLATION_LIMIT` times; at the
    first point already, an upper bound ``<= X``."""
    from .pathtracing import EXTRAPOLATION_LIMIT

    if not et:
        return "\u2013", None
    x = "x"
    if et.get("upper_bound"):  # path tracing reached the error at its first point already
        return "\u2264 " + fmt_value(et.get("speedup"), x), "reached at path tracing's first point"
    if et.get("measured", not et.get("extrapolated")):
        return fmt_value(et.get("speedup"), x), None
    lb, ex, beyond = et.get("speedup_lower_bound"), et.get("speedup"), et.get("beyond")
    if lb is None:
        return fmt_value(ex, x), "extrapolated"
    far = beyond is not None and (not math.isfinite(beyond) or beyond > EXTRAPOLATION_LIMIT)
    how = f"extr. {fmt_value(ex, x)}" + (f", {fmt_value(beyond, 'x')}\u00d7 past the last spp" if far else "")
    return f"\u2265 {fmt_value(lb, x)}", how


def speedup_text(et):
    """:func:`speedup_parts` in one string: ``main (note)``."""
    main, note = speedup_parts(et)
    return main + (f" ({note})" if note else "")


_FIELD = {"speedup_pt": "equal_time", "speedup_denoised": "equal_time_denoised"}
_REGION = {"penumbra_relmse_unbiased": "penumbra", "umbra_relmse_unbiased": "umbra",
           "image_relmse_unbiased": "image"}


def _finite(x):
    return finite(x)


def column_marks(records, name, assessment=None):
    """``{variant name: "best" | "tie"}`` of a registry metric's column.

    Only ranked metrics with a direction are marked, and only among comparable values: a flagged
    value (extrapolated, a bound, a boundary missing) never wins, and in the race columns nothing is
    marked unless every value was measured. The noise-corrected errors are tied where the intervals
    of ``assessment`` (:func:`comparisons.uncertainty.assess`) cannot tell the best from another;
    other columns where the best value prints the same for several variants.
    """
    from .uncertainty import best

    m = METRICS[name]
    ok = [r for r in records if r["status"] == "ok"]
    if not m.better or not m.rank or not ok:
        return {}
    vals = {r["name"]: m.value(r) for r in ok}
    if m.group == "race" and any(flag or not finite(v) for v, flag in vals.values()):
        return {}
    good = {n: v for n, (v, flag) in vals.items() if finite(v) and not flag}
    if not good:
        return {}
    region = _REGION.get(name)
    if region and assessment and region in (assessment.get("regions") or {}):
        top, tied = best(assessment, region, list(good))
        if top:
            return {top: "tie" if tied else "best", **{n: "tie" for n in tied}}
    target = min(good.values()) if m.better == "lower" else max(good.values())
    text = fmt_value(target, m.fmt)
    winners = [n for n, v in good.items() if fmt_value(v, m.fmt) == text]
    return {n: "best" if len(winners) == 1 else "tie" for n in winners}


def metric_cell(rec, name, mark=None):
    """One cell of a registry metric: ``{"text", "sub", "cls"}`` (``sub``: an interval, a bound's
    extrapolation, or a mark that the value is outside what was measured)."""
    m = METRICS[name]
    v, flag = m.value(rec)
    sub = None
    if name in _FIELD:
        text, sub = speedup_parts(get(rec, (_FIELD[name], "penumbra_relmse")))
    else:
        text = fmt_value(v, m.fmt)
        if flag:
            text += " (none)"
        region = _REGION.get(name)
        iv = get(rec, ("uncertainty", region, "interval")) if region else None
        if iv:
            sub = f"[{fmt_value(iv[0], m.fmt)}, {fmt_value(iv[1], m.fmt)}]"
        if name == "penumbra_vs_uniform" and get(rec, ("vs_uniform", "inside")) is False:
            sub = "extrapolated"
    return {"text": text, "sub": sub, "cls": mark or "", "value": True}


def table_rows(records, names, assessment=None):
    """``(columns, rows)`` of a table of registry metrics ``names``: each row ``{"name", "cells",
    "failed"}``, ``cells`` from :func:`metric_cell` after the variant's own cell; a failed variant
    has its error and no metric cells."""
    marks = {n: column_marks(records, n, assessment) for n in names}
    rows = []
    for r in records:
        first = {"text": r["name"], "href": f"#v-{r['name']}"}
        if r["status"] != "ok":
            rows.append({"name": r["name"], "cells": [first], "failed": r.get("error", "failed")})
            continue
        rows.append({"name": r["name"], "failed": None,
                     "cells": [first] + [metric_cell(r, n, marks[n].get(r["name"])) for n in names]})
    return names, rows


def _fmt(v, f):
    """A number in a format spec (``.3g``) or a registry format (:data:`comparisons.registry.FORMATS`)."""
    if f in FORMATS:
        return fmt_value(v, f)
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
            cells += [fmt_value(p["penumbra_relmse"], "sci"), fmt_value(p["umbra_relmse"], "sci")]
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
        cells += [fmt_value(b["display"][d]["penumbra_relmse"], "sci") for d in displays]
        cells += [fmt_value(b["rays"].get(str(n), {}).get("penumbra_relmse"), "sci") for n in rays]
        vs = r.get("vs_uniform") or {}
        cells.append(_fmt(vs.get("ratio"), ".2f") + ("" if vs.get("inside", True) else " (extrapolated)"))
        rows.append(cells)
    return header, rows


def breakdown_note(header):
    """What the breakdown table shows, naming only the columns it has."""
    rays = any("rays/link" in h for h in header)
    return ("Penumbra relMSE, per variant: the same solution shown by each display (the reconstruction's part), "
            + ("the same mesh solved with more shadow rays per link (the visibility's part), " if rays else "")
            + "and the variant's error over the uniform grid's at the same element count with the same settings "
            "(the mesh's part; below 1 the mesh pays)."
            + ("" if rays else " The visibility's part (more shadow rays per link) is measured with the option "
                               "--breakdown full."))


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
            return f"{_fmt(u['value'], 'sci')} [{_fmt(u['interval'][0], 'sci')}, {_fmt(u['interval'][1], 'sci')}]"
        return _fmt(get(by[name], ("metrics", region, "relmse_unbiased")), "sci")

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
                       f"difference {_fmt(d, 'sci')} [{_fmt(lo, 'sci')}, {_fmt(hi, 'sci')}]: {who}"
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


def _speedup_interval(data, rec, field):
    """The speed-up over (plain or denoised) path tracing at the two ends of the variant's penumbra
    interval, ``(low, high, extrapolated)``, or None."""
    from .pathtracing import equal_time

    curve = data.get("path_tracing" if field == "equal_time" else "path_tracing_denoised")
    iv = get(rec, ("uncertainty", "penumbra", "interval"))
    total = get(rec, ("time_s", "total"))
    if not curve or not iv or not total:
        return None
    ends = [equal_time(curve, "penumbra_relmse", e) for e in (iv[1], iv[0])]
    return (ends[0]["seconds"] / total, ends[1]["seconds"] / total, any(not e.get("measured") for e in ends))


def verdict_summary(data):
    """The report's first lines, one per question, each ``{"text", "kind"}`` (kind ``win``, ``tie``,
    ``lose`` or ``info``): which variant has the lowest penumbra error (or which are tied), who wins at
    equal elements against the uniform grid, and who wins the equal-time races against plain and
    against denoised path tracing; every error with the reference's noise removed, with its interval."""
    from .uncertainty import best

    recs = [r for r in data["variants"] if r["status"] == "ok"]
    if not recs:
        return [{"text": "No variant ran.", "kind": "lose"}]
    un = data.get("uncertainty") or {}
    level = int(round(100 * un.get("level", 0.95)))
    by = {r["name"]: r for r in recs}
    seeds = data["settings"].get("seeds") or [data["settings"].get("seed")]
    out = []

    def val(name):
        c = metric_cell(by[name], "penumbra_relmse_unbiased")
        return c["text"] + (f" {c['sub']}" if c["sub"] else "")

    top, tied = best(un, "penumbra", [r["name"] for r in recs])
    how = f"relMSE with the reference's noise removed, {level} % intervals, {len(seeds)} seed" + \
        ("s" if len(seeds) != 1 else "")
    if un.get("error"):
        out.append({"text": f"Penumbra: no variant ranked (the intervals failed: {un['error']}).", "kind": "info"})
    elif top and tied:
        out.append({"text": f"Penumbra error ({how}): tied, no winner: {top} {val(top)}, "
                            + ", ".join(f"{n} {val(n)}" for n in tied) + ".", "kind": "tie"})
    elif top:
        out.append({"text": f"Penumbra error ({how}): {top} wins, {val(top)}, lower than every other variant's "
                            "with confidence.", "kind": "win"})
    default = data["settings"].get("default_variant")
    rated = [r for r in recs if get(r, ("vs_uniform", "ratio")) is not None and r["mesher"] != "uniform"]
    if rated:
        low = min(rated, key=lambda r: r["vs_uniform"]["ratio"])
        names = [low["name"]] + ([default] if default in by and default != low["name"] and
                                 get(by[default], ("vs_uniform", "ratio")) is not None else [])
        parts = []
        for n in names:
            vs = by[n]["vs_uniform"]
            iv = get(by[n], ("uncertainty", "penumbra", "interval"))
            v = get(by[n], ("metrics", "penumbra", "relmse_unbiased"))
            span = ""
            if iv and finite(v) and v > 0:
                span = f" [{fmt_value(vs['ratio'] * iv[0] / v, 'f2')}, {fmt_value(vs['ratio'] * iv[1] / v, 'f2')}]"
            parts.append(f"{n} {fmt_value(vs['ratio'], 'f2')}\u00d7{span}"
                         + ("" if vs.get("inside", True) else " (extrapolated)")
                         + (" (default)" if n == default else ""))
        r0 = low["vs_uniform"]["ratio"]
        out.append({"text": "At equal elements, penumbra error over the uniform grid's: " + "; ".join(parts)
                            + (". Discontinuity meshing pays." if r0 < 1 else ". The uniform grid wins."),
                    "kind": "win" if r0 < 1 else "lose"})
    if default in by:
        for field, what in (("equal_time", "path tracing"), ("equal_time_denoised", "denoised path tracing")):
            et = get(by[default], (field, "penumbra_relmse"))
            pt = data.get("path_tracing" if field == "equal_time" else "path_tracing_denoised") or {}
            if not et:
                continue
            main, note = speedup_parts(et)
            span = _speedup_interval(data, by[default], field)
            lo = et.get("speedup_lower_bound") if not et.get("measured") else et.get("speedup")
            if et.get("upper_bound"):
                lo = None
            hi = et.get("speedup")
            text = f"Against {what} ({pt.get('sampler', 'independent')} sampler) at equal time in the penumbra: " \
                   f"{default} is {main}\u00d7 as fast" + (f" ({note})" if note else "")
            if span:
                text += (f"; over its error interval {fmt_value(span[0], 'x')} to {fmt_value(span[1], 'x')}"
                         + (" (extrapolated)" if span[2] else ""))
            if lo is not None and finite(lo) and lo > 1 and (not span or span[0] > 1 or not et.get("measured")):
                kind, who = "win", "radiosity wins"
            elif finite(hi) and hi < 1 and (not span or span[1] < 1):
                kind, who = "lose", f"{what} wins"
            else:
                kind, who = "tie", "no winner"
            out.append({"text": text + f": {who}.", "kind": kind})
    ref = data["reference"]
    noise = (ref.get("noise") or {}).get("penumbra")
    if top and noise is not None:
        v = get(by[top], ("metrics", "penumbra", "relmse_unbiased"))
        ratio = noise / v if v and v > 0 else None
        out.append({"text": f"Reference: {ref.get('sampler') or 'independent'} sampler, {ref.get('spp')} spp; its "
                            f"penumbra noise is {fmt_value(noise, 'sci')}, {fmt_value(ratio, 'f2')}\u00d7 the lowest "
                            "penumbra error" + (" (the ranking is limited by it)." if ratio and ratio > 1 else "."),
                    "kind": "info"})
    th = data.get("thresholds")
    if th:
        bad = [r for r in th["results"] if not r["passed"]]
        out.append({"text": f"Thresholds ({Path(str(th['source'])).name}, {th['variant']}): "
                            f"{len(th['results']) - len(bad)} of {len(th['results'])} limits hold"
                            + (": " + "; ".join(r["message"] for r in bad) if bad else "") + ".",
                    "kind": "lose" if bad else "win"})
    if data.get("failures"):
        out.append({"text": "Parts that failed: " + "; ".join(f"{k}: {v}" for k, v in data["failures"].items())
                            + ".", "kind": "lose"})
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


def _md_table(data, names):
    """A registry table as Markdown lines: the best value in **bold**, tied best values marked (tied)."""
    _, rows = table_rows(data["variants"], names, data.get("uncertainty"))
    header = ["variant"] + [METRICS[n].header + (f" ({METRICS[n].unit})" if METRICS[n].unit else "")
                            + (f" {METRICS[n].arrow()}" if METRICS[n].arrow() else "") for n in names]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        if row["failed"]:
            lines.append(f"| {_md_text(row['name'])} | failed: {_md_text(row['failed'])} |" + " |" * (len(header) - 2))
            continue
        cells = []
        for c in row["cells"][1:]:
            t = _md_text(c["text"] + (f" {c['sub']}" if c["sub"] else ""))
            cells.append(f"**{t}**" if c["cls"] == "best" else f"{t} (tied)" if c["cls"] == "tie" else t)
        lines.append("| " + " | ".join([_md_text(row["name"])] + cells) + " |")
    return lines


def markdown(data):
    """The report as Markdown: the verdict, the key table, the full table and the findings."""
    lines = [f"# {_md_text(data['scene'])}: meshing variants against the path-traced reference", "",
             f"Reference: {data['reference']['spp']} spp, {data['reference']['resolution']}; "
             f"scene hash {data['scene_hash']}; {_md_text(reference_note(data))}.",
             "", "## Verdict", ""] + [f"- {_md_text(x['text'])}" for x in verdict_summary(data)]
    lines += ["", "## Key table", "", "Best value per column in **bold**; tied best values marked (tied); "
              "\u2193 lower is better, \u2191 higher. Penumbra errors with their interval.", ""]
    lines += _md_table(data, KEY_COLUMNS)
    lines += ["", "## Verdict in detail", ""] + [f"- {_md_text(x)}" for x in verdict_lines(data)]
    lines += ["", "## Full table", ""] + _md_table(data, FULL_COLUMNS)
    eh, erows = per_emitter_rows(data["variants"])
    if erows:
        lines += ["", "Per emitter (each cluster's own penumbra and umbra masks):", "",
                  "| " + " | ".join([eh[0]] + [_md_text(x) for x in eh[1:]]) + " |", "|" + "---|" * len(eh)]
        lines += ["| " + " | ".join([_md_text(r[0])] + r[1:]) + " |" for r in erows]
    bh, brows = breakdown_rows(data["variants"])
    if brows:
        lines += ["", "What each part contributes. " + breakdown_note(bh), "",
                  "| " + " | ".join(bh) + " |", "|" + "---|" * len(bh)]
        lines += ["| " + " | ".join([_md_text(r[0])] + r[1:]) + " |" for r in brows]
    lines += ["", "Formulas:", ""]
    lines += [f"- {k}: {v}" for k, v in data["formulas"].items()]
    lines += ["", *equal_elements_lines(data), "", *equal_time_lines(data), "", *equal_time_denoised_lines(data)]
    if data.get("executor"):
        lines += ["", executor_line(data)]
    for t in pt_tables(data):
        lines += ["", t["title"], "", "| " + " | ".join(t["header"]) + " |", "|" + "---|" * len(t["header"])]
        lines += ["| " + " | ".join(r) + " |" for r in t["rows"]]
    return "\n".join(lines) + "\n"


def pt_tables(data):
    """The path-tracing points as tables, plain and denoised: ``[{"title", "header", "rows"}]``."""
    out = []
    for key, title in (("path_tracing", "Path tracing (Mitsuba, same camera), error against time"),
                       ("path_tracing_denoised", "Denoised path tracing (the same renders, OIDN), error "
                                                 "against time")):
        pt = data.get(key)
        if not pt:
            continue
        header = ["spp", "seconds", "relMSE", "relMSE \u2212 var(ref)", "penumbra relMSE",
                  "penumbra relMSE \u2212 var(ref)", "HDR-FLIP"]
        rows = [[f"{p['spp']:,}", fmt_value(p["seconds"], "f2"), fmt_value(p["relmse"], "sci"),
                 fmt_value(p["relmse_unbiased"], "sci"), fmt_value(p["penumbra_relmse"], "sci"),
                 fmt_value(p["penumbra_relmse_unbiased"], "sci"), fmt_value(p["flip"], "f4")] for p in pt["points"]]
        out.append({"title": f"{title} ({pt.get('sampler', 'independent')} sampler)", "header": header, "rows": rows})
    return out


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
# HTML
# ----------------------------------------------------------------------------

def _columns(names, headers=None):
    from .pages import column, metric_column

    headers = headers or {}
    return [column("variant", "the variant's name (a link to its images)")] + [
        metric_column(n, headers.get(n)) for n in names]


def _groups(names):
    out = [("", 1)]
    for n in names:
        g = METRICS[n].group
        if out[-1][0] == g:
            out[-1] = (g, out[-1][1] + 1)
        else:
            out.append((g, 1))
    return out


def html_page(data, inspector=None):
    """``report.html``: the verdict and the key table first, then the full table, the findings, the
    plots, the penumbra inspector and each variant's images (template ``report.html.j2``)."""
    from .pages import column, render

    un = data.get("uncertainty")
    _, key_rows = table_rows(data["variants"], KEY_COLUMNS, un)
    _, full_rows = table_rows(data["variants"], FULL_COLUMNS, un)
    eh, erows = per_emitter_rows(data["variants"])
    bh, brows = breakdown_rows(data["variants"])
    masks = data["masks"]
    ref = data["reference"]
    lists = []
    for lines in (equal_elements_lines(data), equal_time_lines(data), equal_time_denoised_lines(data)):
        lists.append({"intro": lines[0], "entries": [x[2:] for x in lines[2:] if x.startswith("- ")]})
    cards = []
    for r in data["variants"]:
        opts = " ".join(json.dumps(x) for x in (r["options"], r["solver"]) if x)
        card = {"name": r["name"], "what": f"{r['mesher']} {opts}".strip(), "description": r["description"],
                "error": None if r["status"] == "ok" else r.get("error"), "files": r.get("files") or {},
                "flip_mean": get(r, ("metrics", "image", "flip"))}
        cards.append(card)
    pt = data.get("path_tracing")
    tables = [{"title": "Per emitter", "note": "each emitter cluster's own penumbra and umbra masks, relMSE (raw)",
               "columns": [column(h) for h in eh], "rows": erows}] if erows else []
    if brows:
        tables.append({"title": "What each part contributes", "note": breakdown_note(bh),
                       "columns": [column(h) for h in bh], "rows": brows})
    for t in pt_tables(data):
        tables.append({"title": t["title"], "note": None, "columns": [column(h) for h in t["header"]],
                       "rows": t["rows"]})
    return render(
        "report.html.j2", title=f"{data['scene']}: meshing comparison", data=data, scene=data["scene"],
        reference_file=Path(ref["path"]).name, reference_note=reference_note(data), masks=masks,
        verdict=verdict_summary(data), details=verdict_lines(data),
        key_columns=_columns(KEY_COLUMNS, KEY_HEADERS), key_rows=key_rows,
        full_columns=_columns(FULL_COLUMNS), full_rows=full_rows, full_groups=_groups(FULL_COLUMNS),
        tables=tables, lists=lists, executor=executor_line(data) if data.get("executor") else None,
        compile_s=pt["compile_s"] if pt else None, cards=cards, inspector=inspector,
        metrics=[METRICS[n] for n in FULL_COLUMNS], formulas=data["formulas"],
        settings={"settings": data["settings"], "versions": data["versions"], "reference": ref, "masks": masks})


def write_report(data, ctx, out_dir):
    """Write ``report.json``, ``report.md``, ``report.html``, ``reference.png`` and ``plots/`` into ``out_dir``.

    ``report.json`` comes first, whatever happens to the rest; a part that fails (a plot, a page) is
    named in ``data["failures"]`` (and in ``report.json``, written again), and the other parts are
    written all the same.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    failures = data.setdefault("failures", {})
    write_json(out / "report.json", data)  # every number first, whatever happens to the pictures

    def text(path, make):
        with atomic_path(path) as tmp:
            Path(tmp).write_text(make(), encoding="utf-8")

    inspector = {}

    def make_inspector():
        inspector.update(write_inspector(data, ctx, out))

    parts = (("reference.png", lambda: write_png(out / "reference.png", tonemap(ctx.image))),
             ("inspector", make_inspector),
             ("plots/error_vs_time.png", lambda: plot_error_vs_time(data, out / "plots" / "error_vs_time.png")),
             ("plots/error_vs_elements.png",
              lambda: plot_error_vs_elements(data, out / "plots" / "error_vs_elements.png")),
             ("plots/slivers.png", lambda: plot_slivers(data, out / "plots" / "slivers.png")),
             ("report.md", lambda: text(out / "report.md", lambda: markdown(data))),
             ("report.html", lambda: text(out / "report.html", lambda: html_page(data, inspector or None))))
    before = dict(failures)
    for name, make in parts:
        try:
            make()
        except Exception as e:  # the report stands without this part
            failures[name] = f"{type(e).__name__}: {e}"
    if failures != before:
        write_json(out / "report.json", data)
    return out
