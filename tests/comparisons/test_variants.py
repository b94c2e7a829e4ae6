"""Variants files: strict, checked by the option schema, errors naming file, variant and problem."""


import pytest

from radiosity.cli import main
from radiosity.comparisons.variants import VariantError, load_variants, parse_variants


def test_default_variants_cover_the_meshers_of_the_report():
    variants, default = load_variants()
    meshers = {v.mesher for v in variants}
    assert {"uniform", "seed-split", "seed-split-umbra", "approx-dm", "approx-dm-quality", "exact-dm"} <= meshers
    # the report's split meshers as it ran them: every piece a root
    hier = {(v.mesher, v.options.get("hierarchy")) for v in variants}
    assert ("seed-split", "flat") in hier and ("seed-split-umbra", "flat") in hier
    # exact-dm with and without quality refinement: the mesh's part against the triangulation's
    assert {v.options.get("quality", True) for v in variants if v.mesher == "exact-dm"} == {True, False}
    assert default in {v.name for v in variants}


@pytest.mark.parametrize("doc, message", [
    ({"variant": [{"name": "a", "mesher": "uniform", "colour": 1}]}, "variant 'a': unknown key"),
    ({"variant": [{"name": "a", "mesher": "nope"}]}, "variant 'a': unknown mesher 'nope'"),
    ({"variant": [{"name": "a", "mesher": "seed-split", "options": {"grid": 2}}]}, "has no option 'grid'"),
    ({"variant": [{"name": "a", "mesher": "approx-dm-quality", "options": {"min_angle": "big"}}]},
     "option 'min_angle' must be a number in \\[0, 34\\], got 'big'"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"bf": 1}}]}, "unknown solver setting 'bf'"),
    ({"variant": [{"name": "a", "mesher": "uniform"}, {"name": "a", "mesher": "uniform"}]}, "name used twice"),
    ({"variant": [{"mesher": "uniform"}]}, "variant 1: needs a string 'name'"),
    ({"variant": [{"name": "a/b", "mesher": "uniform"}]}, "folder name"),
    ({"default": "b", "variant": [{"name": "a", "mesher": "uniform"}]}, "default: names no variant"),
    ({"variants": []}, "unknown key"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"seed": 3}}]}, "'seed' is the comparison's own"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"bf_eps": "big"}}]},
     "solver setting 'bf_eps' must be a number > 0, got 'big'"),
    ({"variant": [{"name": "a", "mesher": "uniform", "solver": {"bf_eps": -1}}]},
     "solver setting 'bf_eps' must be a number > 0, got -1"),
    ({"variant": [{"name": "a", "mesher": "exact-dm", "options": {"quality": "maybe"}}]},
     "option 'quality' must be true or false"),
    ({"variant": [{"name": "a", "mesher": "uniform", "sweep": [2.0, -1.0]}]}, "'sweep' must be a list of positive"),
])
def test_bad_variants_files_name_the_file_the_variant_and_the_problem(doc, message):
    with pytest.raises(VariantError, match=message) as e:
        parse_variants(doc, "my-variants.toml")
    assert str(e.value).startswith("my-variants.toml: ")


def test_variants_named_twice_or_bad_number_lists_are_errors(capsys):
    from radiosity.comparisons.variants import select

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
