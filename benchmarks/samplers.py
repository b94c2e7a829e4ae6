"""Mitsuba's pixel samplers on the built-in scenes: which path tracer measures best.

Each scene is path traced (``path``, every bounce, the scene's camera) with each of Mitsuba's
samplers at about the same sample count (each sampler takes the nearest count it can stratify:
squares for ``stratified``, ``multijitter`` and ``orthogonal``'s primes squared, powers of two for
``ldsampler``), with two seeds, and scored against the scene's reference with its noise removed
(``relmse_unbiased``: the expected error of an image, not of the image against a noisy one), over
the penumbra (the exact shadow masks) and the whole image. The time is the fastest of the renders.
The table gives each sampler's error and its gain over ``independent`` at equal time: the ratio of
error x time (Monte Carlo error falls as 1 / spp, so error x time is the cost of a given error).
The last column holds each sampler against bias: the image mean of 16 passes of 16 spp (seeded
apart) against the reference's, in percent and in standard errors of the difference; a sampler
whose renders are off by many standard errors cannot render a reference, whatever its noise.

    .venv/bin/python benchmarks/samplers.py [--scenes a,b] [--spp 256] [--seeds 2]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")
#: passes of 16 spp whose image mean is held against the reference's (the bias column)
BIAS_PASSES = 16


def sample_count(sampler, spp):
    """The count ``sampler`` renders closest to ``spp`` (what Mitsuba would round it to)."""
    if sampler in ("stratified", "multijitter"):
        return round(math.sqrt(spp)) ** 2
    if sampler == "orthogonal":
        primes = [p for p in range(2, 200) if all(p % q for q in range(2, int(p ** 0.5) + 1))]
        return min(primes, key=lambda p: abs(p * p - spp)) ** 2
    if sampler == "ldsampler":
        return 4 ** round(math.log(spp, 4))
    return spp


def measure(scene_name, spp, seeds, variant=None):
    from radiosity.comparisons import metrics as M
    from radiosity.comparisons.masks import shadow_masks
    from radiosity.references.render import load_reference, render_passes
    from radiosity.runtime import backend
    from radiosity.scene.format import load_scene
    from radiosity.scene.mitsuba_scene import path_scene, render

    scene = load_scene(scene_name)
    ref = load_reference(scene)
    pen = shadow_masks(scene, variant=variant).any_penumbra
    mi = backend.mitsuba(variant)
    rows = []
    for sampler in SAMPLERS:
        n = sample_count(sampler, spp)
        ms = path_scene(mi, scene, n, sampler=sampler)
        render(mi, ms, seed=999, spp=n)  # compile
        errs, pens, secs = [], [], []
        for s in range(seeds):
            t0 = time.perf_counter()
            img = render(mi, ms, seed=1000 + s, spp=n)
            secs.append(time.perf_counter() - t0)
            errs.append(M.relmse_unbiased(ref.image, img, variance=ref.variance))
            pens.append(M.relmse_unbiased(ref.image, img, variance=ref.variance, mask=pen))
        # bias: the image mean of passes of 16 spp against the reference's, in standard errors
        per = 25 if sampler == "orthogonal" else 16  # orthogonal takes primes squared
        bm, bv, _, _ = render_passes(scene, spp=per * BIAS_PASSES, passes=BIAS_PASSES, seed=77, sampler=sampler,
                                     progress=False, variant=variant)
        lum = np.array([0.2126, 0.7152, 0.0722])
        d = float((bm @ lum).mean() - (ref.image @ lum).mean())
        se = float(np.sqrt(((bv + ref.variance) @ lum ** 2).sum()) / (bm.shape[0] * bm.shape[1]))
        rows.append({"scene": scene_name, "sampler": sampler, "spp": n, "seconds": min(secs),
                     "image": float(np.mean(errs)), "penumbra": float(np.mean(pens)),
                     "mean_bias": d / float((ref.image @ lum).mean()), "mean_z": d / se})
    base = rows[0]
    for r in rows:
        for k in ("image", "penumbra"):
            r[f"gain_{k}"] = (base[k] * base["seconds"]) / (r[k] * r["seconds"]) if r[k] > 0 else math.inf
    return rows, ref.meta


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="vega-room,cornell-box,triangle-occluder")
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=2)
    a = ap.parse_args(argv)
    print("| scene | sampler | spp | s | penumbra relMSE | image relMSE | gain at equal time (penumbra, image) "
          "| image mean at 16 spp a pass (25 orthogonal) vs reference |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in a.scenes.split(","):
        rows, meta = measure(name, a.spp, a.seeds)
        for r in rows:
            print(f"| {r['scene']} | {r['sampler']} | {r['spp']} | {r['seconds']:.2f} | {r['penumbra']:.3g} | "
                  f"{r['image']:.3g} | {r['gain_penumbra']:.2f}, {r['gain_image']:.2f} | "
                  f"{100 * r['mean_bias']:+.2f} % ({r['mean_z']:+.1f} s.e.) |", flush=True)


if __name__ == "__main__":
    main()
