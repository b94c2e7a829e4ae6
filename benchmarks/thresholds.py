"""Calibrate the CI accuracy thresholds (``comparisons/thresholds.toml``) over seeds.

    .venv/bin/python benchmarks/thresholds.py [--seeds 0,1,2,3] [--margin 0.15]

Runs the thresholds file's variant on its scene at each seed (the harness's scoring, no sweep, no
breakdown) and prints, per metric, the value at every seed and a limit: the largest value plus
``--margin`` of it for a "max" limit, the smallest minus it for a "min" one (both for the element
counts and the signed image-mean bias, whose limits are a band). Seed 0's value is the "measured"
one the file records.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.comparisons.harness import prepare, run_variant  # noqa: E402
from radiosity.comparisons.registry import number  # noqa: E402
from radiosity.comparisons.thresholds import METRICS, load_thresholds  # noqa: E402
from radiosity.comparisons.variants import load_variants  # noqa: E402
from radiosity.scene.format import load_scene  # noqa: E402

BANDS = {"elements", "initial_elements", "links", "image_mean_bias"}  # limits on both sides


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--margin", type=float, default=0.15)
    a = ap.parse_args(argv)
    seeds = [int(x) for x in a.seeds.split(",")]
    scene_name, variant_name, limits = load_thresholds()
    variants, default = load_variants()
    variant = next(v for v in variants if v.name == (variant_name or default))
    ctx = prepare(load_scene(scene_name))
    values = {m: [] for m in METRICS}
    for s in seeds:
        rec = run_variant(ctx, variant, sweep=(), breakdown="none", seed=s)
        assert rec["status"] == "ok", rec.get("traceback")
        for m in METRICS:
            values[m].append(number(rec, m))
        print(f"seed {s}: " + ", ".join(f"{m} {v[-1]:.6g}" for m, v in values.items() if v[-1] is not None),
              flush=True)
    print(f"\n{scene_name}, {variant.name}, seeds {seeds}, margin {a.margin:.0%}:")
    for m, v in values.items():
        if any(x is None for x in v):
            continue
        lo, hi = min(v), max(v)
        limit = (f"min = {lo - a.margin * abs(lo):.6g}, max = {hi + a.margin * abs(hi):.6g}" if m in BANDS
                 else f"max = {hi + a.margin * abs(hi):.6g}")
        print(f"  {m}: seeds {', '.join(f'{x:.6g}' for x in v)} -> {limit} (measured {v[0]:.6g})")


if __name__ == "__main__":
    main()
