"""The plots of a comparison's report: error against time and against elements, sliver histograms.

Each is a matplotlib figure written atomically as a PNG; ``data`` is the content of
``report.json`` (:func:`comparisons.harness.compare`).
"""

from __future__ import annotations

import numpy as np

from radiosity.io.files import atomic_path

from .registry import finite as _finite
from .registry import get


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


def _variant_curves(ax, data, xkey, key, *, mark=None):
    """Each variant's error curve over bf_eps: ``key`` against ``xkey`` of its sweep points; with
    ``mark`` (``(x path, y path)`` into the record), the point its table row gives, circled."""
    for n, r in enumerate(data["variants"]):
        if r["status"] != "ok":
            continue
        pts = sorted((p[xkey], p[key]) for p in r["sweep"]
                     if "error" not in p and _finite(p.get(key)) and p[key] > 0)
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, "-", label=r["name"], ms=5, **_style(n))
        if mark:
            x, y = get(r, mark[0]), get(r, mark[1])
            if _finite(x) and _finite(y) and y > 0:
                ax.plot([x], [y], "o", ms=11, mfc="none", mec=_style(n)["color"], mew=1.6)


def _error_axes(fig, axes, path, xlabel, title, ylabel="relMSE \u2212 var(ref)"):
    for ax, what in zip(axes, ("whole image", "penumbra")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}: {what}")
        ax.grid(True, which="both", alpha=0.3)
    if axes[1].get_legend_handles_labels()[0]:
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    _save(fig, path)


_KEYS = (("relmse_unbiased", "image"), ("penumbra_relmse_unbiased", "penumbra"))


def _noise_floor(ax, data, region):
    noise = ((data.get("reference") or {}).get("noise") or {}).get(region)
    if _finite(noise) and noise > 0:
        ax.axhline(noise, color="0.55", lw=1.2, ls="-", zorder=0, label="reference's noise (var(ref))")


def plot_error_vs_elements(data, path):
    fig, axes = _plt().subplots(1, 2, figsize=(11, 4.2))
    for ax, (key, region) in zip(axes, _KEYS):
        _variant_curves(ax, data, "elements", key,
                        mark=(("mesh", "elements"), ("metrics", region, "relmse_unbiased")))
        _noise_floor(ax, data, region)
    _error_axes(fig, axes, path, "elements (leaves)", "error against elements")


def _pt_model(ax, pt, key, t_max):
    """Path tracing's fitted model from its last point out to ``t_max`` seconds, dotted, over a
    shaded band: the extrapolated part."""
    fit, tm = pt["fit"].get(key.replace("_unbiased", "")), pt["fit"].get("time")
    pts = sorted(pt["points"], key=lambda p: p["spp"])
    if not pts or not fit or not tm or tm["b"] <= 0:
        return
    t_last = pts[-1]["seconds"]
    if not _finite(t_max) or t_max <= t_last:
        return
    n = np.geomspace(pts[-1]["spp"], max(pts[-1]["spp"] * 1.01, (t_max - tm["a"]) / tm["b"]), 50)
    ax.plot(tm["a"] + tm["b"] * n, fit["c"] * n ** -fit["alpha"], "k:", lw=1.2, label="path tracing, extrapolated")
    ax.axvspan(t_last, tm["a"] + tm["b"] * n[-1], color="0.85", alpha=0.5, zorder=0, lw=0)


def plot_error_vs_time(data, path):
    fig, axes = _plt().subplots(1, 2, figsize=(11, 4.2))
    pt = data.get("path_tracing")
    for ax, (key, region) in zip(axes, _KEYS):
        if pt:
            pts = [p for p in pt["points"] if _finite(p.get(key)) and p[key] > 0]
            fit = pt["fit"].get(key.replace("_unbiased", ""))
            lab = pt.get("sampler", "path tracing") + " path tracing" + \
                (f" (relMSE ~ spp^-{fit['alpha']:.2f})" if fit else "")
            ax.plot([p["seconds"] for p in pts], [p[key] for p in pts], "k^--", label=lab, ms=5)
            for p in pts:
                ax.annotate(f"{p['spp']}", (p["seconds"], p[key]), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
            field = "relmse" if region == "image" else "penumbra_relmse"
            need = [get(r, ("equal_time", field, "seconds")) for r in data["variants"] if r["status"] == "ok"]
            need = [x for x in need if _finite(x)]
            _pt_model(ax, pt, key, max(need, default=float("nan")))
        dn = data.get("path_tracing_denoised")
        if dn:
            pts = [p for p in dn["points"] if _finite(p.get(key)) and p[key] > 0]
            ax.plot([p["seconds"] for p in pts], [p[key] for p in pts], "s-", color="0.45",
                    label="path tracing + OIDN", ms=4)
        _variant_curves(ax, data, "time_s", key, mark=(("time_s", "total"), ("metrics", region, "relmse_unbiased")))
        _noise_floor(ax, data, region)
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
