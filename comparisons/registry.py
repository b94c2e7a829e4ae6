"""The metric registry: every figure a comparison reports, in one place.

Each :class:`Metric` says where its value lives in a variant record (the dict of
:func:`comparisons.harness.run_variant`), which way is better, its unit, how it is printed and what
it means. The report's tables, the thresholds file (:mod:`comparisons.thresholds`), the sweep's table
(:mod:`comparisons.sweep`) and the harness's equal-element and equal-time figures all read it, so a
metric is added here once and appears everywhere under one name.

A metric's ``where`` is either a path of keys into the record or a function ``record ->
(value, flagged)``; a flagged value (an extrapolated speed-up, a boundary missing from an image) is
shown with a mark and never marked best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


def get(rec, path):
    """``rec[path[0]][path[1]]...``, or None where a key is missing or a value is None."""
    x = rec
    for k in path:
        if not isinstance(x, dict) or k not in x or x[k] is None:
            return None
        x = x[k]
    return x


def finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class Metric:
    """One reported figure.

    ``better`` is ``"lower"``, ``"higher"`` or None (a count or a size, not a score). ``rank`` is
    False where the values of different variants are not comparable as a score (a sliver count
    depends on the element count; a memory increase on the order the variants ran in): no best is
    marked there. ``fmt`` is one of :data:`FORMATS`, the same for every cell of a column.
    """

    name: str
    header: str
    where: tuple | Callable
    better: str | None
    unit: str
    fmt: str
    definition: str
    group: str
    rank: bool = True

    def value(self, rec):
        """``(value, flagged)`` of this metric in a variant record."""
        if callable(self.where):
            return self.where(rec)
        return get(rec, self.where), False

    def arrow(self):
        return {"lower": "\u2193", "higher": "\u2191"}.get(self.better, "")


def _sci(v):
    return f"{v:.2e}"


#: a column's number format, the same for every cell: ``sci`` (two decimals in e-notation), ``int``,
#: ``f2`` and ``f4`` (fixed decimals), ``pct`` (a signed percentage), ``x`` (a factor, 3 significant
#: digits, in fixed notation up to 10,000)
FORMATS = {
    "sci": _sci,
    "int": lambda v: f"{int(round(v)):,}",
    "f2": lambda v: f"{v:.2f}",
    "f4": lambda v: f"{v:.4f}",
    "pct": lambda v: f"{100 * v:+.2f} %",
    "x": lambda v: (f"{v:,.0f}" if v >= 100 else f"{v:.3g}") if abs(v) < 1e4 else f"{v:.2e}",
}


def fmt_value(v, fmt):
    """One cell's text: an en dash for no value, the infinity sign, ``n/a`` for NaN."""
    if v is None:
        return "\u2013"
    if isinstance(v, float) and math.isinf(v):
        return "\u221e" if v > 0 else "\u2212\u221e"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    text = FORMATS[fmt](v)
    # a value rounded to zero from below prints as 0, not -0
    return text[1:] if text.startswith("-") and text.strip("-0.e+% ") == "" else text


# ----------------------------------------------------------------------------
# Computed metrics
# ----------------------------------------------------------------------------

def _boundary(key):
    """A shadow-boundary distance, flagged when the image has no boundary to measure."""

    def where(rec):
        b = get(rec, ("metrics", "boundary"))
        if not b:
            return None, False
        return b.get(key), bool(b.get("empty"))

    return where


def _speedup(field):
    """The speed-up over (plain or denoised) path tracing at equal penumbra error: the measured value,
    or, past path tracing's last point, the measured lower bound (flagged); at the first point already,
    an upper bound (flagged)."""

    def where(rec):
        et = get(rec, (field, "penumbra_relmse"))
        if not et:
            return None, False
        if et.get("upper_bound"):
            return et.get("speedup"), True
        if et.get("measured", not et.get("extrapolated")):
            return et.get("speedup"), False
        lb = et.get("speedup_lower_bound")
        return (lb if lb is not None else et.get("speedup")), True

    return where


def _region(region, key):
    return ("metrics", region, key)


_NOISE = ("with the reference's own noise removed: mean over the region of ((test - ref)^2 - var(ref)) "
          "/ (ref^2 + 0.01), var(ref) from the reference's variance layer, the top 0.1 % of pixel errors "
          "dropped; the expected error against the true image")
_RAW = ("mean over the region of (test - ref)^2 / (ref^2 + 0.01) against the noisy reference, the top "
        "0.1 % of pixel errors dropped")

METRICS_LIST = [
    # mesh
    Metric("initial_elements", "initial elements", ("mesh", "initial_elements"), None, "", "int",
           "elements of the mesher's initial mesh, before refinement", "mesh"),
    Metric("elements", "elements", ("mesh", "elements"), None, "", "int",
           "leaf elements after hierarchical refinement (the solution's size)", "mesh"),
    Metric("links", "links", ("mesh", "links"), None, "", "int", "interaction links of the solved hierarchy",
           "mesh"),
    Metric("rays", "rays", ("mesh", "rays"), None, "", "int", "shadow rays cast for link visibility", "mesh"),
    Metric("slivers_lt_10", "min angle <10\u00b0", ("mesh", "slivers", "min_angle_lt_10", "count"), "lower", "",
           "int", "initial elements whose smallest angle is below 10 degrees (a count: it grows with the element "
           "count, so no best is marked)", "mesh", rank=False),
    Metric("slivers_lt_20", "min angle <20\u00b0", ("mesh", "slivers", "min_angle_lt_20", "count"), "lower", "",
           "int", "initial elements whose smallest angle is below 20 degrees (a count)", "mesh", rank=False),
    Metric("obtuse_gt_150", "max angle >150\u00b0", ("mesh", "slivers", "max_angle_gt_150", "count"), "lower", "",
           "int", "initial elements whose largest angle is above 150 degrees (a count)", "mesh", rank=False),
    Metric("median_radius_ratio", "median radius ratio", ("mesh", "median_radius_ratio"), "higher", "", "f2",
           "median over initial triangles of 2 inradius / circumradius (1 for equilateral)", "mesh"),
    # errors, noise-corrected (primary)
    Metric("penumbra_relmse_unbiased", "penumbra relMSE \u2212 var(ref)", _region("penumbra", "relmse_unbiased"),
           "lower", "", "sci", "relative MSE over the penumbra mask, " + _NOISE, "noise-corrected error"),
    Metric("penumbra_vs_uniform", "/ uniform at equal elements", ("vs_uniform", "ratio"), "lower", "", "f2",
           "the penumbra relMSE (noise removed) over the uniform grid's at the same element count, interpolated "
           "along the grid's error curve; below 1 the mesh pays", "noise-corrected error"),
    Metric("umbra_relmse_unbiased", "umbra relMSE \u2212 var(ref)", _region("umbra", "relmse_unbiased"), "lower",
           "", "sci", "relative MSE over the umbra mask, " + _NOISE, "noise-corrected error"),
    Metric("image_relmse_unbiased", "image relMSE \u2212 var(ref)", _region("image", "relmse_unbiased"), "lower",
           "", "sci", "relative MSE over the whole image, " + _NOISE, "noise-corrected error"),
    Metric("image_mean_bias", "image mean bias", ("metrics", "bias", "image_mean"), None, "", "pct",
           "the image's mean over the reference's, minus 1 (signed: a bias, not a score)", "noise-corrected error"),
    # errors, raw
    Metric("image_rmse", "RMSE", _region("image", "rmse"), "lower", "", "sci",
           "root mean square difference over the whole image", "raw error"),
    Metric("image_relmse", "relMSE (raw)", _region("image", "relmse"), "lower", "", "sci",
           "relative MSE over the whole image, " + _RAW, "raw error"),
    Metric("image_mape", "MAPE", _region("image", "mape"), "lower", "", "sci",
           "mean absolute percentage error |test - ref| / (ref + 0.01) over the whole image", "raw error"),
    Metric("image_flip", "HDR-FLIP", _region("image", "flip"), "lower", "", "f4",
           "mean HDR-FLIP perceptual error over the whole image (0 equal, 1 most different)", "raw error"),
    Metric("image_ssim", "SSIM", _region("image", "ssim"), "higher", "", "f4",
           "structural similarity of the tone-mapped images (1 equal)", "raw error"),
    Metric("penumbra_relmse", "penumbra relMSE (raw)", _region("penumbra", "relmse"), "lower", "", "sci",
           "relative MSE over the penumbra mask, " + _RAW, "raw error"),
    Metric("penumbra_flip", "penumbra FLIP", _region("penumbra", "flip"), "lower", "", "f4",
           "mean HDR-FLIP over the penumbra mask", "raw error"),
    Metric("umbra_relmse", "umbra relMSE (raw)", _region("umbra", "relmse"), "lower", "", "sci",
           "relative MSE over the umbra mask, " + _RAW, "raw error"),
    # shadow boundary
    Metric("boundary_chamfer_px", "boundary Chamfer", _boundary("chamfer_px"), "lower", "px", "f2",
           "mean distance between the shadow edges of the image and of the reference (pixels)", "shadow boundary"),
    Metric("boundary_hd95_px", "boundary HD95", _boundary("hd95_px"), "lower", "px", "f2",
           "95th percentile of the distance between the shadow edges of the image and the reference (pixels)",
           "shadow boundary"),
    # time, memory, race
    Metric("time_mesh_s", "mesh time", ("time_s", "mesh"), "lower", "s", "f2", "seconds spent meshing", "time"),
    Metric("time_total_s", "time", ("time_s", "total"), "lower", "s", "f2",
           "seconds of mesh, solve and render (the figure the races use)", "time"),
    Metric("memory_mb", "memory +MB", ("memory", "run_increase_mb"), "lower", "MB", "int",
           "growth of the process's peak memory during this variant's run (depends on the order the variants ran "
           "in: no best is marked)", "time", rank=False),
    Metric("speedup_pt", "\u00d7 path tracing", _speedup("equal_time"), "higher", "", "x",
           "path tracing's time to reach the variant's penumbra error (noise removed) over the variant's time; "
           "\u2265 a measured lower bound with its extrapolation, \u2264 an upper bound", "race"),
    Metric("speedup_denoised", "\u00d7 denoised PT", _speedup("equal_time_denoised"), "higher", "", "x",
           "the same against OIDN-denoised path tracing", "race"),
]

METRICS = {m.name: m for m in METRICS_LIST}

#: the report's key table: about eight columns a reader needs for a verdict
KEY_COLUMNS = ("elements", "penumbra_relmse_unbiased", "penumbra_vs_uniform", "penumbra_flip", "boundary_hd95_px",
               "time_total_s", "speedup_pt", "speedup_denoised")

#: the key table's shorter headers (the full table and the tooltips keep the whole ones)
KEY_HEADERS = {"penumbra_relmse_unbiased": "penumbra error", "penumbra_vs_uniform": "/ uniform",
               "boundary_hd95_px": "HD95", "speedup_pt": "\u00d7 PT", "speedup_denoised": "\u00d7 denoised PT"}

#: the report's full table, by group
FULL_COLUMNS = tuple(m.name for m in METRICS_LIST)

#: the sweep table's metric columns (each run's record reduced to numbers)
SWEEP_COLUMNS = ("elements", "links", "rays", "initial_elements", "slivers_lt_10", "image_relmse",
                 "image_relmse_unbiased", "image_flip", "image_ssim", "image_mean_bias", "penumbra_relmse",
                 "penumbra_relmse_unbiased", "penumbra_flip", "umbra_relmse", "boundary_chamfer_px",
                 "boundary_hd95_px", "time_total_s", "time_mesh_s", "memory_mb")


def value(rec, name):
    """``(value, flagged)`` of metric ``name`` in a variant record."""
    return METRICS[name].value(rec)


def number(rec, name):
    """The metric's value as a finite float, or None."""
    v, _ = value(rec, name)
    return float(v) if finite(v) else None


def best_value(records, name):
    """The best unflagged finite value of a ranked metric among ``ok`` records, or None."""
    m = METRICS[name]
    if not m.better or not m.rank:
        return None
    vals = [v for v, flag in (m.value(r) for r in records if r.get("status") == "ok") if finite(v) and not flag]
    if not vals:
        return None
    return min(vals) if m.better == "lower" else max(vals)
