"""Published scenes, imported unmodified, against plain-Mitsuba references of the original files.

The files and their sources and licences are in ``tests/data/published/<scene>/`` (``ATTRIBUTION.md``);
each reference (``reference.exr`` and ``reference.json``) was rendered by Mitsuba from the original
file by ``tests/data/published/render_references.py``. The imported scene is rendered at the
reference's resolution (and, for the OBJ, which has no camera, through the reference's camera).

The gates: the image mean of each colour channel within 0.5 % of the reference's, with the two
images' combined standard error of that mean under 0.1 % (so 0.5 % is five of them: a false alarm
about once in two million); the 32 x 32 pixel blocks by a Welch t-test per block and channel (alpha
0.01 over the image, Sidak-corrected: a false alarm in one run of a hundred at most; the seeds are
fixed, so a run's outcome does not change from run to run).

Measured (Mitsuba 3.9.1, llvm_ad_rgb, 128 x 128; R, G, B, the path tracer's standard error about
0.06 %): the path tracer's mean ratio 1.0010 / 1.0011 / 1.0012 on Bitterli's box, 1.0009 / 1.0009 /
1.0011 on McGuire's, 0.9998 / 0.9999 / 0.9997 on Mitsuba's (512 spp), worst blocks 1.1 %, 0.65 % and
0.41 %; radiosity 0.9976 / 0.9977 / 0.9986, 0.9976 / 0.9980 / 0.9987 and 0.9988 / 0.9987 / 0.9993,
2 to 3 s each.
"""

import copy
import functools
import json
from pathlib import Path

import numpy as np
import pytest

from radiosity.io.files import read_exr_file
from radiosity.references.render import render_passes
from radiosity.references.stats import welch_test
from radiosity.scene.files import SceneError
from radiosity.scene.format import parse_scene
from radiosity.scene.importer import import_scene

DATA = Path(__file__).resolve().parents[1] / "data" / "published"
BLOCK = 32
#: the path tracer's render of an imported scene: 256 spp in 16 independent passes (512 for
#: Mitsuba's box, whose blue is dark: the mean's standard error stays under 0.1 %)
SPP, PASSES, SEED = {"mitsuba-cbox": 512}, 16, 1234
#: what each published scene imports to: polygons, materials, and words its notes must hold
EXPECTED = {
    "bitterli-cornell-box": ("scene_v3.xml", 36, 9,
                             ["<integrator type='path'> ignored", "sensor: <sampler type='independent'> ignored",
                              "film: <rfilter type='tent'> ignored"]),
    "mcguire-cornell-box": ("CornellBox-Original.obj", 17, 8,
                            ["2 repeated face(s) dropped", "1 non-planar face(s) split into triangles",
                             "'Ka' ignored", "'Ks' ignored", "an OBJ has no camera"]),
    "mitsuba-cbox": ("cbox.xml", 32, 5,
                     ["'focus_distance' ignored", "1 non-planar face(s) split into triangles",
                      "the spectrum 'radiance' (4 wavelengths) read as RGB 20.71, 10.85, 2.771"]),
}
#: Veach, Ajar without --approximate-materials: one error naming each BSDF it cannot represent
VEACH_ERROR = ("8 BSDF(s) the solver cannot represent (its surfaces are diffuse)", "a textured diffuse",
               "roughconductor", "'MaterialBSDF' (dielectric)", "--approximate-materials")
WITH_REFERENCE = list(EXPECTED)


@functools.lru_cache(maxsize=None)
def _imported(name):
    file = EXPECTED[name][0]
    data, notes = import_scene(DATA / name / file)
    return data, tuple(notes), DATA / name / file


@functools.lru_cache(maxsize=None)
def _reference(name):
    path = DATA / name / "reference.exr"
    meta = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
    image, _ = read_exr_file(path)
    var, _ = read_exr_file(path, "variance.RGB")
    return image.astype(np.float64), var.astype(np.float64), meta


def _scene(name):
    """The imported scene at the reference's resolution (and camera, for the OBJ)."""
    data, _, file = _imported(name)
    _, _, meta = _reference(name)
    data = copy.deepcopy(data)
    cam = data["camera"]
    cam["resolution"] = list(meta["resolution"])
    if "camera" in meta:  # an OBJ: the reference's camera (its fov is along x, as the scene's)
        assert meta["camera"]["fov_axis"] == "x"
        cam.update({k: meta["camera"][k] for k in ("origin", "target", "up", "fov")})
    return parse_scene(data, file)


def _mean_ratio(img, var, name):
    """``(ratio, combined relative standard error)`` of the image mean per channel."""
    ref, rvar, _ = _reference(name)
    n = ref.shape[0] * ref.shape[1]
    m, r = img.mean(axis=(0, 1)), ref.mean(axis=(0, 1))
    sigma = np.sqrt(np.asarray(var, np.float64).sum(axis=(0, 1)) + rvar.sum(axis=(0, 1))) / n / r
    return m / r, sigma


@pytest.mark.parametrize("name", EXPECTED)
def test_published_scene_imports_unmodified(name):
    """The file as published imports: its polygon and material counts, and notes naming what the
    import changed or left out."""
    file, polygons, materials, words = EXPECTED[name]
    data, notes, path = _imported(name)
    scene = parse_scene(data, path)
    assert (len(scene.surfaces), len(scene.materials), len(scene.emitters)) == (polygons, materials, 1)
    text = "\n".join(notes)
    for w in words:
        assert w in text, f"no note says {w!r}; notes:\n{text}"


def test_mitsuba_cbox_spectra_are_mitsubas_rgb():
    """Mitsuba's own Cornell box gives its reflectances and its emitter as spectra (wavelength:value
    lists): they come in as the RGB that Mitsuba's RGB variants render (a reflectance against D65,
    bounded; a radiance against equal energy), to float32, the precision Mitsuba keeps them in."""
    data, _, _ = _imported("mitsuba-cbox")
    m = data["materials"]
    np.testing.assert_allclose(m["red"]["reflectance"], [0.49132, 0.049228, 0.050922], rtol=1e-4)
    np.testing.assert_allclose(m["light"]["reflectance"], [0.776368, 0.779809, 0.776029], rtol=1e-5)
    np.testing.assert_allclose(m["light"]["radiance"], [20.7108, 10.8546, 2.77115], rtol=1e-5)


def test_veach_ajar_is_refused_with_every_bsdf_named():
    """Veach, Ajar: textured, metal and glass BSDFs, refused in one error that names each and the
    option; with the option, its textures are needed (only its scene file is committed), and the
    error names the missing file."""
    with pytest.raises(SceneError) as e:
        import_scene(DATA / "veach-ajar" / "scene_v3.xml")
    for w in VEACH_ERROR:
        assert w in str(e.value)
    with pytest.raises(SceneError, match=r"textures/landscape-with-a-lake\.jpg.*not found"):
        import_scene(DATA / "veach-ajar" / "scene_v3.xml", approximate_materials=True)


@pytest.mark.parametrize("name", EXPECTED)
def test_reference_is_of_the_committed_file(name):
    """Each reference names the SHA-256 of the file it was rendered from, and its noise is small."""
    import hashlib

    _, _, meta = _reference(name)
    src = DATA / name / meta["source"]
    assert hashlib.sha256(src.read_bytes()).hexdigest() == meta["source_sha256"], \
        f"{src} changed since its reference: {meta['regenerate']}"
    assert meta["rel_stderr"]["image_mean"] < 2e-4


@pytest.mark.parametrize("name", WITH_REFERENCE)
def test_path_tracer_matches_plain_mitsuba(name):
    """The project's path tracer (that of ``radiosity reference``) on the imported scene agrees with
    plain Mitsuba on the original file: the mean per channel within 0.5 %, every 32 x 32 block by
    the Welch test."""
    scene = _scene(name)
    ref, rvar, meta = _reference(name)
    mean, var, _, _ = render_passes(scene, spp=SPP.get(name, 256), passes=PASSES, seed=SEED, progress=False,
                                    sampler="independent")
    ratio, sigma = _mean_ratio(mean, var, name)
    assert np.all(sigma < 1e-3), f"the mean's standard error {sigma} is too large for a 0.5 % gate"
    assert np.all(np.abs(ratio - 1) < 5e-3), f"mean ratio {ratio} (standard error {sigma})"
    blocks = welch_test(ref, rvar, meta["passes"] - 1, mean, var, PASSES - 1, block=BLOCK)

    def pool(x):
        h, w = x.shape[:2]
        return x.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, 3).mean(axis=(1, 3))

    worst = float(np.abs(pool(mean) / np.maximum(pool(ref), 1e-30) - 1).max())
    print(f"{name}: mean ratio {ratio} (standard error {sigma}), worst block {100 * worst:.2f} %, "
          f"min p {blocks.min_p:.3g}")
    assert blocks.passed, (f"block {blocks.worst_block}: p {blocks.min_p:.3g} < {blocks.threshold:.3g}; "
                           f"worst block differs by {100 * worst:.2f} %")


@pytest.mark.parametrize("name", WITH_REFERENCE)
def test_radiosity_matches_plain_mitsuba(name):
    """Radiosity at default settings (what ``radiosity solve`` runs): the image mean per channel within
    0.5 % of plain Mitsuba's."""
    from radiosity.pipeline import run

    res = run(_scene(name), progress=False)
    ratio, _ = _mean_ratio(res.image, np.zeros_like(res.image), name)
    print(f"{name}: radiosity's mean ratio {ratio}")
    assert np.all(np.abs(ratio - 1) < 5e-3), f"image mean ratio {ratio}"
