"""The comparison harness: the path-tracing model and equal time, a missing reference."""


import pytest

from radiosity.cli import main
from radiosity.comparisons.harness import equal_time


def test_path_tracing_model_and_equal_time():
    """Images with relMSE = 0.2 / spp exactly (after the reference's noise is removed) rendered
    in 0.1 + 0.01 spp seconds: the fit recovers c = 0.2, a = 0.1, b = 0.01 and the log-log
    slope against time; reaching 1e-3 takes 200 spp, 2.1 s, beyond the measured 1..64 spp;
    reaching 0.02 takes 10 spp (inside); an error within the reference's noise (<= 0) takes
    unbounded time."""
    from radiosity.comparisons.harness import fit_curve

    pts = [{"spp": n, "seconds": 0.1 + 0.01 * n, "relmse": 0.2 / n + 1e-4, "relmse_unbiased": 0.2 / n,
            "penumbra_relmse": 0.4 / n, "penumbra_relmse_unbiased": 0.4 / n} for n in (1, 2, 4, 8, 16, 32, 64)]
    fit = fit_curve(pts)
    assert fit["relmse"]["c"] == pytest.approx(0.2, rel=1e-9)
    assert fit["penumbra_relmse"]["c"] == pytest.approx(0.4, rel=1e-9)
    assert fit["time"]["a"] == pytest.approx(0.1, rel=1e-9) and fit["time"]["b"] == pytest.approx(0.01, rel=1e-9)
    assert -2.0 < fit["relmse"]["slope"] < -1.0  # the fixed cost makes error fall faster than time grows
    curve = {"points": pts, "fit": fit}
    far = equal_time(curve, "relmse", 1e-3)
    assert far["spp"] == pytest.approx(200.0) and far["seconds"] == pytest.approx(2.1) and far["extrapolated"]
    near = equal_time(curve, "relmse", 0.02)
    assert near["spp"] == pytest.approx(10.0) and not near["extrapolated"]
    assert equal_time(curve, "relmse", -1e-5)["seconds"] == float("inf")


def test_compare_without_a_current_reference_says_how_to_render_one(tmp_path, capsys, monkeypatch):
    """A scene file whose reference is missing, and one whose reference is stale (the scene file
    changed since it was rendered), both stop the comparison before any variant runs, with the
    command that renders the reference; a scene file's reference is looked for where that command
    writes it (``out/references/NAME.exr``)."""
    import shutil

    from radiosity.references.render import STORE
    from radiosity.scene.format import SCENE_DIR

    monkeypatch.chdir(tmp_path)
    text = (SCENE_DIR / "triangle-occluder.toml").read_text()
    other = tmp_path / "my-scene.toml"
    other.write_text(text)
    assert main(["compare", str(other), "--meshers", "uniform", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "no reference for scene 'my-scene' at out/references/my-scene.exr" in err
    assert f"radiosity reference {other}" in err
    stale = tmp_path / "triangle-occluder.toml"
    changed = text.replace("reflectance = [0.78, 0.78, 0.78]", "reflectance = [0.7, 0.78, 0.78]", 1)
    assert changed != text
    stale.write_text(changed)
    (tmp_path / "out" / "references").mkdir(parents=True)
    for ext in (".exr", ".json"):  # the reference of the file as it was
        shutil.copy(STORE / f"triangle-occluder{ext}", tmp_path / "out" / "references" / f"triangle-occluder{ext}")
    assert main(["compare", str(stale), "--meshers", "uniform", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "is stale" in err and "radiosity reference" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_equal_time_against_a_measured_curve():
    """Denoised path tracing has no 1/spp model: its equal time is interpolated log-log between
    the measured points. Points (1 s, 1e-2), (4 s, 1e-3), (16 s, 5e-4): reaching 1e-3 takes 4 s
    (a measured point), sqrt(1e-2 * 1e-3) takes 2 s (half-way in log), 2.5e-4 is past the last
    point (extrapolated along the last segment: 64 s), and an error above the first point's is
    reached by 1 s at most."""
    pts = [{"spp": n, "seconds": s, "relmse_unbiased": e, "penumbra_relmse_unbiased": e}
           for n, s, e in ((1, 1.0, 1e-2), (4, 4.0, 1e-3), (16, 16.0, 5e-4))]
    curve = {"points": pts, "fit": {}, "denoised": True}
    assert equal_time(curve, "relmse", 1e-3)["seconds"] == pytest.approx(4.0)
    mid = equal_time(curve, "penumbra_relmse", (1e-2 * 1e-3) ** 0.5)
    assert mid["seconds"] == pytest.approx(2.0) and mid["spp"] == pytest.approx(2.0) and not mid["extrapolated"]
    past = equal_time(curve, "relmse", 2.5e-4)
    assert past["seconds"] == pytest.approx(64.0) and past["extrapolated"]
    above = equal_time(curve, "relmse", 0.5)
    assert above["seconds"] == 1.0 and above["extrapolated"]
    assert equal_time(curve, "relmse", 0.0)["seconds"] == float("inf")


def test_denoising_lowers_the_error_at_a_few_samples():
    """OIDN with albedo and normal AOVs: at 4 spp the denoised image of the triangle occluder is
    at least twice as close to the reference (relMSE, the reference's noise removed) as the same
    noisy render (same seed: the same colours), measured 3.3x; the denoiser costs under a second."""
    from radiosity.comparisons.harness import path_tracing_curve, prepare
    from radiosity.scene.format import load_scene

    ctx = prepare(load_scene("triangle-occluder"), warm=False)
    plain = path_tracing_curve(ctx, (4,))["points"][0]
    den = path_tracing_curve(ctx, (4,), denoise=True)["points"][0]
    assert den["relmse_unbiased"] < 0.5 * plain["relmse_unbiased"]
    assert den["render_s"] > 0 and 0 < den["denoise_s"] < 5.0


def test_compare_against_a_users_reference(tmp_path, capsys, tiny):
    """``--reference``: an EXR without a sidecar is scored, and the report says its scene hash was
    not checked; a sidecar naming another scene hash is refused, naming both; one naming the
    scene's own hash is checked."""
    import json
    import shutil

    scene, rendered = tiny  # the small room of the command tests and its reference
    ref = tmp_path / "mine.exr"
    shutil.copy(rendered, ref)
    argv = ["compare", str(scene), "--meshers", "uniform", "--pt-spp", "", "--sweep", "", "--breakdown",
            "none", "--workers", "0", "--seed", "0", "--reference", str(ref)]
    assert main(argv + ["--out", str(tmp_path / "a")]) == 0
    md = (tmp_path / "a" / "report.md").read_text()
    assert "NOT checked against the scene" in md
    data = json.loads((tmp_path / "a" / "report.json").read_text())
    assert data["reference"]["path"] == str(ref) and data["reference"]["hash_checked"] is False
    committed = json.loads(rendered.with_suffix(".json").read_text())
    (tmp_path / "mine.json").write_text(json.dumps({"scene_hash": "0" * 16}))
    capsys.readouterr()
    assert main(argv + ["--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "mine.exr was rendered from scene hash 0000000000000000" in err and committed["scene_hash"] in err
    (tmp_path / "mine.json").write_text(json.dumps({"scene_hash": committed["scene_hash"], "spp": 2048}))
    assert main(argv + ["--out", str(tmp_path / "c")]) == 0
    data = json.loads((tmp_path / "c" / "report.json").read_text())
    assert data["reference"]["hash_checked"] is True
    assert "its sidecar's scene hash checked" in (tmp_path / "c" / "report.md").read_text()


def test_a_users_thresholds_are_held_with_a_junit_report_and_exit_status_3(tmp_path, capsys, tiny):
    """``compare --thresholds FILE`` (the thresholds file format, for any scene and variant): limits
    that hold exit 0; a broken one exits 3, names the metric, and ``thresholds.xml`` is a JUnit
    suite with one test case per limit and a failure for the broken one. A file for another scene
    is refused before any work."""
    import json
    import xml.etree.ElementTree as ET

    scene, ref = tiny  # the small room of the command tests (scene "tiny") and its reference
    argv = ["compare", str(scene), "--meshers", "uniform", "--pt-spp", "", "--sweep", "", "--breakdown",
            "none", "--workers", "0", "--seed", "0", "--reference", str(ref)]
    good = tmp_path / "good.toml"
    good.write_text('scene = "tiny"\nvariant = "uniform"\n[limits]\n'
                    'elements = { min = 1, max = 1000000, measured = 100 }\n'
                    'image_flip = { max = 1.0, measured = 0.1 }\n')
    assert main(argv + ["--thresholds", str(good), "--out", str(tmp_path / "a")]) == 0
    suite = ET.parse(tmp_path / "a" / "thresholds.xml").getroot()
    assert suite.tag == "testsuite" and suite.get("tests") == "2" and suite.get("failures") == "0"
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "tiny"\nvariant = "uniform"\n[limits]\n'
                   'elements = { min = 1, max = 1000000, measured = 100 }\n'
                   'image_flip = { max = 1e-9, measured = 1e-9 }\n')
    capsys.readouterr()
    assert main(argv + ["--thresholds", str(bad), "--out", str(tmp_path / "b")]) == 3
    assert "image_flip" in capsys.readouterr().err
    suite = ET.parse(tmp_path / "b" / "thresholds.xml").getroot()
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert suite.get("failures") == "1" and cases["image_flip"].find("failure") is not None
    assert cases["elements"].find("failure") is None
    data = json.loads((tmp_path / "b" / "report.json").read_text())
    assert data["thresholds"]["passed"] is False
    assert "1 of 2 limits hold" in (tmp_path / "b" / "report.md").read_text()
    other = tmp_path / "other.toml"
    other.write_text('scene = "vega-room"\n[limits]\nelements = { max = 10, measured = 5 }\n')
    assert main(argv + ["--thresholds", str(other), "--out", str(tmp_path / "c")]) == 2
    assert "not 'tiny'" in capsys.readouterr().err and not (tmp_path / "c").exists()
