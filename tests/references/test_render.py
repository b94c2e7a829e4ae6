"""The committed path-traced references: current, statistically consistent, reproducible."""

import dataclasses
import json
import tomllib

import numpy as np
import pytest

from helpers import fresh_render
from radiosity.references.render import STORE, ReferenceError, load_reference, render_passes
from radiosity.references.stats import pixel_z_test, welch_test
from radiosity.scene.format import builtin_scenes, load_scene, parse_scene

#: scenes whose gate runs by default: two 512 x 512 ones and the suite (256 x 192, a few seconds each)
FAST = ["cornell-box", "vega-room"] + [n for n in builtin_scenes() if n.startswith("suite-")]


@pytest.mark.parametrize("name", builtin_scenes())
def test_committed_reference_is_current(name):
    """Each built-in scene has a reference whose scene hash matches the scene file."""
    scene = load_scene(name)
    ref = load_reference(scene)  # raises ReferenceError with the regeneration command if stale
    w, h = scene.camera.resolution
    assert ref.image.shape == (h, w, 3)
    assert ref.variance.shape == (h, w, 3)
    assert np.all(np.isfinite(ref.image)) and np.all(ref.image >= 0)
    assert np.all(ref.variance >= 0)
    meta = ref.meta
    for key in ("scene", "scene_hash", "spp", "seed", "resolution", "mitsuba", "drjit", "variant",
                "render_time_s", "rel_stderr", "regenerate"):
        assert key in meta
    # the noise reached: lit-region mean to better than 0.1 %, median lit pixel to better than 3 %
    assert meta["rel_stderr"]["lit_mean"] < 1e-3
    assert meta["rel_stderr"]["lit_pixel_median"] < 0.03
    assert (STORE / f"{name}.png").exists()


def test_stale_reference_names_the_regeneration_command(tmp_path):
    """A scene that no longer matches its reference is refused, with the command to fix it."""
    doc = tomllib.loads((load_scene("cornell-box").path).read_text())
    doc["materials"]["white"]["reflectance"] = [0.5, 0.5, 0.5]
    scene = parse_scene(doc, tmp_path / "cornell-box.toml", name="cornell-box")
    with pytest.raises(ReferenceError, match=r"stale.*radiosity reference cornell-box --spp \d+ --seed \d+"):
        load_reference(scene, STORE / "cornell-box.exr")


def _gate(ref, mean, var, dof, spp=64):
    """The statistical gate of a reference: a fresh render passes the per-block (16 x 16) Welch t-test
    (alpha 0.01, Sidak over the blocks) and the per-pixel Z-test of Mitsuba's render tests (alpha
    0.01, Sidak over the pixels, 99.75 % of the pixels accepting)."""
    blocks = welch_test(ref.image, ref.variance, ref.meta.get("passes", 16) - 1, mean, var, dof, block=16)
    pixels = pixel_z_test(ref.image, ref.variance, mean, var, ref_spp=ref.meta.get("spp"), test_spp=spp)
    return blocks, pixels


@pytest.mark.parametrize("name", FAST + [pytest.param(n, marks=pytest.mark.slow) for n in builtin_scenes()
                                          if n not in FAST])
def test_fresh_render_agrees_with_reference(name):
    """A fresh render (16 passes, the independent sampler: unbiased at any count) passes the gate:
    64 spp (passes of 4) for the scenes of the default run, 256 spp (passes of 16) for the others.

    Passes of 4 samples are too few for the Welch test's normal pass means on some scenes: on
    ``triangle-occluder-rotated`` 2 of 14 fresh renders at 64 spp failed one block (p 1.9e-6 and
    3.0e-7, limit 3.3e-6; each block within 1.6 sigma at three other seeds), against a nominal false
    alarm rate of 1 %; at 256 spp the same seeds pass (min p 3.1e-5 to 4.4e-4)."""
    scene = load_scene(name)
    ref = load_reference(scene)
    spp = 64 if name in FAST else 256
    mean, var, dof = fresh_render(scene, spp=spp)
    blocks, pixels = _gate(ref, mean, var, dof, spp)
    assert blocks.passed, f"min p {blocks.min_p:.3g} < {blocks.threshold:.3g} at block {blocks.worst_block}"
    assert pixels.passed, f"{pixels.accepted_fraction:.4f} of the pixels accept, worst {pixels.worst_pixel}"


def test_the_gate_fails_on_a_reference_made_wrong():
    """A reference corrupted in a block, one 3 % too bright everywhere, and another scene's (a stale
    one) each fail the gate against a fresh render of the Cornell box: the corrupted block and the
    other scene fail both tests, the uniform bias the per-block test (no pixel alone shows 3 %)."""
    scene = load_scene("cornell-box")
    ref = load_reference(scene)
    mean, var, dof = fresh_render(scene)
    blocks, pixels = _gate(ref, mean, var, dof)
    assert blocks.passed and pixels.passed
    corrupted = dataclasses.replace(ref, image=ref.image.copy())
    corrupted.image[200:264, 200:264] *= 1.5
    b, p = _gate(corrupted, mean, var, dof)
    assert not b.passed and not p.passed
    biased = dataclasses.replace(ref, image=ref.image * 1.03)
    b, p = _gate(biased, mean, var, dof)
    assert not b.passed
    other = load_reference(load_scene("triangle-occluder"))
    b, p = _gate(other, mean, var, dof)
    assert not b.passed and not p.passed


def test_same_seed_is_bit_identical():
    """Two renders with the same seed are bit-identical; another seed differs."""
    scene = load_scene("triangle-occluder")
    a, va, _, _ = render_passes(scene, spp=8, passes=2, seed=7, resolution=(64, 64), progress=False)
    b, vb, _, _ = render_passes(scene, spp=8, passes=2, seed=7, resolution=(64, 64), progress=False)
    c, _, _, _ = render_passes(scene, spp=8, passes=2, seed=8, resolution=(64, 64), progress=False)
    assert np.array_equal(a, b) and np.array_equal(va, vb)
    assert not np.array_equal(a, c)


def test_sidecar_matches_exr_header():
    """The JSON sidecar and the EXR header name the same scene version."""
    import OpenEXR

    for name in builtin_scenes():
        meta = json.loads((STORE / f"{name}.json").read_text())
        hdr = OpenEXR.File(str(STORE / f"{name}.exr")).header()
        assert hdr["scene_hash"] == meta["scene_hash"]
        assert int(hdr["spp"]) == meta["spp"]


def test_an_interrupted_reference_resumes_to_the_same_image(tmp_path, monkeypatch):
    """Ctrl-C during the third pass of a reference leaves no output file, only the checkpoint of
    the two passes done; running it again resumes there (two more renders, not four) and gives
    the image and variance of an uninterrupted render bit for bit; the checkpoint goes."""
    import radiosity.references.render as rr

    scene = load_scene("triangle-occluder")
    kw = dict(spp=16, passes=4, seed=3, resolution=(32, 32), progress=False)
    whole, _ = rr.write_reference(scene, tmp_path / "whole" / "r.exr", **kw)
    calls = {"n": 0}
    real = rr.render

    def counting(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(rr, "render", counting)
    out = tmp_path / "cut" / "r.exr"
    with pytest.raises(KeyboardInterrupt):
        rr.write_reference(scene, out, **kw)
    assert [p.name for p in out.parent.iterdir()] == [rr.checkpoint_path(out).name]
    calls["n"] = -100  # no interruption now
    _, meta = rr.write_reference(scene, out, **kw)
    assert calls["n"] == -98 and meta["passes"] == 4 and meta["spp"] == 16
    assert sorted(p.name for p in out.parent.iterdir()) == ["r.exr", "r.json", "r.png"]
    a, b = load_reference(scene, whole), load_reference(scene, out)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.variance, b.variance)


def test_a_reference_stops_once_its_noise_target_is_reached(tmp_path):
    """``until``: passes stop at the first count (from 16 on) whose lit-pixel median relative
    standard error is at most the target; a target already met after 16 passes stops there."""
    from radiosity.references.render import write_reference

    scene = load_scene("triangle-occluder")
    _, loose = write_reference(scene, tmp_path / "a.exr", spp=64 * 4, passes=64, resolution=(32, 32),
                               progress=False, until=1.0)
    assert loose["passes"] == 16 and loose["spp"] == 64
    _, tight = write_reference(scene, tmp_path / "b.exr", spp=64 * 4, passes=64, resolution=(32, 32),
                               progress=False, until=0.03)
    assert 16 < tight["passes"] <= 64 and tight["rel_stderr"]["lit_pixel_median"] <= 0.03
    assert "--until 0.03" in tight["regenerate"] and "--passes 64" in tight["regenerate"]


def test_written_reference_round_trips(tmp_path):
    """write_reference stores EXR (mean and variance), JSON and PNG that load_reference reads back."""
    from radiosity.references.render import write_reference

    scene = load_scene("triangle-occluder")
    path, meta = write_reference(scene, tmp_path / "t.exr", spp=16, passes=4, seed=5, resolution=(48, 32),
                                 progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.exr", "t.json", "t.png"]
    ref = load_reference(scene, path)
    assert ref.image.shape == (32, 48, 3) and ref.meta["spp"] == 16 and ref.meta["scene_hash"] == scene.digest
    assert np.all(ref.variance >= 0) and ref.variance.max() > 0


def test_a_scalar_variant_renders_the_same_reference():
    """``radiosity reference --variant scalar_rgb`` path-traces (the scalar variants render
    references only): the triangle occluder at 32 x 32, 256 spp in 8 passes, has the image mean
    of the vectorised variant's render within four combined standard errors, per channel."""
    scene = load_scene("triangle-occluder")
    out = {}
    for variant in ("scalar_rgb", "llvm_ad_rgb"):
        mean, var, _, _ = render_passes(scene, spp=256, passes=8, seed=3, resolution=(32, 32), variant=variant,
                                        progress=False, sampler="independent")
        n = mean.shape[0] * mean.shape[1]
        out[variant] = (mean.mean(axis=(0, 1)), np.sqrt(var.sum(axis=(0, 1))) / n)
    (a, sa), (b, sb) = out["scalar_rgb"], out["llvm_ad_rgb"]
    assert np.all(a > 0)
    assert np.all(np.abs(a - b) <= 4 * np.hypot(sa, sb)), (a, b, sa, sb)
