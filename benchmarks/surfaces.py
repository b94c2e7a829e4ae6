"""Accuracy per surface: a solve's interior-pixel means against the committed reference.

    .venv/bin/python benchmarks/surfaces.py SCENE [--mesher M] [--bf-eps E] [--seeds 0,1,2] [--display D]
        [--exact-direct] [--set KEY=VALUE ...] [--json PATH]

Prints, for each seed, every surface seen by at least ``--min-pixels`` interior pixels (the labels
of :func:`radiosity.display.image.surface_labels`, eroded by 2 pixels): the signed deviation of its mean
(RGB sum) from the reference's, and for the whole image the deviation of the mean and the signed
mean over 16-pixel blocks (lit pixels only), with elements, links and solve time.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.comparisons.metrics import surface_means  # noqa: E402
from radiosity.display.image import surface_labels  # noqa: E402
from radiosity.meshers import build_mesh  # noqa: E402
from radiosity.options import options_of  # noqa: E402
from radiosity.pipeline import run  # noqa: E402
from radiosity.references.render import load_reference  # noqa: E402
from radiosity.scene.format import load_scene  # noqa: E402
from radiosity.solver.options import SolveOptions  # noqa: E402

BLOCK = 16


def block_bias(reference, image, block=BLOCK):
    """Signed mean relative deviation over ``block`` x ``block`` pixel blocks (luminance), lit blocks."""
    w = np.array([0.2126, 0.7152, 0.0722])
    h, wd = reference.shape[:2]
    hh, ww = h // block * block, wd // block * block
    r = (reference[:hh, :ww] @ w).reshape(hh // block, block, ww // block, block).mean(axis=(1, 3))
    t = (image[:hh, :ww] @ w).reshape(hh // block, block, ww // block, block).mean(axis=(1, 3))
    lit = r > 0.05 * np.percentile(r, 99)
    return float(np.mean(t[lit] / r[lit] - 1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--mesher", default="exact-dm")
    ap.add_argument("--bf-eps", type=float, default=None)
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--display", default="quadratic")
    ap.add_argument("--exact-direct", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="another solver setting (repeatable), parsed by its schema")
    ap.add_argument("--min-pixels", type=int, default=1000)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    scene = load_scene(args.scene)
    ref = load_reference(scene)
    labels = surface_labels(scene)
    r_means = surface_means(ref.image, labels)
    mesh = build_mesh(scene, args.mesher)
    rows = []
    for seed in (int(s) for s in args.seeds.split(",")):
        kw = {"seed": seed, "exact_direct": args.exact_direct}
        if args.bf_eps is not None:
            kw["bf_eps"] = args.bf_eps
        schema = {o.name: o for o in options_of(SolveOptions)}
        for kv in args.set:
            k, v = kv.split("=", 1)
            kw[k] = schema[k].parse(v)
        res = run(scene, mesh, options=SolveOptions(**kw), display=args.display, progress=False)
        t_means = surface_means(res.image, labels)
        dev = {scene.surfaces[k].name: float(t_means[k][0].sum() / rm.sum() - 1)
               for k, (rm, n) in r_means.items() if n >= args.min_pixels and k in t_means}
        row = {"seed": seed, "elements": res.stats.solve.elements, "links": res.stats.solve.links,
               "solve_s": res.stats.time_s.refine + res.stats.time_s.solve,
               "image_mean": float(res.image.mean() / ref.image.mean() - 1),
               "block_mean": block_bias(ref.image, res.image), "surfaces": dev}
        rows.append(row)
        print(f"{args.scene} {args.mesher} seed {seed}: {row['elements']} elements, {row['links']} links, "
              f"{row['solve_s']:.1f} s; image mean {100 * row['image_mean']:+.2f} %, "
              f"16-px blocks {100 * row['block_mean']:+.2f} %")
        for name, d in dev.items():
            print(f"    {name:24s} {100 * d:+6.2f} %")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
