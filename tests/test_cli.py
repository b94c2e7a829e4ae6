"""The command line: thin subcommands with clear errors."""

import json

import numpy as np
import pytest

from radiosity.cli import main
from radiosity.io.files import write_exr


def test_scenes_lists_builtins(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("cornell-box", "triangle-occluder", "triangle-occluder-rotated", "vega-room", "vega-room-no-blue"):
        assert name in out


def test_check_prints_a_summary(capsys):
    assert main(["check", "vega-room", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["polygons"] == 31 and info["emitters"] == ["lamp", "blue_light"]
    assert len(info["hash"]) == 16


def test_check_reports_errors_with_file_and_object(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[camera]\norigin=[0,0,0]\ntarget=[0,0,1]\nup=[0,1,0]\nfov=40\nresolution=[8,8]\n'
                   '[materials.m]\nreflectance=[0.5,0.5,0.5]\nradiance=[1,1,1]\n'
                   '[[polygon]]\nname="p"\nmaterial="m"\nvertices=[[0,0,0],[1,0,0],[1,1,0],[0,1,0.5]]\n')
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "polygon 'p'" in err and "non-planar" in err


def test_solve_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", "triangle-occluder", "--bf-eps", "1e-3", "--spp", "4", "--out", str(out)]) == 0
    for f in ("image.exr", "image.png", "mesh.ply", "stats.json"):
        assert (out / f).exists()
    st = json.loads((out / "stats.json").read_text())
    assert st["scene"] == "triangle-occluder" and st["solve"]["elements"] > 0
    assert st["solve"]["options"]["bf_eps"] == 1e-3
    assert "elements" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--mesher", "seed-split", "--mesher-option", "nonsense=1"], "option 'nonsense' is not an option"),
    (["--mesher", "seed-split", "--mesher-option", "hierarchy=sideways"], "must be one of 'flat', 'tree'"),
    (["--mesher", "seed-split", "--mesher-option", "seed=1.5"], "must be an integer"),
    (["--mesher", "exact-dm", "--mesher-option", "quality=maybe"], "must be true or false"),
    (["--mesher", "approx-dm-quality", "--mesher-option", "min_angle=60"], "in [0, 34]"),
    (["--mesher", "approx-dm", "--mesher-option", "merge"], "KEY=VALUE"),
])
def test_solve_rejects_bad_mesher_options_before_any_work(tmp_path, capsys, argv, message):
    """A mesher option is parsed and checked by the mesher's schema before the scene is even
    loaded: exit status 2 and a message naming the option and the problem, nothing written."""
    out = tmp_path / "o"
    assert main(["solve", "no-such-scene", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "radiosity: error:" in err
    assert not out.exists()


@pytest.mark.parametrize("flag, value, message", [
    ("--bf-eps", "nan", "must be a number > 0"),
    ("--bf-eps", "0", "must be a number > 0"),
    ("--rays-per-link", "0", "must be an integer in [1, 4096]"),
    ("--seed", "-1", "must be an integer in [0,"),
    ("--a-eps", "abc", "must be a number in (0, 1]"),
])
def test_solver_settings_are_checked_by_the_parser(capsys, flag, value, message):
    """Solver flags come from SolveOptions' schema: a bad value is a usage error (status 2)."""
    with pytest.raises(SystemExit) as e:
        main(["solve", "triangle-occluder", flag, value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and message in err


def test_solve_command_takes_exact_direct():
    from radiosity.cli import _solve_options, build_parser

    args = build_parser().parse_args(["solve", "triangle-occluder", "--mesher", "exact-dm", "--exact-direct"])
    assert args.exact_direct and args.mesher == "exact-dm" and _solve_options(args).exact_direct
    assert not _solve_options(build_parser().parse_args(["solve", "triangle-occluder"])).exact_direct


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
    assert main(["diff", str(tmp_path / "r.exr"), str(tmp_path / "small.exr")]) == 2
    assert "48x32 but" in capsys.readouterr().err
    assert main(["diff", str(tmp_path / "r.exr"), str(tmp_path / "missing.exr")]) == 2
    assert "missing.exr: no such image" in capsys.readouterr().err
