"""A whole comparison (two variants, a failing one, a short path-tracing curve): the report files,
numbers and how a browser shows them."""

import json
import os
import re
from html.parser import HTMLParser

import pytest

from radiosity.comparisons.harness import compare
from radiosity.scene.format import load_scene


def _rec(name, relmse, ssim, speedup, measured, slivers=0):
    return {"name": name, "status": "ok", "mesh": {"slivers": {"min_angle_lt_10": {"count": slivers}}},
            "metrics": {"image": {"relmse": relmse, "ssim": ssim}},
            "equal_time": {"penumbra_relmse": {"speedup": speedup, "speedup_lower_bound": speedup / 2,
                                               "measured": measured, "extrapolated": not measured}}}


def test_best_is_marked_by_each_metrics_direction_and_only_among_comparable_values():
    """Lower is better for errors, higher for SSIM; a count (slivers) is never marked; the race
    column is marked only when every speed-up was measured; equal printed values are a tie."""
    from radiosity.comparisons.report import column_marks

    recs = [_rec("a", 0.1, 0.9, 50.0, False, slivers=0), _rec("b", 0.2, 0.95, 5.0, True, slivers=9),
            {"name": "c", "status": "failed"}]
    assert column_marks(recs, "image_relmse") == {"a": "best"}
    assert column_marks(recs, "image_ssim") == {"b": "best"}
    assert column_marks(recs, "slivers_lt_10") == {}
    assert column_marks(recs, "speedup_pt") == {}  # a's is a bound: the measured 5.0 is not the best
    both = [_rec("a", 0.1, 0.9, 50.0, True), _rec("b", 0.2, 0.95, 5.0, True)]
    assert column_marks(both, "speedup_pt") == {"a": "best"}
    tied = [_rec("a", 0.0153, 0.9, 1.0, True), _rec("b", 0.01531, 0.9, 1.0, True)]
    assert column_marks(tied, "image_relmse") == {"a": "tie", "b": "tie"}


def test_numbers_of_a_column_share_one_format():
    """One format per column: 2.09e-04 beside 9.17e-05, never 0.000209 beside 9.17e-05."""
    from radiosity.comparisons.registry import METRICS, fmt_value

    m = METRICS["penumbra_relmse_unbiased"]
    texts = [fmt_value(v, m.fmt) for v in (0.000209, 9.17e-05, 1.0, 123.0)]
    assert texts == ["2.09e-04", "9.17e-05", "1.00e+00", "1.23e+02"]
    assert fmt_value(-0.0001, "f2") == "0.00"  # rounded to zero from below: no minus sign
    assert [fmt_value(v, METRICS["elements"].fmt) for v in (1060, 863)] == ["1,060", "863"]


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


def _browser_or_skip():
    """Playwright and a system Chromium, or a skip; scripts/test.sh installs both and sets
    RADIOSITY_REQUIRE_BROWSER=1, so there a missing browser fails the test instead."""
    from radiosity.comparisons.browser import find_chromium

    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing = "the playwright package"
    else:
        missing = None if find_chromium() else "Chromium"
    if missing:
        if os.environ.get("RADIOSITY_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{missing} is required (RADIOSITY_REQUIRE_BROWSER=1) but not installed")
        pytest.skip(f"{missing} is not installed (scripts/test.sh installs it)")


def test_report_reads_at_a_glance_in_headless_chromium(report, tmp_path):
    """In a real headless Chromium, from the page's folder with no server: the verdict and the key
    table lie within the first 1280 x 800 screen; at 800 px the page itself does not scroll sideways;
    every image loads; the inspector's A/B flip alternates from the keyboard and a variant image
    toggles with Tab and Enter; no console error; the first screen is not blank."""
    _browser_or_skip()
    from radiosity.comparisons.browser import inspect_page

    out, _ = report
    shot = tmp_path / "first.png"
    got = inspect_page(out / "report.html", screenshot=shot)
    assert not got["errors"], got["errors"]
    assert not got["broken_images"], got["broken_images"]
    assert got["images"] >= 10
    assert got["first_screen"]["within"], got["first_screen"]
    assert got["width_800"] <= 800, got["width_800"]
    assert got["ab_flip"] == ["reference", "variant"]
    assert got["swap_toggle"] is True
    import imageio.v3 as iio

    img = iio.imread(shot)[..., :3].astype(float)
    assert img.shape[:2] == (800, 1280)
    assert img.std() > 20  # text and tables, not a blank page


class _Balance(HTMLParser):
    """Every opened tag closed in order (void elements excepted), every id unique."""

    VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}

    def __init__(self):
        super().__init__()
        self.stack, self.problems, self.ids = [], [], set()

    def handle_starttag(self, tag, attrs):
        i = dict(attrs).get("id")
        if i is not None:
            if i in self.ids:
                self.problems.append(f"duplicate id {i!r}")
            self.ids.add(i)
        if tag not in self.VOID:
            self.stack.append((tag, self.getpos()))

    def handle_endtag(self, tag):
        if tag in self.VOID:
            return
        if not self.stack or self.stack[-1][0] != tag:
            self.problems.append(f"</{tag}> at {self.getpos()} closes {self.stack[-1] if self.stack else 'nothing'}")
            return
        self.stack.pop()


def _check_html(text):
    p = _Balance()
    p.feed(text)
    p.close()
    return p.problems + [f"<{t}> opened at {pos} never closed" for t, pos in p.stack]


def test_report_html_is_balanced(report):
    out, _ = report
    assert _check_html((out / "report.html").read_text()) == []
    # the checker itself catches an unclosed list (as the old page's Equal element count had)
    assert _check_html("<html><body><ul><li>x</li></body></html>")


def test_metric_names_round_trip_through_report_thresholds_and_sweep(report, tmp_path):
    """Every registry metric is a column of the report's full table (by its name), a limit the
    thresholds file accepts and evaluates, and, for the sweep's metrics, a column of the sweep table
    under the same name."""
    from radiosity.comparisons import registry, sweep, thresholds

    out, data = report
    html_text = (out / "report.html").read_text()
    shown = set(re.findall(r'data-metric="([a-z0-9_]+)"', html_text))
    assert set(registry.METRICS) <= shown, set(registry.METRICS) - shown
    assert shown <= set(registry.METRICS)
    rec = next(v for v in data["variants"] if v["name"] == "approx-dm-quality")
    lines = ['scene = "triangle-occluder"', 'variant = "approx-dm-quality"', "[limits]"]
    for name in registry.METRICS:
        lines.append(f"{name} = {{ max = 1e300, measured = 0 }}")
    f = tmp_path / "all.toml"
    f.write_text("\n".join(lines) + "\n")
    _, _, limits = thresholds.load_thresholds(f)
    assert [lim.metric for lim in limits] == list(registry.METRICS)
    results = {r["metric"]: r for r in thresholds.evaluate(rec, limits)}
    for name in ("penumbra_relmse_unbiased", "image_flip", "elements", "boundary_hd95_px", "time_total_s"):
        assert results[name]["passed"] and results[name]["value"] == registry.number(rec, name)
    row = sweep.variant_row(rec)
    assert set(registry.SWEEP_COLUMNS) <= set(sweep.COLUMNS) and set(registry.SWEEP_COLUMNS) <= set(row)
    for name in registry.SWEEP_COLUMNS:
        assert row[name] == registry.number(rec, name), name
