"""``radiosity sweep``: the spec's cross product, one Parquet table, a cache that makes a rerun
compute nothing, and the summary over seeds."""

import json

import pyarrow.parquet as pq
import pytest

from radiosity.cli import main
from radiosity.comparisons.sweep import SweepError, load_spec, run_sweep, summarise

SPEC = """
name = "tiny"
scenes = ["triangle-occluder"]
variants = ["uniform"]
seeds = [0, 1]
[solver]
bf_eps = [3e-2, 1e-2]
"""


def test_spec_errors_name_the_file_and_the_key(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('colour = "blue"\n' + SPEC)
    with pytest.raises(SweepError, match=r"s\.toml: unknown key\(s\) colour"):
        load_spec(p)
    p.write_text(SPEC.replace("bf_eps", "bf_epsilon"))
    with pytest.raises(SweepError, match="unknown setting 'bf_epsilon'"):
        load_spec(p)
    p.write_text(SPEC.replace("seeds = [0, 1]", "seeds = [0, 0]"))
    with pytest.raises(SweepError, match="'seeds' lists a value twice"):
        load_spec(p)
    p.write_text(SPEC.replace('variants = ["uniform"]', 'variants = ["nonesuch"]'))
    with pytest.raises(SweepError, match="nonesuch"):
        load_spec(p)


def test_spec_crosses_variants_with_solver_settings(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    spec = load_spec(p)
    assert [v.name for v in spec.variants] == ["uniform[bf_eps=0.03]", "uniform[bf_eps=0.01]"]
    assert [v.solver["bf_eps"] for v in spec.variants] == [3e-2, 1e-2]
    assert spec.seeds == [0, 1]


def test_a_rerun_with_nothing_changed_computes_nothing(tmp_path, capsys, monkeypatch, tiny):
    """First run: 2 settings x 2 seeds = 4 tasks computed; the table has one row each. The
    rerun computes nothing, says so, and writes the same numbers. A new seed computes only its
    own tasks (on the small room of the command tests, its reference where ``radiosity reference
    FILE`` writes it)."""
    import shutil

    scene, ref = tiny
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out" / "references").mkdir(parents=True)
    for ext in (".exr", ".json"):
        shutil.copy(ref.with_suffix(ext), tmp_path / "out" / "references" / f"tiny{ext}")
    p = tmp_path / "s.toml"
    p.write_text(SPEC.replace('"triangle-occluder"', f'"{scene}"'))
    cache, out = tmp_path / "cache", tmp_path / "sweep"
    assert main(["sweep", str(p), "--workers", "0", "--cache", str(cache), "--out", str(out)]) == 0
    first = pq.read_table(out / "results.parquet").to_pylist()
    assert len(first) == 4 and all(r["status"] == "ok" and not r["cached"] for r in first)
    assert {(r["variant"], r["seed"]) for r in first} == {(f"uniform[bf_eps={e}]", s) for e in ("0.03", "0.01")
                                                          for s in (0, 1)}
    capsys.readouterr()
    assert main(["sweep", str(p), "--workers", "0", "--cache", str(cache), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "4 tasks, 4 in the cache" in said and "0 to compute" in said and "0 task(s) computed" in said
    second = pq.read_table(out / "results.parquet").to_pylist()
    assert all(r["cached"] for r in second)
    strip = [{k: v for k, v in r.items() if k != "cached"} for r in first]
    assert strip == [{k: v for k, v in r.items() if k != "cached"} for r in second]
    # a finer bf_eps refines at least as much, whatever the seed
    coarse = [r for r in first if r["variant"].endswith("0.03]")]
    fine = [r for r in first if r["variant"].endswith("0.01]")]
    assert min(r["elements"] for r in fine) >= max(r["elements"] for r in coarse)
    p.write_text(SPEC.replace('"triangle-occluder"', f'"{scene}"').replace("seeds = [0, 1]", "seeds = [0, 1, 2]"))
    spec = load_spec(p)
    res = run_sweep(spec, out, cache_dir=cache, log=lambda *a: None)
    assert res["computed"] == 2 and res["cached"] == 4
    summary = json.loads((out / "summary.json").read_text())
    g = {x["variant"]: x for x in summary["groups"]}
    assert g["uniform[bf_eps=0.01]"]["seeds"] == 3
    pen = g["uniform[bf_eps=0.01]"]["penumbra_relmse"]
    assert pen["min"] <= pen["mean"] <= pen["max"] and pen["sd"] >= 0
    assert (out / "summary.md").read_text().count("uniform\\[bf") >= 2  # Markdown-escaped brackets
    assert (out / "summary.html").read_text().count("uniform[bf_eps=") >= 2
    assert (out / "plots" / "tiny.png").stat().st_size > 1000


def test_summary_statistics_over_seeds():
    rows = [{"scene": "s", "variant": "v", "mesher": "m", "spp": None, "status": "ok", "error": None,
             "penumbra_relmse": x, "image_relmse": 2 * x, "image_flip": None, "boundary_hd95_px": None,
             "elements": 10.0, "time_total_s": 1.0}
            for x in (1.0, 2.0, 3.0)]
    rows.append(dict(rows[0], status="failed", error="boom", penumbra_relmse=None))
    (g,) = summarise(rows)
    assert g["seeds"] == 3 and g["failed"] == 1 and g["errors"] == ["boom"]
    assert g["penumbra_relmse"] == {"mean": 2.0, "sd": 1.0, "min": 1.0, "max": 3.0}
    assert "image_flip" not in g


@pytest.mark.parametrize("lib", ["manifold3d", "numba", "trimesh", "mitsuba"])
def test_the_cache_key_and_the_reports_versions_follow_one_list_of_libraries(monkeypatch, lib):
    """A new version of any library that shapes results (manifold3d's polygon algebra, numba's
    kernels, trimesh's meshes, Mitsuba's rays) gives another cache key, so a cached result is never
    reused across it; and the report lists the same libraries."""
    from radiosity.comparisons import harness, sweep
    from radiosity.runtime import backend

    monkeypatch.setattr(sweep, "_code", {})
    before = sweep.code_version()
    real = backend.library_versions()
    monkeypatch.setattr(backend, "library_versions", lambda: {**real, lib: "0.0.0-other"})
    monkeypatch.setattr(sweep, "_code", {})
    assert sweep.code_version() != before
    assert set(backend.RESULT_LIBRARIES) <= set(harness.versions())
    assert harness.versions()[lib] == "0.0.0-other"
