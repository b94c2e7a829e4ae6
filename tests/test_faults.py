"""Interrupted runs: ``solve`` and ``reference`` stopped by SIGINT or SIGTERM at random moments (start-up,
meshing, solving, rendering, writing) leave every output complete or absent, exit with status 130 (or 0
when the run had finished) and print no traceback. The moments come from a seeded generator: the same
moments every run. The default run interrupts 4 of each; the ``slow`` run 16 of each."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from radiosity.io.files import read_exr_file

SOLVE = ["solve", "triangle-occluder", "--bf-eps", "1e-3", "--spp", "1"]
REFERENCE = ["reference", "triangle-occluder", "--spp", "512", "--passes", "32", "--resolution", "128x96"]


def _run_and_interrupt(argv, delay, sig, cwd):
    p = subprocess.Popen([sys.executable, "-m", "radiosity", *argv], cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    p.send_signal(sig)
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError(f"{argv} did not stop within 120 s of {sig.name}") from None
    return p.returncode, err


def _check_solve_folder(out):
    if not out.exists():
        return "absent"
    names = sorted(x.name for x in out.iterdir())
    assert names == [".radiosity-run.json", "image.exr", "image.png", "mesh.ply", "stats.json"], names
    stats = json.loads((out / "stats.json").read_text())
    img, header = read_exr_file(out / "image.exr")
    assert header["scene_hash"] == stats["scene_hash"] and np.isfinite(img).all()
    return "complete"


def _check_reference(path):
    from radiosity.references.render import load_reference
    from radiosity.scene.format import load_scene

    files = [path, path.with_suffix(".json")]
    if not any(f.exists() for f in files):
        return "absent"
    load_reference(load_scene("triangle-occluder"), path)  # every check of the store: header, sidecar, pixels
    return "complete"


def _leftovers(folder, keep):
    """Files beside the outputs that are not outputs: temporary files must not survive (a reference's
    resume checkpoint, itself written atomically, may)."""
    return [x.name for x in folder.iterdir() if x.name not in keep and not x.name.endswith(".partial.npz")]


def _interruptions(n, seed, longest):
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(0.2, longest)), [signal.SIGINT, signal.SIGTERM][int(rng.integers(2))])
            for _ in range(n)]


def _solve_faults(tmp_path, n, seed):
    """``n`` solves, each stopped at a seeded moment within the time a whole solve takes on this
    machine (measured first), so that the moments fall in the run however fast the machine is."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "radiosity", *SOLVE, "--out", str(tmp_path / "timed")], cwd=tmp_path,
                   check=True, capture_output=True)
    whole = time.perf_counter() - t0
    outcomes = []
    for k, (delay, sig) in enumerate(_interruptions(n, seed, 8.0)):
        delay = delay / 8.0 * 0.95 * whole  # the same seeded fractions of the run
        out = tmp_path / f"run{k}"
        if k % 2:  # an older run in the folder: it must stay whole or be replaced whole
            subprocess.run([sys.executable, "-m", "radiosity", *SOLVE, "--out", str(out)], cwd=tmp_path, check=True,
                           capture_output=True)
            before = (out / "stats.json").read_text()
        code, err = _run_and_interrupt(SOLVE + ["--out", str(out)], delay, sig, tmp_path)
        assert code in (0, 130), (code, err)
        assert "Traceback" not in err, err
        state = _check_solve_folder(out)
        if k % 2:
            assert state == "complete"
            if code == 130:
                assert (out / "stats.json").read_text() == before
        outcomes.append((round(delay, 2), sig.name, code, state))
    assert _leftovers(tmp_path, {f"run{k}" for k in range(n)} | {"timed"}) == []
    return outcomes


def _reference_faults(tmp_path, n, seed):
    outcomes = []
    for k, (delay, sig) in enumerate(_interruptions(n, seed, 4.0)):
        path = tmp_path / f"ref{k}.exr"
        code, err = _run_and_interrupt(REFERENCE + ["--out", str(path)], delay, sig, tmp_path)
        assert code in (0, 130), (code, err)
        assert "Traceback" not in err, err
        outcomes.append((round(delay, 2), sig.name, code, _check_reference(path)))
    keep = {f"ref{k}{ext}" for k in range(n) for ext in (".exr", ".json", ".png")}
    assert _leftovers(tmp_path, keep) == []
    return outcomes


def test_interrupted_solves_leave_complete_or_absent_folders(tmp_path):
    outcomes = _solve_faults(tmp_path, 4, seed=1)
    assert any(code == 130 for _, _, code, _ in outcomes), outcomes


def test_interrupted_references_leave_complete_or_absent_files(tmp_path):
    outcomes = _reference_faults(tmp_path, 4, seed=2)
    assert any(code == 130 for _, _, code, _ in outcomes), outcomes


@pytest.mark.slow
def test_interrupted_solves_and_references_many(tmp_path):
    (tmp_path / "s").mkdir()
    (tmp_path / "r").mkdir()
    a = _solve_faults(tmp_path / "s", 16, seed=3)
    b = _reference_faults(tmp_path / "r", 16, seed=4)
    assert sum(code == 130 for _, _, code, _ in a + b) >= 8, a + b
