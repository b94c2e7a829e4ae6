"""The scene suite on layouts nobody tuned for: each generator of ``scenes/suite.py`` at fresh seeds.

    .venv/bin/python benchmarks/suite.py [--generators cove,legs,...] [--layouts 1,2,3] [--spp 1024]
        [--variant exact-dm] [--json PATH]

For each generator and layout seed the scene is generated (``scenes/generate.py``'s writer, in a
temporary folder), path-traced with the references' sampler (``--spp`` in 16 passes, its variance
from the passes' spread), and the uniform grid (with its error curve) and ``--variant`` (default:
the variants file's default) are solved and scored against it by the comparison's harness. Each
row prints the reference's noise over the penumbra, the variant's and the grid's noise-corrected
penumbra relMSE, their ratio at equal elements, both whole-image HDR-FLIPs, and the variant's
biases (image mean, worst large surface, worst 32-pixel block outside the penumbra). The last
lines give, per figure, the worst case over every layout: a target counts only if it holds there.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("RADIOSITY_PROGRESS", "0")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scenes"))

import generate  # noqa: E402
import suite  # noqa: E402

from radiosity.comparisons.harness import at_equal_elements, prepare, run_variant  # noqa: E402
from radiosity.comparisons.masks import shadow_masks  # noqa: E402
from radiosity.comparisons.metrics import reference_relvar  # noqa: E402
from radiosity.comparisons.report import get  # noqa: E402
from radiosity.comparisons.variants import load_variants  # noqa: E402
from radiosity.references.render import Reference, render_passes  # noqa: E402
from radiosity.scene.format import load_scene  # noqa: E402


def layout_scene(name, seed, folder):
    desc, mats, polys, boxes, cam = suite.layout(name, seed)
    generate.write_scene(f"suite-{name}-{seed}", desc, mats, polys, boxes, camera=cam, folder=folder, digits=7)
    return load_scene(Path(folder) / f"suite-{name}-{seed}.toml")


def measure(scene, variants, default, spp):
    t0 = time.perf_counter()
    mean, var, seconds, passes = render_passes(scene, spp=spp, passes=16, seed=0, progress=False)
    ref = Reference(mean, var, {"spp": spp, "passes": passes, "committed": False}, Path(f"{scene.name}.exr"))
    ctx = prepare(scene, reference=ref)
    masks = shadow_masks(scene)
    noise = reference_relvar(mean, var, mask=masks.any_penumbra) if masks.penumbra else float("nan")
    uni = run_variant(ctx, variants["uniform"], sweep=variants["uniform"].sweep or (10.0, 3.0, 0.3),
                      breakdown="none")
    dm = run_variant(ctx, variants[default], sweep=(), breakdown="none")
    at_equal_elements([uni, dm])

    def fig(rec, *path):
        return get(rec, path)

    return {"scene": scene.name, "reference_s": seconds, "wall_s": time.perf_counter() - t0, "noise": noise,
            "uniform_penumbra": fig(uni, "metrics", "penumbra", "relmse_unbiased"),
            "dm_penumbra": fig(dm, "metrics", "penumbra", "relmse_unbiased"),
            "ratio": fig(dm, "vs_uniform", "ratio"),
            "uniform_flip": fig(uni, "metrics", "image", "flip"), "dm_flip": fig(dm, "metrics", "image", "flip"),
            "dm_mean": fig(dm, "metrics", "bias", "image_mean"),
            "dm_surface": fig(dm, "metrics", "bias", "worst_surface"),
            "dm_block": fig(dm, "metrics", "bias", "worst_block"),
            "uniform_mean": fig(uni, "metrics", "bias", "image_mean"),
            "uniform_block": fig(uni, "metrics", "bias", "worst_block")}


def _f(v, f=".3g", pct=False):
    if v is None or v != v:
        return "-"
    return f"{100 * v:+.2f}%" if pct else format(v, f)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generators", default=",".join(suite.SUITE))
    ap.add_argument("--layouts", default="1,2,3")
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--variant", default=None)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    vs, default = load_variants()
    variants = {v.name: v for v in vs}
    default = a.variant or default
    rows = []
    print(f"{'scene':28s} {'noise':>8s} {'uniform':>9s} {default:>9s} {'ratio':>6s} {'FLIP u':>7s} {'FLIP dm':>7s} "
          f"{'mean':>7s} {'surface':>8s} {'block':>8s} {'u mean':>7s} {'u block':>8s} {'s':>5s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.generators.split(","):
            for seed in (int(x) for x in a.layouts.split(",")):
                r = measure(layout_scene(name, seed, tmp), variants, default, a.spp)
                rows.append(r)
                print(f"{r['scene']:28s} {_f(r['noise']):>8s} {_f(r['uniform_penumbra']):>9s} "
                      f"{_f(r['dm_penumbra']):>9s} {_f(r['ratio'], '.2f'):>6s} {_f(r['uniform_flip'], '.4f'):>7s} "
                      f"{_f(r['dm_flip'], '.4f'):>7s} {_f(r['dm_mean'], pct=True):>7s} "
                      f"{_f(r['dm_surface'], pct=True):>8s} {_f(r['dm_block'], pct=True):>8s} "
                      f"{_f(r['uniform_mean'], pct=True):>7s} {_f(r['uniform_block'], pct=True):>8s} "
                      f"{r['wall_s']:5.0f}", flush=True)
    ok = [r for r in rows if r["ratio"] is not None]
    print(f"\nworst over {len(rows)} layouts:")
    if ok:
        w = max(ok, key=lambda r: r["ratio"])
        print(f"  penumbra ratio at equal elements: {w['ratio']:.2f} ({w['scene']})")
    for key, what in (("dm_mean", "image mean"), ("dm_surface", "large surface"), ("dm_block", "32-pixel block")):
        vals = [r for r in rows if r[key] is not None and r[key] == r[key]]
        if vals:
            w = max(vals, key=lambda r: abs(r[key]))
            print(f"  {what}: {_f(w[key], pct=True)} ({w['scene']})")
    worse = [r["scene"] for r in rows if r["dm_flip"] is not None and r["uniform_flip"] is not None
             and r["dm_flip"] > r["uniform_flip"]]
    print(f"  HDR-FLIP above the grid's: {len(worse)} of {len(rows)}" + (f" ({', '.join(worse)})" if worse else ""))
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
