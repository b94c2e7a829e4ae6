"""A whole comparison (two variants, a failing one, a short path-tracing curve): the report files,
numbers and how a browser shows them."""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from radiosity.comparisons.harness import compare
from radiosity.scene import load_scene


def test_best_value_per_column_follows_each_metrics_direction():
    """Lower is better for errors, higher for SSIM; extrapolated or missing values never win."""
    from radiosity.comparisons.report import best_per_column

    def rec(name, relmse, ssim, speedup, extrapolated):
        return {"name": name, "status": "ok", "metrics": {"image": {"relmse": relmse, "ssim": ssim}},
                "equal_time": {"penumbra_relmse": {"speedup": speedup, "extrapolated": extrapolated}}}

    best = best_per_column([rec("a", 0.1, 0.9, 50.0, True), rec("b", 0.2, 0.95, 5.0, False),
                            {"name": "c", "status": "failed"}])
    assert best["relmse"] == 0.1 and best["ssim"] == 0.95 and best["pt_speedup"] == 5.0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from radiosity.comparisons.variants import Variant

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
        assert v["memory"]["run_increase_mb"] >= 0 and v["memory"]["run_peak_rss_mb"] >= v["memory"]["run_increase_mb"]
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
