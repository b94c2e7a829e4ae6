"""Mitsuba 3 path-traced references of the built-in scenes.

A reference is rendered in independent passes (different seeds) so that the
per-pixel variance of the mean comes from the spread of the passes. It is
stored as

* ``store/<scene>.exr``: linear RGB float32 mean, plus the layer
  ``variance.RGB`` (float16): the variance of that mean, per pixel;
* ``store/<scene>.json``: the metadata (scene hash, spp, seed, versions, timing,
  standard errors);
* ``store/<scene>.png``: a tone-mapped preview.

Regenerate one with ``radiosity reference SCENE`` (the defaults below are the
committed settings).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.io.files import check_output, package_path, tonemap, write_exr, write_json, write_png
from radiosity.runtime import backend
from radiosity.runtime.progress import Progress
from radiosity.scene.mitsuba_scene import path_scene, render

#: the committed references (package data of ``radiosity.references``)
STORE = package_path("radiosity.references", "store")
DEFAULT_SPP = 4096
DEFAULT_PASSES = 16
DEFAULT_SEED = 0
#: the pixel sampler of references (and of the path tracer the comparisons race): ``multijitter``
#: measured best at equal time among the unbiased samplers on the built-in scenes
#: (``benchmarks/samplers.py``: 2.7 times less penumbra error than ``independent`` at 256 spp on the
#: Vega room). ``stratified`` is as fast but biased: its images are 0.65 to 0.73 % too bright at 16
#: spp per render on the triangle occluder and the Vega room, 1.7 % too dark at 4 (Mitsuba 3.9).
#: A pass rendered with its own seed is an independent scramble, so the passes' spread still gives
#: the variance of their mean.
SAMPLER = "multijitter"
SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")


def valid_sample_count(sampler, spp):
    """Whether ``sampler`` renders exactly ``spp`` samples per pixel: a square for ``stratified``, an
    ``a x ceil(spp / a)`` grid for ``multijitter`` (``a`` the square root rounded down: every square,
    12, 20, 30, ..., not 512), a prime squared for ``orthogonal``, a power of four for
    ``ldsampler`` (Mitsuba rounds other counts up), any count for ``independent``."""
    import math

    spp = int(spp)
    if spp < 1:
        return False
    r = math.isqrt(spp)
    if sampler == "stratified":
        return r * r == spp
    if sampler == "multijitter":  # an a x b grid, a the root rounded down, b = ceil(spp / a)
        return r * -(-spp // r) == spp
    if sampler == "orthogonal":
        return r * r == spp and r >= 2 and all(r % q for q in range(2, math.isqrt(r) + 1))
    if sampler == "ldsampler":  # a power of four
        return spp & (spp - 1) == 0 and r * r == spp
    return True


def noise(mean, variance, mask=None):
    """The reference's own noise in the comparisons' relMSE units (``mean(var / (r^2 + 0.01))``, what
    an exact image scores against it): ``{"image": float, "penumbra": float or None}``, the second
    over ``mask`` (the penumbra's pixels) when given."""
    def relvar(m):
        e = (np.asarray(variance, np.float64) / (np.asarray(mean, np.float64) ** 2 + 0.01)).mean(axis=-1)
        e = e if m is None else e[m]
        return float(e.mean()) if e.size else float("nan")
    return {"image": relvar(None), "penumbra": relvar(mask) if mask is not None and mask.any() else None}


class ReferenceError(RuntimeError):
    """A committed reference is missing or does not match its scene."""


@dataclass
class Reference:
    image: np.ndarray  #: (h, w, 3) float32, linear RGB
    variance: np.ndarray  #: (h, w, 3) float32, variance of the mean per pixel
    meta: dict
    path: Path


def regenerate_command(scene_name, spp=DEFAULT_SPP, seed=DEFAULT_SEED, passes=DEFAULT_PASSES, until=None,
                       sampler=SAMPLER, until_penumbra=None):
    cmd = f"radiosity reference {scene_name} --spp {spp} --seed {seed}"
    if passes != DEFAULT_PASSES:
        cmd += f" --passes {passes}"
    if sampler != SAMPLER:
        cmd += f" --sampler {sampler}"
    if until is not None:
        cmd += f" --until {until:g}"
    if until_penumbra is not None:
        cmd += f" --until-penumbra {until_penumbra:g}"
    return cmd


#: passes rendered before ``until`` is first checked (a variance from fewer passes is too rough)
MIN_PASSES = 16


def checkpoint_path(path):
    """The file where an unfinished reference keeps its passes so far (beside the output)."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial.npz")


def _load_checkpoint(ck, key):
    """The state saved in checkpoint ``ck`` if it was made with the same ``key``, else None."""
    if ck is None or not ck.exists():
        return None
    try:
        with np.load(ck, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            return {"s1": z["s1"], "s2": z["s2"], "done": int(z["done"]), "seconds": float(z["seconds"])}
    except (OSError, KeyError, ValueError):
        return None  # unreadable (a crash while writing it is impossible: it is written atomically)


def _save_checkpoint(ck, key, s1, s2, done, seconds):
    from radiosity.io.files import atomic_path

    with atomic_path(ck) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, key=np.array(key), s1=s1, s2=s2, done=np.array(done), seconds=np.array(seconds))


def render_passes(scene, *, spp, passes=DEFAULT_PASSES, seed=DEFAULT_SEED, resolution=None, variant=None,
                  progress=True, mscene=None, until=None, checkpoint=None, sampler=SAMPLER, until_penumbra=None,
                  penumbra=None):
    """Path trace ``scene`` in independent passes of ``spp / passes`` samples of ``sampler``.

    Pass ``k`` renders with seed ``seed * passes + k`` (an independent scramble of the sampler's
    pattern), so a reference is reproducible pass by pass. ``until``: stop early, once at least
    :data:`MIN_PASSES` passes are done, when the median relative standard error of the lit pixels
    (:func:`standard_errors`) is at most ``until``; ``until_penumbra``: when the reference's noise
    over the ``penumbra`` mask (``(h, w)`` bool; :func:`noise`) is at most that (both must hold
    when both are given). ``checkpoint``: a file where the passes so far are kept after each pass;
    a later call with the same scene, settings and checkpoint resumes from it (an interrupted
    render loses at most one pass). ``mscene`` renders an already loaded Mitsuba scene instead
    (e.g. one read from an exported XML file); its sampler's spp is replaced by ``spp / passes``.

    Returns
    -------
    mean : (h, w, 3) float32
    variance : (h, w, 3) float32
        Variance of ``mean`` (the spread of the passes divided by their count).
    seconds : float
        Render time, the resumed parts included.
    done : int
        Passes rendered (``passes``, or fewer when ``until`` was reached).
    """
    if passes < 2 or spp % passes:
        raise ValueError(f"spp ({spp}) must be a multiple of passes ({passes}), with at least 2 passes")
    if mscene is None and not valid_sample_count(sampler, spp // passes):
        raise ValueError(f"the {sampler} sampler cannot render exactly {spp // passes} samples per pass")
    if until_penumbra is not None and penumbra is None:
        raise ValueError("until_penumbra needs the penumbra mask")
    mi = backend.mitsuba(variant)
    per = spp // passes
    if mscene is not None and checkpoint is not None:
        raise ValueError("a checkpoint describes a render of the scene itself, not of a given Mitsuba scene")
    if mscene is None:
        mscene = path_scene(mi, scene, per, resolution=resolution, sampler=sampler)
    key = f"{scene.digest}|{per}|{passes}|{seed}|{resolution}|{mi.variant()}|{sampler}"
    state = _load_checkpoint(checkpoint, key)
    s1 = s2 = None
    done, seconds = 0, 0.0
    if state is not None:
        s1, s2, done, seconds = state["s1"], state["s2"], state["done"], state["seconds"]

    def stats(s1, s2, n):
        mean = s1 / n
        var = np.maximum(s2 / n - mean * mean, 0.0) * n / (n - 1) / n
        return mean, var

    with Progress(f"reference {scene.name}", passes, enabled=None if progress else False) as bar:
        while done < passes:
            if (until is not None or until_penumbra is not None) and done >= MIN_PASSES:
                m, v = stats(s1, s2, done)
                if (until is None or standard_errors(m, v)["lit_pixel_median"] <= until) and \
                        (until_penumbra is None or noise(m, v, penumbra)["penumbra"] <= until_penumbra):
                    break
            t0 = time.perf_counter()
            img = render(mi, mscene, seed=seed * passes + done, spp=per).astype(np.float64)
            s1 = img if s1 is None else s1 + img
            s2 = img * img if s2 is None else s2 + img * img
            done += 1
            seconds += time.perf_counter() - t0
            if checkpoint is not None:
                _save_checkpoint(checkpoint, key, s1, s2, done, seconds)
            bar.update(done, f"{per} spp/pass")
    mean, var = stats(s1, s2, done)
    return mean.astype(np.float32), var.astype(np.float32), seconds, done


def standard_errors(mean, variance):
    """Relative standard errors of the image mean and of the lit region.

    The lit region is the set of pixels whose luminance exceeds 10% of the
    image's 99th-percentile luminance.
    """
    lum = mean @ np.array([0.2126, 0.7152, 0.0722])
    vlum = variance @ np.array([0.2126, 0.7152, 0.0722]) ** 2
    n = lum.size
    out = {"image_mean": float(np.sqrt(vlum.sum()) / n / max(lum.mean(), 1e-30))}
    lit = lum > 0.1 * np.percentile(lum, 99)
    if not lit.any():  # a black image: no lit region
        return dict(out, lit_mean=math.nan, lit_pixel_median=math.nan, lit_pixel_p95=math.nan, lit_fraction=0.0)
    out["lit_mean"] = float(np.sqrt(vlum[lit].sum()) / lit.sum() / max(lum[lit].mean(), 1e-30))
    rel = np.sqrt(vlum[lit]) / lum[lit]
    out["lit_pixel_median"] = float(np.median(rel))
    out["lit_pixel_p95"] = float(np.percentile(rel, 95))
    out["lit_fraction"] = float(lit.mean())
    return out


def default_reference_path(scene):
    """Where ``radiosity reference`` writes by default: the committed store for a built-in scene (its
    own file), ``out/references/<scene>.exr`` for any other scene file."""
    from radiosity.scene.format import SCENE_DIR

    builtin = SCENE_DIR / f"{scene.name}.toml"
    if builtin.exists() and Path(scene.path).resolve() == builtin.resolve():
        return STORE / f"{scene.name}.exr"
    return Path("out") / "references" / f"{scene.name}.exr"


def write_reference(scene, path=None, *, spp=DEFAULT_SPP, passes=DEFAULT_PASSES, seed=DEFAULT_SEED,
                    resolution=None, variant=None, progress=True, until=None, sampler=SAMPLER, until_penumbra=None,
                    penumbra=None):
    """Render and store a reference (EXR with variance, JSON sidecar, PNG preview).

    The passes so far are kept in :func:`checkpoint_path` beside the output while rendering, so
    an interrupted render resumes where it stopped when called again with the same settings;
    the outputs are written, each whole, only when the render has finished (then the checkpoint
    goes). ``until``, ``until_penumbra``, ``sampler``: see :func:`render_passes`. ``penumbra``
    (``(h, w)`` bool, the pixels partly lit by some emitter): the sidecar gives the reference's
    noise over it (:func:`noise`), the figure the comparisons' penumbra errors must exceed.
    """
    path = check_output(Path(path) if path else default_reference_path(scene), kind="file", suffix=".exr")
    mi = backend.mitsuba(variant)
    ck = checkpoint_path(path)
    mean, var, seconds, done = render_passes(scene, spp=spp, passes=passes, seed=seed, resolution=resolution,
                                             variant=variant, progress=progress, until=until, checkpoint=ck,
                                             sampler=sampler, until_penumbra=until_penumbra, penumbra=penumbra)
    if not (mean > 0).any():
        ck.unlink(missing_ok=True)
        raise ReferenceError(f"scene {scene.name!r} ({scene.path}): the path-traced image is black: the camera sees "
                             "no emitter and no lit surface (check the camera and which way the emitters face); "
                             "nothing was written")
    h, w = mean.shape[:2]
    per = spp // passes
    meta = {
        "scene": scene.name,
        "scene_hash": scene.digest,
        "spp": per * done,
        "passes": done,
        "spp_per_pass": per,
        "seed": seed,
        "sampler": sampler,
        "resolution": [w, h],
        "integrator": "path (max_depth -1, Russian roulette from depth 5)",
        "pixel_filter": "box",
        "variant": mi.variant(),
        **{k: v for k, v in backend.versions().items() if k != "libllvm"},
        "render_time_s": round(seconds, 2),
        "rel_stderr": standard_errors(mean, var),
        "noise": {**noise(mean, var, penumbra), "units": "mean(var / (r^2 + 0.01)): the relMSE an exact image "
                                                         "scores against this reference"},
        "regenerate": regenerate_command(scene_argument(scene), spp, seed, passes, until, sampler, until_penumbra),
    }
    # the preview first, then the image and its sidecar: an interruption between the last two leaves an
    # EXR whose header (scene hash, spp) disagrees with the sidecar, which load_reference refuses
    write_png(path.with_suffix(".png"), tonemap(mean))
    write_exr(path, mean, variance=var, header={"scene": scene.name, "scene_hash": scene.digest, "spp": per * done})
    write_json(path.with_suffix(".json"), meta)
    ck.unlink(missing_ok=True)
    return path, meta


def scene_argument(scene):
    """How the command line names ``scene``: a built-in's name, else its file."""
    return scene.name if default_reference_path(scene).parent == STORE else str(scene.path)


def load_reference(scene, path=None, *, check_hash=True) -> Reference:
    """Load the reference of ``scene``: by default the committed one of a built-in scene, or the
    one ``radiosity reference FILE`` writes for a scene file (:func:`default_reference_path`).

    Raises
    ------
    ReferenceError
        When it is missing or stale (its scene hash differs from the scene's),
        with the command that regenerates it.
    """
    import json

    from radiosity.io.files import ImageError, read_exr_file

    path = Path(path) if path else default_reference_path(scene)
    side = path.with_suffix(".json")
    if not path.exists() or not side.exists():
        raise ReferenceError(f"no reference for scene {scene.name!r} at {path}; "
                             f"render it with: {regenerate_command(scene_argument(scene))}")
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ReferenceError(f"reference sidecar {side} is unreadable or corrupt ({e}); "
                             f"regenerate it with: {regenerate_command(scene_argument(scene))}") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("scene_hash"), str) \
            or not isinstance(meta.get("resolution"), list):
        raise ReferenceError(f"reference sidecar {side} lacks its scene hash or resolution; "
                             f"regenerate it with: {regenerate_command(scene_argument(scene))}")
    # the sidecar's own command renders a committed reference again; a scene file's is named by its path
    again = (meta.get("regenerate") if path.parent == STORE else None) or regenerate_command(scene_argument(scene))
    if check_hash and meta.get("scene_hash") != scene.digest:
        raise ReferenceError(
            f"reference {path} is stale: it was rendered from scene hash {meta.get('scene_hash')}, "
            f"the scene file {scene.path} now hashes to {scene.digest}; "
            f"regenerate it with: {again}")
    try:
        image, header = read_exr_file(path)
        variance, _ = read_exr_file(path, "variance.RGB")
    except ImageError as e:
        raise ReferenceError(f"reference {e}; regenerate it with: "
                             f"{regenerate_command(scene_argument(scene))}") from None
    # the EXR's own header must agree with its sidecar: a file swapped for another scene's, or an EXR and
    # a sidecar from different renders, are refused
    for key, want in (("scene_hash", meta["scene_hash"]), ("spp", meta.get("spp"))):
        got = header.get(key)
        if want is not None and (got is None or str(got) != str(want)):
            raise ReferenceError(f"reference {path}: its header's {key} is {got!r} but its sidecar {side} says "
                                 f"{want!r} (files from different renders); regenerate it with: "
                                 f"{regenerate_command(scene_argument(scene))}")
    h, w = image.shape[:2]
    if [w, h] != list(meta["resolution"]) or variance.shape != image.shape:
        raise ReferenceError(f"reference {path} is {w}x{h}, its sidecar says {meta['resolution']}")
    if not np.isfinite(image).all():
        raise ReferenceError(f"reference {path} has non-finite pixels")
    if not (image > 0).any():
        raise ReferenceError(f"reference {path} is black: no pixel receives light")
    return Reference(image, variance, meta, path)


def load_user_reference(scene, path) -> Reference:
    """A reference the user rendered themselves (any renderer, the scene's camera and resolution).

    ``path`` is an OpenEXR file; its ``variance.RGB`` layer (the variance of the mean per pixel),
    when present, lets the metrics remove the reference's own noise (else it is taken as
    noise-free). A sidecar ``<path>.json`` beside it, when present, must name the scene's hash
    (``scene_hash``), which is checked; without a sidecar the hash is not checked, and the
    report says so (``meta["hash_checked"]``).

    Raises
    ------
    ReferenceError
        When the file is missing, unreadable, non-finite or black, or its sidecar is corrupt or
        names another scene hash.
    """
    import json

    from radiosity.io.files import ImageError, MissingLayerError, read_exr_file

    path = Path(path)
    if not path.is_file():
        raise ReferenceError(f"reference {path}: no such file")
    side = path.with_suffix(".json")
    meta = {"scene": scene.name, "committed": False, "hash_checked": False}
    if side.exists():
        try:
            sm = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ReferenceError(f"reference sidecar {side} is unreadable or corrupt ({e})") from None
        if not isinstance(sm, dict):
            raise ReferenceError(f"reference sidecar {side} is not a JSON object")
        h = sm.get("scene_hash")
        if h is not None:
            if h != scene.digest:
                raise ReferenceError(f"reference {path} was rendered from scene hash {h} (its sidecar {side}), "
                                     f"but scene {scene.name!r} ({scene.path}) hashes to {scene.digest}")
            meta["hash_checked"] = True
        meta.update({k: v for k, v in sm.items() if k not in ("committed", "hash_checked")})
    try:
        image, header = read_exr_file(path)
    except ImageError as e:
        raise ReferenceError(f"reference {e}") from None
    try:
        variance, _ = read_exr_file(path, "variance.RGB")
        meta["variance"] = "from the file's variance.RGB layer"
    except MissingLayerError:
        variance = np.zeros_like(image)
        meta["variance"] = "none in the file: taken as noise-free"
    except ImageError as e:
        raise ReferenceError(f"reference {e}") from None
    if variance.shape != image.shape:
        raise ReferenceError(f"reference {path}: its variance layer is {variance.shape}, its image {image.shape}")
    h, w = image.shape[:2]
    meta["resolution"] = [w, h]
    meta.setdefault("spp", header.get("spp"))
    if not np.isfinite(image).all():
        raise ReferenceError(f"reference {path} has non-finite pixels")
    if not (image > 0).any():
        raise ReferenceError(f"reference {path} is black: no pixel receives light")
    return Reference(image.astype(np.float32), variance.astype(np.float32), meta, path)
