"""Files at the edges (radiosity.io.files): package data found wherever installed, atomic writes, EXR round trips."""

import numpy as np
import pytest

from radiosity.io.files import MissingLayerError, atomic_path, package_path, read_exr, write_exr


def test_package_data_is_found_through_the_package():
    assert (package_path("radiosity.scenes") / "cornell-box.toml").is_file()
    assert (package_path("radiosity.comparisons", "variants.toml")).is_file()
    assert (package_path("radiosity.references", "store") / "vega-room.exr").is_file()


def test_an_interrupted_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            open(tmp, "w").write("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_exr_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(1)
    img = rng.random((7, 5, 3)).astype(np.float32) * 100
    var = rng.random((7, 5, 3)).astype(np.float32)
    write_exr(tmp_path / "a.exr", img, variance=var, header={"scene": "x"})
    assert np.array_equal(read_exr(tmp_path / "a.exr"), img)
    assert np.allclose(read_exr(tmp_path / "a.exr", "variance.RGB"), var, rtol=1e-3)  # half precision
    with pytest.raises(MissingLayerError, match="no layer 'depth'"):
        read_exr(tmp_path / "a.exr", "depth")
