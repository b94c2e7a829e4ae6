"""A floor of an office building drawn from a seed: rooms along corridors, furniture and many lights.

:func:`office_floor` lays out a rectangular floor plate ``X x 3 m x Z`` (y up, millimetres) as
bands along ``x``: each band is a row of rooms, a 2 m corridor and another row of rooms. The
rooms' widths (3.6 to 9.6 m) and the rows' depths (4.8 to 7.2 m) are drawn from the seed. Walls
are 100 mm boxes from floor to ceiling (their vertical faces only): one between neighbouring
rooms, one along each side of a corridor with a 1 m doorway into every room, and the plate's own
four walls, floor and ceiling. Each room is lit by ceiling panels (1.2 m x 0.6 m, 10 mm under
the ceiling) on a grid of about 2.4 m, and furnished with workstations on a grid of cells of
1.6 m x 2.4 m, each cell taken with a probability drawn per room: a desk (a 1 m x 0.6 m top on
four legs), a monitor and a chair (seat, back, four legs), 54 polygons, facing the room's front or
back. Light reaches a corridor only through the doorways.

The plate's side is chosen so that the scene has about ``polygons`` polygons (rooms and bands
come whole: within about 20 % at 1,500 polygons and 5 % from 10,000 up; the description gives
the count). The result is scene data for
:func:`radiosity.scene.format.parse_scene`.
"""

from __future__ import annotations

import numpy as np

from radiosity.scenes.rooms import walls

HEIGHT = 3000.0
WALL = 100.0  #: wall thickness
CORRIDOR = 2000.0
DOOR = 1000.0
ROOM_WIDTH = (3600.0, 9600.0)
ROW_DEPTH = (4800.0, 7200.0)
CELL = (1600.0, 2400.0)  #: a workstation's cell, along x and z
LIGHT_PITCH = 2400.0
#: polygons of one workstation (desk top 6, its legs 4 x 4, monitor 5, seat 6, back 5, chair legs 4 x 4)
WORKSTATION_POLYGONS = 54
MATERIALS = {
    "wall": {"reflectance": [0.75, 0.74, 0.7]},
    "floor": {"reflectance": [0.35, 0.33, 0.3]},
    "wood": {"reflectance": [0.55, 0.4, 0.25]},
    "fabric": {"reflectance": [0.15, 0.2, 0.45]},
    "screen": {"reflectance": [0.05, 0.05, 0.05]},
    "panel": {"reflectance": [0.8, 0.8, 0.8], "radiance": [6.0, 5.8, 5.4]},
}
SIDES = ["left", "right", "front", "back"]


def workstation(name, cx, cz, facing):
    """The boxes of one workstation centred at ``(cx, cz)``, its chair on the ``-z`` side of the desk
    (``facing = 1``) or on the ``+z`` side (``facing = -1``)."""
    f = float(facing)
    out = [dict(name=f"{name}.desk", material="wood", center=[cx, 735.0, cz], size=[1000.0, 30.0, 600.0])]
    for n, (dx, dz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        out.append(dict(name=f"{name}.leg{n}", material="wood", center=[cx + dx * 470, 360.0, cz + dz * 270],
                        size=[40.0, 720.0, 40.0], faces=SIDES))
    out.append(dict(name=f"{name}.monitor", material="screen", center=[cx, 950.0, cz + f * 150],
                    size=[500.0, 400.0, 40.0], faces=["top"] + SIDES))
    sz = cz - f * 550
    out.append(dict(name=f"{name}.seat", material="fabric", center=[cx, 450.0, sz], size=[450.0, 40.0, 450.0]))
    out.append(dict(name=f"{name}.back", material="fabric", center=[cx, 695.0, sz - f * 210],
                    size=[450.0, 450.0, 30.0], faces=["top"] + SIDES))
    for n, (dx, dz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        out.append(dict(name=f"{name}.chairleg{n}", material="fabric", center=[cx + dx * 200, 215.0, sz + dz * 200],
                        size=[30.0, 430.0, 30.0], faces=SIDES))
    return out


def _widths(rng, X):
    """Room widths along ``x`` filling ``X`` (each in :data:`ROOM_WIDTH`)."""
    out, left = [], X
    while left > ROOM_WIDTH[1]:
        w = float(rng.uniform(*ROOM_WIDTH))
        if left - w < ROOM_WIDTH[0]:
            w = left - ROOM_WIDTH[0]
        out.append(w)
        left -= w
    out.append(left)
    return out


def _x_wall(name, x0, x1, z):
    """A wall along ``x`` from ``x0`` to ``x1`` centred on ``z`` (its faces along x and its ends)."""
    return dict(name=name, material="wall", center=[(x0 + x1) / 2, HEIGHT / 2, z], size=[x1 - x0, HEIGHT, WALL],
                faces=SIDES)


def _z_wall(name, x, z0, z1):
    """A wall along ``z`` from ``z0`` to ``z1`` centred on ``x`` (its faces along z only: its ends
    touch other walls)."""
    return dict(name=name, material="wall", center=[x, HEIGHT / 2, (z0 + z1) / 2], size=[WALL, HEIGHT, z1 - z0],
                faces=["left", "right"])


def _plan(X, seed):
    """The bands of a plate ``X`` wide: ``[(z0, depth_a, depth_b)]`` and the plate's depth ``Z``,
    with as many bands as make it about square."""
    rng = np.random.default_rng([seed, 2])
    bands, z = [], 0.0
    while True:
        da, db = (float(v) for v in rng.uniform(*ROW_DEPTH, 2))
        bands.append((z, da, db))
        z += da + CORRIDOR + db
        if z >= X:
            return bands, z


def _room(rng, name, x0, x1, z0, z1, door_z, boxes, polys):
    """Furniture and lights of the room ``[x0, x1] x [z0, z1]`` (inside its walls); its doorway on
    the wall at ``door_z``."""
    ix0, ix1, iz0, iz1 = x0 + WALL / 2, x1 - WALL / 2, z0 + WALL / 2, z1 - WALL / 2
    nl_x = max(1, round((ix1 - ix0) / LIGHT_PITCH))
    nl_z = max(1, round((iz1 - iz0) / LIGHT_PITCH))
    y = HEIGHT - 10.0
    for a in range(nl_x):
        for b in range(nl_z):
            cx = ix0 + (ix1 - ix0) * (a + 0.5) / nl_x
            cz = iz0 + (iz1 - iz0) * (b + 0.5) / nl_z
            polys.append(dict(name=f"{name}.panel{a}_{b}", material="panel", vertices=[
                [cx + 600, y, cz - 300], [cx + 600, y, cz + 300], [cx - 600, y, cz + 300], [cx - 600, y, cz - 300]]))
    # workstations on a grid of cells, a metre clear of the doorway's wall
    nx = int((ix1 - ix0 - 400.0) // CELL[0])
    lo, hi = (iz0 + 1000.0, iz1) if abs(door_z - z0) < abs(door_z - z1) else (iz0, iz1 - 1000.0)
    nz = int((hi - lo - 200.0) // CELL[1])
    if nx < 1 or nz < 1:
        return
    occupancy = float(rng.uniform(0.5, 1.0))
    facing = 1 if rng.random() < 0.5 else -1
    mx = ix0 + 0.5 * (ix1 - ix0 - nx * CELL[0])
    mz = lo + 0.5 * (hi - lo - nz * CELL[1])
    for a in range(nx):
        for b in range(nz):
            if rng.random() < occupancy:
                boxes += workstation(f"{name}.ws{a}_{b}", mx + (a + 0.5) * CELL[0], mz + (b + 0.5) * CELL[1], facing)


def _layout(X, seed):
    """Polygons and boxes of a plate ``X`` wide, and its depth."""
    rng = np.random.default_rng(seed)
    bands, Z = _plan(X, seed)
    polys, boxes = [], []
    for k, (z0, da, db) in enumerate(bands):
        zc0, zc1 = z0 + da, z0 + da + CORRIDOR  # the corridor's sides
        rows = [("a", z0, zc0, zc0), ("b", zc1, zc1 + db, zc1)]
        for tag, r0, r1, door_z in rows:
            widths = _widths(rng, X)
            edges = np.concatenate([[0.0], np.cumsum(widths)])
            # the corridor-side wall, with a doorway into each room
            doors = [float(rng.uniform(e0 + WALL + 200.0, e1 - WALL - 200.0 - DOOR))
                     for e0, e1 in zip(edges[:-1], edges[1:])]
            xs = [0.0] + [v for d in doors for v in (d, d + DOOR)] + [X]
            for s in range(0, len(xs), 2):
                if xs[s + 1] - xs[s] > 1.0:
                    boxes.append(_x_wall(f"b{k}{tag}.cw{s // 2}", xs[s], xs[s + 1], door_z))
            # a wall between the plate's walls and the corridor's, between neighbouring rooms
            inner0 = r0 + (WALL / 2 if r0 == door_z else 0.0)
            inner1 = r1 - (WALL / 2 if r1 == door_z else 0.0)
            if k > 0 and tag == "a":  # the row shares its far wall with the band before
                inner0 = r0 + WALL / 2
            if k < len(bands) - 1 and tag == "b":
                inner1 = r1 - WALL / 2
            for e in edges[1:-1]:
                boxes.append(_z_wall(f"b{k}{tag}.pw{int(e)}", float(e), inner0, inner1))
            for n, (e0, e1) in enumerate(zip(edges[:-1], edges[1:])):
                _room(rng, f"b{k}{tag}.r{n}", float(e0), float(e1), r0, r1, door_z, boxes, polys)
        if k < len(bands) - 1:  # the wall between this band's last row and the next band's first
            boxes.append(_x_wall(f"b{k}.farwall", 0.0, X, z0 + da + CORRIDOR + db))
    return polys, boxes, Z


def count_polygons(polys, boxes):
    """Polygons of scene data (a box has six faces unless it lists fewer)."""
    return len(polys) + sum(len(b.get("faces", range(6))) for b in boxes)


def office_floor(polygons=100_000, seed=0, *, resolution=128):
    """Scene data of an office floor of about ``polygons`` polygons drawn from ``seed``.

    The plate's width is found by bisection on the polygon count (a layout is cheap to draw), then
    the closest of 21 widths around it is taken; the description gives the count, with the
    numbers of rooms, workstations and ceiling panels.
    """
    lo, hi = 8000.0, 8000.0
    while count_polygons(*_layout(hi, seed)[:2]) + 6 < polygons:
        lo, hi = hi, hi * 1.5
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if count_polygons(*_layout(mid, seed)[:2]) + 6 < polygons:
            lo = mid
        else:
            hi = mid
    # the count is not monotonic in the width (a wider plate draws other rooms): the closest of a
    # few widths around the bisection's
    X = min(np.linspace(0.9 * hi, 1.1 * hi, 21),
            key=lambda x: abs(count_polygons(*_layout(float(x), seed)[:2]) + 6 - polygons))
    X = float(X)
    polys, boxes, Z = _layout(X, seed)
    rooms = len({p["name"].rsplit(".", 1)[0] for p in polys})
    ws = sum(1 for b in boxes if b["name"].endswith(".desk"))
    n = count_polygons(polys, boxes) + 6
    polys = [dict(p, material={"floor": "floor"}.get(p["name"], "wall")) for p in walls(X, HEIGHT, Z)] + polys
    return {"description": f"an office floor of {X / 1000:.1f} m x {Z / 1000:.1f} m, seed {seed}: {rooms} rooms, "
                           f"{ws} workstations, {len(polys) - 6} ceiling panels, {n} polygons",
            "camera": {"origin": [X / 2, 1700.0, 300.0], "target": [X / 2, 900.0, 0.5 * Z], "up": [0, 1, 0],
                       "fov": 70.0, "resolution": [resolution, resolution]},
            "materials": MATERIALS, "polygon": polys, "box": boxes}


def room_count(data):
    """Rooms of :func:`office_floor`'s data (each has its own ceiling panels)."""
    return len({p["name"].rsplit(".", 1)[0] for p in data["polygon"] if p["material"] == "panel"})


def doorways(data, tol=1.0):
    """The gaps along each corridor-side wall line, ``{z: [(x0, x1), ...]}`` in millimetres."""
    lines = {}
    for b in data["box"]:
        if ".cw" in b["name"]:
            cx, _, cz = b["center"]
            w = b["size"][0]
            lines.setdefault(round(cz, 3), []).append((cx - w / 2, cx + w / 2))
    out = {}
    for z, segs in lines.items():
        segs.sort()
        out[z] = [(a[1], b[0]) for a, b in zip(segs[:-1], segs[1:]) if b[0] - a[1] > tol]
    return out

