"""The command line: thin subcommands with clear errors."""

import json

import pytest

from radiosity.cli import main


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
    assert st["scene"] == "triangle-occluder" and st["elements"] > 0
    assert "elements" in capsys.readouterr().out


def test_solve_rejects_unknown_mesher_option(tmp_path):
    with pytest.raises(SystemExit, match="no option 'nonsense'"):
        main(["solve", "triangle-occluder", "--mesher", "seed-split", "--mesher-option", "nonsense=1",
              "--out", str(tmp_path)])
