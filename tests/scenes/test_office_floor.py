"""The office-floor generator (radiosity.scenes.office_floor): a valid scene of about the asked size,
drawn from its seed, whose rooms are closed but for their doorways and whose furniture stands
clear of every wall."""

import numpy as np
import pytest

from radiosity.scene.format import parse_scene
from radiosity.scenes.office_floor import (
    CELL,
    DOOR,
    WALL,
    WORKSTATION_POLYGONS,
    count_polygons,
    doorways,
    office_floor,
    room_count,
    workstation,
)


def _boxes(data, pred):
    """Axis-aligned extents ``(lo, hi)`` of the boxes whose name ``pred`` accepts, ``(m, 3)`` each."""
    c = np.array([b["center"] for b in data["box"] if pred(b["name"])])
    s = np.array([b["size"] for b in data["box"] if pred(b["name"])])
    return c - s / 2, c + s / 2


def _is_wall(name):
    return ".cw" in name or ".pw" in name or name.endswith(".farwall")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_an_office_floor_is_a_valid_scene_of_about_the_asked_size(seed):
    """At 3,000 polygons the scene parses (no unknown key, no two surfaces overlapping facing the same
    way), has the polygons it says (within 20 % of those asked), at least one ceiling panel per
    room, and workstations of 54 polygons."""
    data = office_floor(3000, seed)
    scene = parse_scene(data, f"office-floor-{seed}.toml")
    n = len(scene.surfaces)
    assert n == count_polygons(data["polygon"], data["box"]) and f"{n} polygons" in data["description"]
    assert abs(n / 3000 - 1) < 0.2, n
    rooms = room_count(data)
    assert rooms >= 4 and len(scene.emitters) >= rooms
    assert count_polygons([], workstation("w", 0.0, 0.0, 1)) == WORKSTATION_POLYGONS == 54


def test_the_same_seed_gives_the_same_floor_and_another_seed_another():
    assert office_floor(2000, 5) == office_floor(2000, 5)
    assert office_floor(2000, 5)["box"] != office_floor(2000, 6)["box"]


@pytest.mark.parametrize("seed", [0, 3])
def test_every_room_opens_on_its_corridor_through_one_doorway(seed):
    """Each corridor-side wall line runs the plate's whole width but for 1 m doorways, one per room
    on it: light reaches a corridor only through them."""
    data = office_floor(4000, seed)
    X = max(p[0] for p in data["polygon"][0]["vertices"])  # the floor's extent along x
    gaps = doorways(data)
    assert sum(len(g) for g in gaps.values()) == room_count(data)
    for z, g in gaps.items():
        lo, hi = _boxes(data, lambda name, z=z: ".cw" in name)
        on = np.isclose(0.5 * (lo[:, 2] + hi[:, 2]), z)
        covered = float((hi[on, 0] - lo[on, 0]).sum())
        assert covered + DOOR * len(g) == pytest.approx(X, abs=1e-6)
        assert all(b - a == pytest.approx(DOOR) for a, b in g)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_furniture_stands_clear_of_every_wall_and_inside_the_plate(seed):
    """No furniture box meets a wall box (their axis-aligned extents are disjoint, with the walls'
    thickness), every piece lies inside the plate, and no two workstations' footprints meet."""
    data = office_floor(4000, seed)
    X = max(p[0] for p in data["polygon"][0]["vertices"])
    Z = max(p[2] for p in data["polygon"][0]["vertices"])
    wl, wh = _boxes(data, _is_wall)
    fl, fh = _boxes(data, lambda name: not _is_wall(name))
    assert len(wl) and len(fl)
    meet = np.all((fl[:, None, [0, 2]] < wh[None, :, [0, 2]]) & (fh[:, None, [0, 2]] > wl[None, :, [0, 2]]), axis=2)
    assert not meet.any(), int(meet.sum())
    assert fl[:, [0, 2]].min() > WALL / 2 and fh[:, 0].max() < X - WALL / 2 and fh[:, 2].max() < Z - WALL / 2
    ws = {}
    for b in data["box"]:
        if ".ws" in b["name"]:
            c, s = np.array(b["center"]), np.array(b["size"])
            lo, hi = ws.get(b["name"].rsplit(".", 1)[0], (c - s / 2, c + s / 2))
            ws[b["name"].rsplit(".", 1)[0]] = (np.minimum(lo, c - s / 2), np.maximum(hi, c + s / 2))
    lo, hi = (np.array([v[k][[0, 2]] for v in ws.values()]) for k in (0, 1))
    assert len(lo) >= 20
    assert np.all(hi - lo < CELL)  # a workstation fits its cell
    meet = np.all((lo[:, None] < hi[None]) & (hi[:, None] > lo[None]), axis=2)
    assert meet.sum() == len(lo), "two workstations overlap"  # each meets only itself
