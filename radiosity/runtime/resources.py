"""Resource limits said before the work: the memory a solve or a render needs against what the
machine (or the address-space limit) makes available, and Mitsuba's own limits.
"""

from __future__ import annotations


class SizeError(RuntimeError):
    """A solve would need more memory than the machine has (said before the work starts)."""


#: memory per pair of the last solve's leaf gather (a leaf and a link on it or on an ancestor) while
#: it is built: its sources pushed down (about twice the pairs), their indices, visibility, distance,
#: form factor and matrix entry; `benchmarks/scaling.py --random` measures a 300-box room of 56
#: million pairs passing 11 GB before it failed
BYTES_PER_LEAF_GATHER_PAIR = 200


def leaf_gather_refusal(pairs):
    """Why the last solve's leaf gather of ``pairs`` pairs cannot be built (it would need more
    than half the available memory), or None."""
    need, have = pairs * BYTES_PER_LEAF_GATHER_PAIR, available_memory()
    if have is None or need <= 0.5 * have:
        return None
    return (f"the leaf gather's {pairs:,} pairs would need about {size_text(need)} of the "
            f"{size_text(have)} available: the last solve gathered through the push")


#: memory per initial link, for the up-front estimate: `benchmarks/scaling.py` measures about 430 B
#: per link, everything included (the peak resident set over the 27-polygon scene's, 2,976 MB
#: against 495 MB for 6.0 million links at 5,007 polygons); with a margin of 2.4 for the
#: refinement's growth and its temporaries
BYTES_PER_LINK = 1024


def available_memory():
    """Bytes of memory available to this process: the machine's ``MemAvailable``, or less where the
    process's address space is limited (``ulimit -v``): that limit less the space already mapped.
    None where unknown."""
    import resource

    have = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    have = int(line.split()[1]) * 1024
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/status") as f:
                mapped = next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith("VmSize:"))
            have = max(0, soft - mapped) if have is None else min(have, max(0, soft - mapped))
    except (OSError, ValueError, StopIteration):
        pass
    return have


def check_initial_links(scene, n_links, n_roots, clustered=False):
    """Raise :class:`SizeError` when ``n_links`` initial links would not fit in available memory
    (``clustered``: they are the element pairs and cluster links that the clusters' first
    refinement left, counted before the element pairs are evaluated)."""
    need = n_links * BYTES_PER_LINK
    have = available_memory()
    if have is not None and need > 0.8 * have:
        how = ("the clusters' first refinement leaves them (raise bf_eps, or merge small polygons)" if clustered
               else "the hierarchy links every facing pair of pieces: merge small polygons, split the scene or "
                    "turn clustering on")
        raise SizeError(f"scene {scene.name!r} ({scene.path}): its {len(scene.surfaces):,} surfaces in "
                        f"{n_roots:,} convex pieces make {n_links:,} initial links, which need about "
                        f"{size_text(need)}; {size_text(have)} is available ({how})")


#: memory of the refinement's next step, for the check at each of its steps (measured with
#: tracemalloc on the Cornell box's refinement, 2.9 kB per pair of an evaluated block): per pair of
#: the block being evaluated (its rays' end points, its quadrature; the caller gives the block's
#: size), per candidate pair (its evaluated arrays and its split), and per link held (the links'
#: arrays are copied when the accepted ones join them)
BYTES_PER_EVALUATED_PAIR, BYTES_PER_CANDIDATE, BYTES_PER_HELD_LINK = 3072, 96, 40
#: per candidate pair of a step of the clusters' refinement, which evaluates no pair with rays
#: (its oracle and its split: 175 to 459 B measured the same way over the largest steps of a drawn
#: 120-box room), rounded up
BYTES_PER_CLUSTER_CANDIDATE = 512


def refinement_need(held, candidates, block, per_candidate=BYTES_PER_CANDIDATE):
    """Bytes the refinement's next step needs: ``candidates`` pairs (``per_candidate`` bytes each)
    to evaluate, ``block`` at a time, beside ``held`` links."""
    return (min(candidates, block) * BYTES_PER_EVALUATED_PAIR + candidates * per_candidate
            + held * BYTES_PER_HELD_LINK)


def check_refinement(scene, stage, held, candidates, block, per_candidate=BYTES_PER_CANDIDATE):
    """Raise :class:`SizeError` when the refinement's next step (``stage`` names it) would not fit:
    ``candidates`` pairs to evaluate (``block`` at a time; 0 where the step traces no rays) or
    split beside the ``held`` links already made (:func:`refinement_need`), against the memory
    still available."""
    need = refinement_need(held, candidates, block, per_candidate)
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise SizeError(f"scene {scene.name!r} ({scene.path}): the refinement ({stage}) holds {held:,} links and "
                        f"has {candidates:,} more pairs to evaluate, which need about {size_text(need)}; "
                        f"{size_text(have)} is available (raise bf_eps or f_eps, or lower max_elements)")


def size_text(n):
    """A byte count for a message: GiB to one decimal, or MiB below 1 GiB."""
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.1f} MiB"


#: Mitsuba renders at most this many samples in one call (its variants index them with 32 bits;
#: past it Mitsuba's own split fails on sample counts it cannot divide)
MAX_RENDER_SAMPLES = 2**32 - 1
#: largest side of a film in pixels (Mitsuba's film sizes are 32-bit integers)
MAX_FILM_SIDE = 2**31 - 1
#: memory per pixel of a render, for the up-front check: the film's channels and weights, the
#: image and its float64 copies, and a reference's two float64 accumulators
RENDER_BYTES_PER_PIXEL = 160


def check_render(width, height, spp, what):
    """Raise :class:`SizeError` when a render of ``width x height`` pixels at ``spp`` samples per
    pixel in one call cannot be held: more samples than Mitsuba renders at once
    (:data:`MAX_RENDER_SAMPLES`), or more memory than is available. ``what`` names the render in
    the message (``"scene 'x': the reference"``)."""
    width, height, spp = int(width), int(height), int(spp)
    if max(width, height) > MAX_FILM_SIDE:
        raise SizeError(f"{what}: a film of {width:,} x {height:,} pixels is over Mitsuba's limit of "
                        f"{MAX_FILM_SIDE:,} pixels a side")
    samples = width * height * max(spp, 1)
    if samples > MAX_RENDER_SAMPLES:
        raise SizeError(f"{what}: {width:,} x {height:,} pixels at {spp:,} samples per pixel make {samples:,} "
                        f"samples in one render, over Mitsuba's limit of {MAX_RENDER_SAMPLES:,} (2^32 - 1); lower "
                        f"the resolution or the samples per pass")
    need = width * height * RENDER_BYTES_PER_PIXEL
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise SizeError(f"{what}: a film of {width:,} x {height:,} pixels needs about {size_text(need)} "
                        f"({RENDER_BYTES_PER_PIXEL} B a pixel); {size_text(have)} is available")
