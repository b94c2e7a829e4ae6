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


def test_compare_without_a_current_reference_says_how_to_render_one(tmp_path, capsys):
    """A scene whose reference is missing, and one whose committed reference is stale (the
    scene file changed since), both stop the comparison before any variant runs, with the
    command that renders the reference."""
    from radiosity.scene import SCENE_DIR

    text = (SCENE_DIR / "triangle-occluder.toml").read_text()
    other = tmp_path / "my-scene.toml"
    other.write_text(text)
    assert main(["compare", str(other), "--meshers", "uniform", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "no reference for scene 'my-scene'" in err and "radiosity reference my-scene" in err
    stale = tmp_path / "triangle-occluder.toml"
    changed = text.replace("reflectance = [0.78, 0.78, 0.78]", "reflectance = [0.7, 0.78, 0.78]", 1)
    assert changed != text
    stale.write_text(changed)
    assert main(["compare", str(stale), "--meshers", "uniform", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "is stale" in err and "radiosity reference triangle-occluder" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
