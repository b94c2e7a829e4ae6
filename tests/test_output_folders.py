"""The output rule of every command that writes a folder (``solve``, ``mesh``, ``compare``,
``sweep``): a run's folder carries a manifest of its files; a folder is replaced whole only when it
is empty or holds nothing but an earlier run's files; any other folder is refused (a named error,
nothing touched) unless ``--overwrite``, and even then nothing the manifest does not list is
removed. Interrupted runs leave the folder as it was."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from radiosity.cli import main
from radiosity.io.files import MANIFEST, OutputError, atomic_dir, foreign_entries


def _foreign(folder):
    """A folder of someone else's: a file and a folder with a file in it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "thesis.txt").write_text("my thesis")
    (folder / "data").mkdir()
    (folder / "data" / "a.csv").write_text("x")
    (folder / "image.png").write_text("mine, not a render")  # named like an output
    return {"thesis.txt": "my thesis", "data/a.csv": "x"}


def _argv(command, tiny, out):
    scene, ref = tiny
    if command == "solve":
        return ["solve", str(scene), "--mesher", "uniform", "--bf-eps", "1e-2", "--spp", "4", "--out", str(out)]
    if command == "mesh":
        return ["mesh", str(scene), "--mesher", "approx-dm", "--size", "64", "--out", str(out)]
    if command == "compare":
        return ["compare", str(scene), "--meshers", "uniform", "--reference", str(ref), "--pt-spp", "1,2",
                "--sweep", "", "--breakdown", "none", "--workers", "0", "--no-denoise", "--seed", "0",
                "--out", str(out)]
    spec = out.parent / "spec.toml"
    spec.write_text(f'scenes = ["{scene}"]\nvariants = ["uniform"]\nseeds = [0]\n[solver]\nbf_eps = 1e-2\n')
    (out.parent / "out" / "references").mkdir(parents=True, exist_ok=True)
    return ["sweep", str(spec), "--workers", "0", "--cache", str(out.parent / "cache"), "--out", str(out)]


def _sweep_reference(tiny, cwd):
    """The sweep finds a scene file's reference where ``radiosity reference FILE`` writes it."""
    import shutil

    scene, ref = tiny
    d = cwd / "out" / "references"
    d.mkdir(parents=True, exist_ok=True)
    for ext in (".exr", ".json"):
        shutil.copy(ref.with_suffix(ext), d / f"tiny{ext}")


def _run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr().err


COMMANDS = ["solve", "mesh", "compare", "sweep"]


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_of_foreign_files_is_refused_then_kept_under_overwrite(command, tiny, tmp_path, capsys,
                                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    _sweep_reference(tiny, tmp_path)
    out = tmp_path / "results"
    theirs = _foreign(out)
    argv = _argv(command, tiny, out)
    before = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    t = time.perf_counter()
    code, err = _run(argv, capsys)
    assert code == 2 and "did not write" in err and "--overwrite" in err and "thesis.txt" in err, err
    assert time.perf_counter() - t < 20  # refused before any work
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == before
    # --overwrite: the run's files beside the foreign ones, which are never removed
    code, err = _run(_argv(command, tiny, out) + ["--overwrite"], capsys)
    assert code == 0, err
    for rel, text in theirs.items():
        assert (out / rel).read_text() == text
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert listed and all((out / f).is_file() for f in listed)
    assert "thesis.txt" not in listed and "data/a.csv" not in listed
    assert foreign_entries(out) == ["data/", "thesis.txt"] or foreign_entries(out) == ["data/", "image.png",
                                                                                         "thesis.txt"]
    # and again: still refused without the flag, kept with it
    code, err = _run(_argv(command, tiny, out), capsys)
    assert code == 2 and "did not write" in err
    code, err = _run(_argv(command, tiny, out) + ["--overwrite"], capsys)
    assert code == 0, err
    for rel, text in theirs.items():
        assert (out / rel).read_text() == text
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".results.")]  # no temporary folder left


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_of_an_earlier_run_is_replaced_whole(command, tiny, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _sweep_reference(tiny, tmp_path)
    out = tmp_path / "run"
    assert _run(_argv(command, tiny, out), capsys)[0] == 0
    first = json.loads((out / MANIFEST).read_text())
    assert first["command"] == command and foreign_entries(out) == []
    assert _run(_argv(command, tiny, out), capsys)[0] == 0  # no flag needed: only the project's files
    assert foreign_entries(out) == []
    # an empty folder is written too
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _run(_argv(command, tiny, empty), capsys)[0] == 0


def test_a_stale_file_of_the_earlier_run_goes_but_foreign_ones_stay(tmp_path):
    """Under --overwrite, the earlier run's files that this run does not write are removed, and the
    folders they leave empty; the foreign files and folders stay."""
    out = tmp_path / "run"
    with atomic_dir(out) as tmp:
        (tmp / "a.txt").write_text("1")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "b.txt").write_text("1")
    (out / "mine.txt").write_text("keep")
    (out / "sub" / "mine.txt").write_text("keep")
    with pytest.raises(OutputError, match="did not write"):
        with atomic_dir(out):
            pass
    with atomic_dir(out, overwrite=True) as tmp:
        (tmp / "a.txt").write_text("2")
    assert (out / "a.txt").read_text() == "2"
    assert not (out / "sub" / "b.txt").exists()
    assert (out / "mine.txt").read_text() == "keep" and (out / "sub" / "mine.txt").read_text() == "keep"
    assert json.loads((out / MANIFEST).read_text())["files"] == ["a.txt"]
    # the stale folder of the earlier run, once empty, goes
    with atomic_dir(out, overwrite=True) as tmp:
        (tmp / "deep").mkdir()
        (tmp / "deep" / "c.txt").write_text("3")
    (out / "sub" / "mine.txt").unlink()
    with atomic_dir(out, overwrite=True) as tmp:
        (tmp / "a.txt").write_text("4")
    assert not (out / "deep").exists() and (out / "sub").is_dir()  # "sub" was never the run's alone


def test_a_failed_or_interrupted_run_changes_nothing(tmp_path):
    out = tmp_path / "run"
    theirs = _foreign(out)
    for overwrite in (False, True):
        with pytest.raises((RuntimeError, OutputError)):
            with atomic_dir(out, overwrite=overwrite) as tmp:
                (tmp / "image.png").write_text("new")
                raise RuntimeError("interrupted")
        for rel, text in theirs.items():
            assert (out / rel).read_text() == text
        assert (out / "image.png").read_text() == "mine, not a render"
        assert not (out / MANIFEST).exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_manifest_cannot_claim_files_outside_its_folder(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (tmp_path / "precious.txt").write_text("keep")
    (out / MANIFEST).write_text(json.dumps({"written_by": "radiosity", "files": ["../precious.txt", "/etc/passwd"]}))
    with atomic_dir(out, overwrite=True) as tmp:
        (tmp / "a.txt").write_text("1")
    assert (tmp_path / "precious.txt").read_text() == "keep"


def test_an_interrupted_solve_into_a_folder_of_foreign_files_keeps_them(tiny, tmp_path):
    """SIGINT at several moments of ``solve --overwrite`` into a folder of someone else's files."""
    scene, _ = tiny
    for k, delay in enumerate((0.5, 2.0, 4.0)):
        out = tmp_path / f"run{k}"
        theirs = _foreign(out)
        p = subprocess.Popen([sys.executable, "-m", "radiosity", "solve", str(scene), "--bf-eps", "1e-3", "--spp", "4",
                              "--overwrite", "--out", str(out)], cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert p.returncode in (0, 130) and "Traceback" not in err, err
        for rel, text in theirs.items():
            assert (out / rel).read_text() == text
        if p.returncode == 130:
            assert not (out / MANIFEST).exists() and (out / "image.png").read_text() == "mine, not a render"
        else:
            assert (out / MANIFEST).exists() and (out / "image.exr").exists()
    assert not [x for x in Path(tmp_path).iterdir() if x.name.startswith(".")]
