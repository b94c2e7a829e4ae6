"""Statistics records (radiosity.io.runstats): JSON out, and the run's peak memory."""

import json
import sys

import numpy as np
import pytest

from radiosity.io.files import jsonable, write_json
from radiosity.io.runstats import MemoryMeter, MeshStats, RoundStats


def test_records_write_plain_json():
    """Nested records, numpy values and a mesher's own details come out as JSON types; the
    details sit beside the common entries."""
    ms = MeshStats(mesher="m", options={"a": np.float64(0.5)}, roots=np.int64(3), time_s=0.1,
                   quality={"elements": 3},
                   details={"segments": {"D0": np.int64(2)}, "rounds": [RoundStats(1, 2, 3, 1e-7)]})
    out = ms.to_json()
    assert json.loads(json.dumps(out)) == out
    assert out["segments"] == {"D0": 2} and "details" not in out and out["roots"] == 3
    assert out["rounds"][0] == {"elements": 1, "links": 2, "iterations": 3, "residual": 1e-7,
                                "links_refined_after": None, "leaf_gather": False}
    assert jsonable(np.arange(3)) == [0, 1, 2]


def test_written_json_is_strict_nan_and_infinities_are_null(tmp_path):
    """``write_json`` (every JSON file the project writes) gives strict JSON: NaN and infinities,
    Python's or numpy's, inside records or arrays, are ``null``; a parser that refuses the
    non-standard ``NaN`` token reads the file."""
    ms = MeshStats(mesher="m", options={"x": float("nan")}, roots=1, time_s=np.float32("inf"),
                   details={"v": np.array([1.0, np.nan, -np.inf])})
    f = tmp_path / "s.json"
    write_json(f, {"stats": ms, "t": (np.float64(2.5), np.bool_(True))})

    def refuse(token):
        raise ValueError(f"non-standard token {token}")

    out = json.loads(f.read_text(), parse_constant=refuse)
    assert out["stats"]["options"] == {"x": None} and out["stats"]["time_s"] is None
    assert out["stats"]["v"] == [1.0, None, None]
    assert out["t"] == [2.5, True]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the peak is reset through /proc (Linux)")
def _give_back():
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:  # not glibc
        pass


def test_memory_meter_measures_the_run_not_the_process():
    """A first run touches 300 MB, a second run 100 MB: each meter reports its own run's peak
    (the kernel's high-water mark is reset when a meter starts), within 30 MB."""
    first = MemoryMeter()
    a = np.ones(300 * 2**20 // 8)
    big = first.stats()
    del a
    _give_back()  # the first run's pages back to the system (another test may have set malloc's thresholds)
    second = MemoryMeter()
    b = np.ones(100 * 2**20 // 8)
    small = second.stats()
    del b
    assert big.run_increase_mb == pytest.approx(300, abs=30)
    assert small.run_increase_mb == pytest.approx(100, abs=30)
