"""The comparison harness: variants files, shadow masks, the compare and diff commands, the report
and how a browser shows it."""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from comparisons.harness import compare, equal_time
from comparisons.masks import shadow_masks
from comparisons.metrics import luminance
from comparisons.variants import VariantError, load_variants, parse_variants
from radiosity.cli import main
from radiosity.io import write_exr
from radiosity.scene import load_scene
from references.render import load_reference

# ----------------------------------------------------------------------------
# Variants files
# ----------------------------------------------------------------------------


def test_default_variants_cover_the_meshers_of_the_report():
    variants, default = load_variants()
    meshers = {v.mesher for v in variants}
    assert {"uniform", "seed-split", "seed-split-umbra", "approx-dm", "approx-dm-quality"} <= meshers
    hier = {(v.mesher, v.options.get("hierarchy")) for v in variants}
    assert ("seed-split-umbra", "flat") in hier and ("seed-split-umbra", "tree") in hier
    assert default in {v.name for v in variants}


@pytest.mark.parametrize("doc, message", [
    ({"variant": [{"name": "a", "mesher": "uniform", "colour": 1}]}, "variant 'a': unknown key"),
    ({"variant": [{"name": "a", "mesher": "nope"}]}, "variant 'a': unknown mesher 'nope'"),
    ({"variant": [{"name": "a", "mesher": "seed-split", "options": {"grid": 2}}]}, "has no option 'grid'"),
    ({"variant": [{"name": "a", "mesher": "approx-dm-quality", "options": {"min_angle": "big"}}]},
     "option 'min_angle' must be of type float"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"bf": 1}}]}, "unknown solver setting 'bf'"),
    ({"variant": [{"name": "a", "mesher": "uniform"}, {"name": "a", "mesher": "uniform"}]}, "name used twice"),
    ({"variant": [{"mesher": "uniform"}]}, "variant 1: needs a string 'name'"),
    ({"variant": [{"name": "a/b", "mesher": "uniform"}]}, "folder name"),
    ({"default": "b", "variant": [{"name": "a", "mesher": "uniform"}]}, "default: names no variant"),
    ({"variants": []}, "unknown key"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"seed": 3}}]}, "'seed' is the comparison's own"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"bf_eps": "big"}}]},
     "solver setting 'bf_eps' must be of type float"),
    ({"variant": [{"name": "a", "mesher": "uniform", "sweep": [2.0, -1.0]}]}, "'sweep' must be a list of positive"),
])
def test_bad_variants_files_name_the_file_the_variant_and_the_problem(doc, message):
    with pytest.raises(VariantError, match=message) as e:
        parse_variants(doc, "my-variants.toml")
    assert str(e.value).startswith("my-variants.toml: ")


def test_variants_named_twice_or_bad_number_lists_are_errors(capsys):
    from comparisons.variants import select

    variants, _ = load_variants()
    with pytest.raises(VariantError, match="names a variant twice"):
        select(variants, ["uniform", "uniform"])
    with pytest.raises(SystemExit):
        main(["compare", "triangle-occluder", "--pt-spp", "1,x"])
    assert "expected comma-separated positive numbers" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["compare", "triangle-occluder", "--sweep", "0"])
    assert "expected positive numbers" in capsys.readouterr().err


def test_variants_file_errors_reach_the_command_line(tmp_path, capsys):
    f = tmp_path / "v.toml"
    f.write_text('[[variant]]\nname = "x"\nmesher = "uniform"\nextra = 1\n')
    assert main(["compare", "triangle-occluder", "--variants", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "variant 'x'" in err and "unknown key" in err
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------
# Shadow masks
# ----------------------------------------------------------------------------


def test_shadow_masks_of_the_triangle_occluder_sit_on_the_floor_and_are_darker():
    """The masks come from the shadow polygons alone; in the path-traced reference the umbra
    pixels must be darker than the penumbra pixels, and those darker than the lit floor (which
    is mostly its far half, so the margin is small). Measured mean luminances: umbra 0.042,
    penumbra 0.127, lit floor 0.140."""
    from radiosity.display import surface_labels

    s = load_scene("triangle-occluder")
    m = shadow_masks(s)
    assert [list(c) for c in m.clusters] == [["light"]]
    umb, pen = m.umbra[0], m.penumbra[0]
    assert not (umb & pen).any()
    labels = surface_labels(s)
    floor = [x.name for x in s.surfaces].index("floor")
    assert umb.sum() > 100 and pen.sum() > 5000
    on_floor = (labels == floor) | (labels < 0)
    assert on_floor[umb].all() and on_floor[pen].mean() > 0.99
    lum = luminance(load_reference(s).image)
    lit = (labels == floor) & ~pen & ~umb
    lu, lp, ll = lum[umb].mean(), lum[pen].mean(), lum[lit].mean()
    assert lu < 0.4 * lp and lp < ll, (lu, lp, ll)
    # the umbra sees none of the light: only indirect light, a third of the lit floor at most
    assert lu < 0.35 * ll


def _iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


def test_exact_and_polygon_masks_agree_for_one_convex_occluder():
    """With a single convex occluder the approximate shadow polygons are exact, so both
    constructions give the same masks up to edge pixels (measured IoU: penumbra 0.999,
    umbra 0.99)."""
    s = load_scene("triangle-occluder")
    a, b = shadow_masks(s, method="exact"), shadow_masks(s, method="polygons")
    assert a.method == "exact" and b.method == "polygons"
    assert _iou(a.penumbra[0], b.penumbra[0]) > 0.99
    assert _iou(a.umbra[0], b.umbra[0]) > 0.95


def test_exact_masks_have_no_false_penumbra_where_occluders_meet():
    """The Vega room's blue light seen past the corner of the ceiling and the window wall:
    the union of the two occluders' umbras leaves a false penumbra strip across the back wall
    and the floor (measured 9135 penumbra pixels); the exact masks have only the window's own
    penumbra (measured 3354), and every exact penumbra pixel of the blue light lies on the
    floor, the table or the legs, under the window's light."""
    from radiosity.display import surface_labels

    s = load_scene("vega-room")
    a, b = shadow_masks(s, method="exact"), shadow_masks(s, method="polygons")
    names = [x.name for x in s.surfaces]
    k = [list(c) for c in a.clusters].index(["blue_light"])
    assert a.penumbra[k].sum() < 0.5 * b.penumbra[k].sum()
    labels = surface_labels(s)
    lab = labels[a.penumbra[k] & (labels >= 0)]
    where = {names[i] for i in np.unique(lab)}
    assert where <= {"floor"} | {n for n in names if n.startswith(("tabletop", "leg"))}, where
    back = names.index("back_wall")
    assert (labels[b.penumbra[k]] == back).sum() > 500  # the false strip of the polygons


def test_path_tracing_model_and_equal_time():
    """Images with relMSE = 0.2 / spp exactly (after the reference's noise is removed) rendered
    in 0.1 + 0.01 spp seconds: the fit recovers c = 0.2, a = 0.1, b = 0.01 and the log-log
    slope against time; reaching 1e-3 takes 200 spp, 2.1 s, beyond the measured 1..64 spp;
    reaching 0.02 takes 10 spp (inside); an error within the reference's noise (<= 0) takes
    unbounded time."""
    from comparisons.harness import fit_curve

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


def test_best_value_per_column_follows_each_metrics_direction():
    """Lower is better for errors, higher for SSIM; extrapolated or missing values never win."""
    from comparisons.report import best_per_column

    def rec(name, relmse, ssim, speedup, extrapolated):
        return {"name": name, "status": "ok", "metrics": {"image": {"relmse": relmse, "ssim": ssim}},
                "equal_time": {"penumbra_relmse": {"speedup": speedup, "extrapolated": extrapolated}}}

    best = best_per_column([rec("a", 0.1, 0.9, 50.0, True), rec("b", 0.2, 0.95, 5.0, False),
                            {"name": "c", "status": "failed"}])
    assert best["relmse"] == 0.1 and best["ssim"] == 0.95 and best["pt_speedup"] == 5.0


# ----------------------------------------------------------------------------
# A whole comparison (small: two variants, a failing one, a short path-tracing curve)
# ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from comparisons.variants import Variant

    out = tmp_path_factory.mktemp("compare")
    s = load_scene("triangle-occluder")
    variants = [Variant("uniform", "uniform"),
                Variant("broken", "seed-split", {"split_order": "sideways"}, description="fails on purpose"),
                Variant("approx-dm-quality", "approx-dm-quality")]
    data = compare(s, variants, out, pt_spp=(1, 4), sweep=(4.0,), log=lambda *a: None)
    return out, data


def test_report_files_and_numbers(report):
    out, data = report
    for f in ("report.html", "report.json", "report.md", "reference.png", "plots/error_vs_time.png",
              "plots/error_vs_elements.png", "plots/slivers.png"):
        assert (out / f).stat().st_size > 0, f
    j = json.loads((out / "report.json").read_text())
    names = [v["name"] for v in j["variants"]]
    assert names == ["uniform", "broken", "approx-dm-quality"]
    ok = [v for v in j["variants"] if v["status"] == "ok"]
    assert len(ok) == 2
    for v in ok:
        m = v["metrics"]
        for where in ("image", "penumbra", "umbra"):
            assert 0 < m[where]["relmse"] < 0.05 and 0 < m[where]["flip"] < 0.5 and 0.5 < m[where]["ssim"] <= 1
        assert m["boundary"]["reference_pixels"] > 0 and m["boundary"]["hd95_px"] < 40
        assert v["mesh"]["elements"] > 100 and v["mesh"]["links"] > v["mesh"]["elements"]
        assert len(v["sweep"]) == 2 and v["sweep"][0]["elements"] < v["sweep"][1]["elements"]
        assert v["equal_time"]["penumbra_relmse"]["seconds"] > 0
        assert v["rss_increase_mb"] >= 0 and v["peak_rss_mb"] >= v["rss_increase_mb"]
        assert v["metrics"]["image"]["relmse_unbiased"] < v["metrics"]["image"]["relmse"]
        for f in v["files"].values():
            assert (out / f).exists()
    # path tracing: relMSE falls about as 1/spp (slope -1 against time, RMSE as t^-1/2)
    pts = j["path_tracing"]["points"]
    assert [p["spp"] for p in pts] == [1, 4]
    assert 2.5 < pts[0]["relmse"] / pts[1]["relmse"] < 5.5
    assert j["variants"][0]["vs_uniform"]["ratio"] == pytest.approx(1.0)  # uniform against itself
    assert "vs_uniform" in j["variants"][2]
    assert j["masks"]["drawn_surface"] == "floor"
    md = (out / "report.md").read_text()
    assert "| uniform |" in md and "broken | failed:" in md and "relMSE" in md
    assert "At equal element count" in md and "times faster" in md
    html_text = (out / "report.html").read_text()
    assert "http://" not in html_text and "https://" not in html_text  # nothing to fetch: no network


def test_a_failing_variant_is_reported_and_the_others_still_run(report):
    _, data = report
    broken = data["variants"][1]
    assert broken["status"] == "failed" and "split_order" in broken["error"]
    assert data["variants"][2]["status"] == "ok"


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def test_report_opens_in_headless_chromium_without_errors(report, tmp_path):
    """The page loads from its folder with no server: no script error, no missing image (the
    page records both in an attribute), no console error, and its screenshot is not blank.
    scripts/test.sh installs Chromium and sets RADIOSITY_REQUIRE_BROWSER=1, so there a missing
    browser fails the test instead of skipping it."""
    if _chromium() is None:
        if os.environ.get("RADIOSITY_REQUIRE_BROWSER") == "1":
            pytest.fail("Chromium is required (RADIOSITY_REQUIRE_BROWSER=1) but not installed")
        pytest.skip("Chromium is not installed (scripts/test.sh installs it)")
    out, _ = report
    url = (out / "report.html").resolve().as_uri()
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
             "--virtual-time-budget=3000"]
    env = dict(os.environ, DBUS_SESSION_BUS_ADDRESS="disabled:")
    dom = subprocess.run([_chromium(), *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120,
                         env=env)
    assert dom.returncode == 0, dom.stderr[-2000:]
    html_tag = re.search(r"<html[^>]*>", dom.stdout).group(0)
    assert 'data-report-ready="1"' in html_tag
    assert "data-report-errors" not in html_tag, html_tag
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln and ("Uncaught" in ln or "rror" in ln)]
    assert not console, console
    assert "<table id=\"metrics\">" in dom.stdout and "approx-dm-quality" in dom.stdout
    shot = tmp_path / "shot.png"
    r = subprocess.run([_chromium(), *flags, "--window-size=1200,1600", f"--screenshot={shot}", url],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    import imageio.v3 as iio

    img = iio.imread(shot)[..., :3].astype(float)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    assert img.std() > 20  # text, tables and images, not a blank page
    assert len(np.unique(img.reshape(-1, 3)[::7], axis=0)) > 500


# ----------------------------------------------------------------------------
# diff
# ----------------------------------------------------------------------------


def test_diff_of_two_images(tmp_path, capsys):
    r = np.full((32, 48, 3), 0.5, np.float32)
    write_exr(tmp_path / "r.exr", r)
    write_exr(tmp_path / "t.exr", r + 0.1)
    assert main(["diff", str(tmp_path / "r.exr"), str(tmp_path / "t.exr"), "--metric", "rmse", "--metric",
                 "relmse", "--json", "--heatmap", str(tmp_path / "h.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rmse"] == pytest.approx(0.1, rel=1e-5)
    assert out["relmse"] == pytest.approx(0.01 / 0.26, rel=1e-4)
    assert (tmp_path / "h.png").stat().st_size > 0
    write_exr(tmp_path / "small.exr", r[:16])
    with pytest.raises(SystemExit, match="48x32 but .* is 48x16"):
        main(["diff", str(tmp_path / "r.exr"), str(tmp_path / "small.exr")])
    assert main(["diff", str(tmp_path / "r.exr"), str(tmp_path / "missing.exr")]) == 2
    assert "missing.exr: no such image" in capsys.readouterr().err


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
