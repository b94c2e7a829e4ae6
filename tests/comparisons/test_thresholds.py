"""CI accuracy thresholds on the Vega room (comparisons/thresholds.toml), and the relations between
meshers that the report establishes."""

import pytest

from radiosity.comparisons.harness import prepare, run_variant
from radiosity.comparisons.thresholds import Limit, check, load_thresholds
from radiosity.comparisons.variants import VariantError, load_variants
from radiosity.meshers import build_mesh
from radiosity.scene.format import load_scene


class _Runs:
    """Variants of the default file solved and scored once per test module, on one scene."""

    def __init__(self):
        self.variants = {v.name: v for v in load_variants()[0]}
        self.ctx, self.done = {}, {}

    def __call__(self, scene_name, name, sweep=()):
        if scene_name not in self.ctx:
            self.ctx[scene_name] = prepare(load_scene(scene_name))
        key = (scene_name, name, tuple(sweep))
        if key not in self.done:
            self.done[key] = run_variant(self.ctx[scene_name], self.variants[name], sweep=sweep, breakdown="none")
        return self.done[key]


@pytest.fixture(scope="module")
def runs():
    return _Runs()


@pytest.fixture(scope="module")
def default_record(runs):
    scene_name, variant_name, limits = load_thresholds()
    return runs(scene_name, variant_name or load_variants()[1]), limits


def test_default_variant_holds_the_thresholds(default_record, runs):
    """Every limit of comparisons/thresholds.toml holds for the default variant on the Vega room
    (whole-image HDR-FLIP and noise-corrected relMSE, noise-corrected penumbra relMSE, the image
    mean's bias, boundary HD95, slivers, elements; calibrated over seeds 0-3)."""
    rec, limits = default_record
    assert rec["status"] == "ok", rec.get("traceback")
    assert runs.ctx["vega-room"].masks.method == "exact"  # the limits are those of the exact masks
    held = {lim.metric for lim in limits}
    assert {"image_flip", "image_relmse_unbiased", "penumbra_relmse_unbiased", "image_mean_bias",
            "boundary_hd95_px", "slivers_lt_10", "elements"} <= held
    failures = check(rec, limits)
    assert not failures, "accuracy thresholds broken:\n" + "\n".join(failures)


def test_a_broken_threshold_names_the_metric_the_value_and_the_limit():
    rec = {"name": "v", "metrics": {"image": {"flip": 0.2, "relmse": float("nan")}}, "mesh": {"elements": 10}}
    msgs = check(rec, [Limit("image_flip", None, 0.1, 0.09), Limit("image_relmse", None, 1.0, 0.5),
                       Limit("elements", 100, 200, 150)])
    assert msgs[0] == "v: image_flip = 0.2 is above its limit 0.1 (calibrated from 0.09)"
    assert "image_relmse has no value" in msgs[1]
    assert msgs[2] == "v: elements = 10 is below its limit 100 (calibrated from 150)"


def test_thresholds_file_is_strict(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text('scene = "vega-room"\n[limits]\nimage_flip = { max = 0.1 }\n')
    with pytest.raises(VariantError, match="limits.image_flip: must be a table with 'measured'"):
        load_thresholds(f)
    f.write_text('scene = "vega-room"\n[limits]\nflop = { max = 0.1, measured = 0.05 }\n')
    with pytest.raises(VariantError, match="limits.flop: unknown metric"):
        load_thresholds(f)
    f.write_text('scene = "vega-room"\n[limits]\nimage_flip = { max = 0.1, measured = 0.2 }\n')
    with pytest.raises(VariantError, match="breaks its own limit"):
        load_thresholds(f)
    f.write_text('scene = "vega-room"\n[limits]\nimage_flip = { max = "x", measured = 0.2 }\n')
    with pytest.raises(VariantError, match="'max' must be a number"):
        load_thresholds(f)
    with pytest.raises(VariantError, match="no such file"):
        load_thresholds(tmp_path / "missing.toml")


# ----------------------------------------------------------------------------
# Relations between variants that the report establishes, on the Vega room
# ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def vega_records(runs):
    from radiosity.comparisons.variants import Variant

    out = {n: runs("vega-room", n) for n in ("approx-dm", "approx-dm-quality", "exact-dm-plain")}
    # the report's approximate mesher: the union's contours only
    union = Variant("approx-dm-quality-union", "approx-dm-quality", {"hierarchy": "tree", "occluder_lines": "union"})
    out[union.name] = run_variant(runs.ctx["vega-room"], union, sweep=(), breakdown="none")
    return out


def _pen(rec):
    assert rec["status"] == "ok", rec.get("traceback")
    return rec["metrics"]["penumbra"]["relmse"]


def test_quality_triangulation_has_fewer_slivers_than_splitting():
    """The report's sliver problem on the Vega room: splitting along shadow lines leaves most
    elements under 10 degrees (measured 580 of 1072, median radius ratio 0.25); the quality
    triangulation of the same contours (the union's, as the report's) far fewer (measured 286 of
    976, median radius ratio 0.53: those left lie where unsimplified shadow contours meet at sharp
    angles, and Triangle's Steiner points are capped so that faces with no shadow stay coarse).
    With every occluder's lines (the default) the lines run close and nearly parallel, and the
    triangles between are long along them (tests/meshers/test_approx_dm.py)."""
    s = load_scene("vega-room")
    split = build_mesh(s, "seed-split").stats.quality
    quality = build_mesh(s, "approx-dm-quality", occluder_lines="union").stats.quality

    def frac(q):
        return q["slivers"]["min_angle_lt_10"]["count"] / q["elements"]

    assert frac(quality) <= 0.6 * frac(split), (frac(split), frac(quality))
    assert quality["median_radius_ratio"] >= 1.5 * split["median_radius_ratio"]


def test_quality_triangulation_renders_shadows_better_than_plain_delaunay(vega_records):
    """The approx-dm-quality variant (quality refinement, simplified contours) against approx-dm:
    a smaller penumbra relMSE (measured 5.43e-5 against 5.86e-5) and a much smaller whole-image
    one (8.3e-5 against 1.52e-4)."""
    quality, plain = vega_records["approx-dm-quality"], vega_records["approx-dm"]
    assert _pen(quality) < _pen(plain)
    assert quality["metrics"]["image"]["relmse"] < 0.8 * plain["metrics"]["image"]["relmse"]


def test_full_shadow_structure_gives_a_better_and_simpler_mesh(vega_records):
    """'Ironically, the full shadow structure gives a much better and simpler mesh than this':
    exact-dm without quality refinement has fewer initial elements than the report's approximate
    mesher (the union's contours, with quality refinement) and a smaller penumbra relMSE (both
    with the default quadratic display; measured: see docs/comparisons.md). Each occluder's own
    lines (approx-dm-quality's default) close that gap: its penumbra relMSE is the smaller one."""
    exact, union = vega_records["exact-dm-plain"], vega_records["approx-dm-quality-union"]
    assert _pen(exact) < _pen(union)
    assert exact["mesh"]["initial_elements"] < union["mesh"]["initial_elements"]
    assert _pen(vega_records["approx-dm-quality"]) < _pen(exact)


def test_the_default_dm_variant_beats_the_uniform_grid_at_equal_elements(runs):
    """The project's central relation, held in CI: the default variant's penumbra relMSE is below
    the uniform grid's at the same element count, the uniform curve over bf_eps (10 and 3 times
    coarser, 3 times finer) interpolated in log-log, with the same display and settings."""
    from radiosity.comparisons.harness import at_equal_elements

    _, variant_name, _ = load_thresholds()
    uniform = runs("vega-room", "uniform", sweep=(10.0, 3.0, 0.3))
    dm = runs("vega-room", variant_name or load_variants()[1])
    recs = [dict(uniform), dict(dm)]
    at_equal_elements(recs)
    vs = recs[1]["vs_uniform"]
    assert vs["inside"] and vs["ratio"] < 1.0, vs
