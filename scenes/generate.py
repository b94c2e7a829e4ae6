"""Writes the built-in scene files of this folder.

The TOML files are the scenes; this script only keeps their shared parts (the
Cornell box room, the camera, the materials) consistent and documents where
every number comes from. Run ``python scenes/generate.py`` after editing it.

Units are millimetres. The Cornell box data is the Cornell graphics lab's
published measurement set; the RGB reflectances and the light's radiance are
Mitsuba 3's ``cornell_box()`` values.

Changes to the measured Cornell box data:

* The red (left) wall quad is non-planar by about 3 mm. Its corner
  (556, 548.8, 0) is moved along x onto the plane of its other three corners,
  to (559.2, 548.8, 0), and the ceiling's matching corner moves with it.
* The light is coplanar with the ceiling in the data. It is lowered by 0.5 mm
  (y = 548.3) and the ceiling gets a hole of the light's outline, so the two
  never overlap.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

CAMERA = dict(origin=[278.0, 273.0, -800.0], target=[278.0, 273.0, 0.0], up=[0.0, 1.0, 0.0],
              fov=39.3, resolution=[512, 512])
# fov: 2 atan(12.5 / 35) = 39.31 degrees (35 mm lens, 25 mm film)

MATERIALS = {
    "white": dict(reflectance=[0.885809, 0.698859, 0.666422]),
    "red": dict(reflectance=[0.570068, 0.0430135, 0.0443706]),
    "green": dict(reflectance=[0.105421, 0.37798, 0.076425]),
    "lamp": dict(reflectance=[0.78, 0.78, 0.78], radiance=[18.387, 13.9873, 6.75357]),
}

LIGHT_Y = 548.3
LIGHT = [[343.0, LIGHT_Y, 227.0], [343.0, LIGHT_Y, 332.0], [213.0, LIGHT_Y, 332.0], [213.0, LIGHT_Y, 227.0]]


def cornell_room():
    return [
        dict(name="floor", material="white",
             vertices=[[552.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 559.2], [549.6, 0.0, 559.2]]),
        dict(name="ceiling", material="white",
             vertices=[[559.2, 548.8, 0.0], [559.2 - 3.2, 548.8, 559.2], [0.0, 548.8, 559.2], [0.0, 548.8, 0.0]],
             # the light's outline, clockwise seen from below
             holes=[[[p[0], 548.8, p[2]] for p in LIGHT[::-1]]]),
        dict(name="back_wall", material="white",
             vertices=[[549.6, 0.0, 559.2], [0.0, 0.0, 559.2], [0.0, 548.8, 559.2], [556.0, 548.8, 559.2]]),
        dict(name="green_wall", material="green",
             vertices=[[0.0, 0.0, 559.2], [0.0, 0.0, 0.0], [0.0, 548.8, 0.0], [0.0, 548.8, 559.2]]),
        dict(name="red_wall", material="red",
             vertices=[[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2], [559.2, 548.8, 0.0]]),
        dict(name="light", material="lamp", vertices=LIGHT),
    ]


SHORT_BLOCK = {
    "top": [[130.0, 165.0, 65.0], [82.0, 165.0, 225.0], [240.0, 165.0, 272.0], [290.0, 165.0, 114.0]],
    "side1": [[290.0, 0.0, 114.0], [290.0, 165.0, 114.0], [240.0, 165.0, 272.0], [240.0, 0.0, 272.0]],
    "side2": [[130.0, 0.0, 65.0], [130.0, 165.0, 65.0], [290.0, 165.0, 114.0], [290.0, 0.0, 114.0]],
    "side3": [[82.0, 0.0, 225.0], [82.0, 165.0, 225.0], [130.0, 165.0, 65.0], [130.0, 0.0, 65.0]],
    "side4": [[240.0, 0.0, 272.0], [240.0, 165.0, 272.0], [82.0, 165.0, 225.0], [82.0, 0.0, 225.0]],
}
TALL_BLOCK = {
    "top": [[423.0, 330.0, 247.0], [265.0, 330.0, 296.0], [314.0, 330.0, 456.0], [472.0, 330.0, 406.0]],
    "side1": [[423.0, 0.0, 247.0], [423.0, 330.0, 247.0], [472.0, 330.0, 406.0], [472.0, 0.0, 406.0]],
    "side2": [[472.0, 0.0, 406.0], [472.0, 330.0, 406.0], [314.0, 330.0, 456.0], [314.0, 0.0, 456.0]],
    "side3": [[314.0, 0.0, 456.0], [314.0, 330.0, 456.0], [265.0, 330.0, 296.0], [265.0, 0.0, 296.0]],
    "side4": [[265.0, 0.0, 296.0], [265.0, 330.0, 296.0], [423.0, 330.0, 247.0], [423.0, 0.0, 247.0]],
}


def triangle_occluder(rotate_deg=0.0):
    """A right triangle parallel to the floor, halfway between floor and light.

    Right angle at (208, y, 209), legs of 150 mm along +x and +z; y is half the
    light's height, so its shadow on the floor is the triangle scaled by 2
    about each light point. Two polygons back to back so it is seen from both
    sides. ``rotate_deg`` turns it about the vertical through its centroid.
    """
    y = LIGHT_Y / 2
    tri = np.array([[208.0, y, 209.0], [208.0, y, 359.0], [358.0, y, 209.0]])  # counter-clockwise from above
    c = tri.mean(axis=0)
    a = math.radians(rotate_deg)
    rot = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    tri = (tri - c) @ rot.T + c
    tri = np.round(tri, 4)
    return [
        dict(name="occluder_top", material="white", vertices=tri.tolist()),
        dict(name="occluder_bottom", material="white", vertices=tri[::-1].tolist()),
    ]


# --- A Room near Vega -------------------------------------------------------------------------
# A clean box with the Cornell box's dimensions, a window of four panes in the
# left (x = 555) wall, the overhead light dropped by 40 mm, a little table, and
# a small bluish light far out of the window aimed through it at the floor.
ROOM_X, ROOM_Y, ROOM_Z = 555.0, 548.8, 559.2
WIN_Z = (170.0, 390.0)
WIN_Y = (200.0, 420.0)
MULLION = 16.0
LAMP_Y = 508.8
LAMP_THICKNESS = 0.5
BLUE = dict(reflectance=[0.0, 0.0, 0.0], radiance=[50.0, 100.0, 300.0])
BLUE_SIZE = 100.0
BLUE_TARGET = np.array([380.0, 0.0, 280.0])  # floor point the window centre is aimed at
BLUE_FACTOR = 5.0  # light distance from the window / window distance from the target


def vega_room(blue=True):
    z0, z1 = WIN_Z
    y0, y1 = WIN_Y
    zc, yc = 0.5 * (z0 + z1), 0.5 * (y0 + y1)
    h = MULLION / 2
    X = ROOM_X
    polys = [
        dict(name="floor", material="white",
             vertices=[[X, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, ROOM_Z], [X, 0.0, ROOM_Z]]),
        dict(name="ceiling", material="white",
             vertices=[[X, ROOM_Y, 0.0], [X, ROOM_Y, ROOM_Z], [0.0, ROOM_Y, ROOM_Z], [0.0, ROOM_Y, 0.0]]),
        dict(name="back_wall", material="white",
             vertices=[[X, 0.0, ROOM_Z], [0.0, 0.0, ROOM_Z], [0.0, ROOM_Y, ROOM_Z], [X, ROOM_Y, ROOM_Z]]),
        dict(name="green_wall", material="green",
             vertices=[[0.0, 0.0, ROOM_Z], [0.0, 0.0, 0.0], [0.0, ROOM_Y, 0.0], [0.0, ROOM_Y, ROOM_Z]]),
        dict(name="red_wall", material="red",
             vertices=[[X, 0.0, 0.0], [X, 0.0, ROOM_Z], [X, ROOM_Y, ROOM_Z], [X, ROOM_Y, 0.0]],
             holes=[[[X, y0, z0], [X, y1, z0], [X, y1, z1], [X, y0, z1]]]),
        # the mullions: one cross-shaped polygon in the window opening, facing into the room
        dict(name="mullions", material="white", vertices=[
            [X, y0, zc - h], [X, y0, zc + h], [X, yc - h, zc + h], [X, yc - h, z1], [X, yc + h, z1],
            [X, yc + h, zc + h], [X, y1, zc + h], [X, y1, zc - h], [X, yc + h, zc - h], [X, yc + h, z0],
            [X, yc - h, z0], [X, yc - h, zc - h]]),
        dict(name="lamp", material="lamp",
             vertices=[[p[0], LAMP_Y, p[2]] for p in LIGHT]),
        # the lamp's back, 0.5 mm above it (a thin panel): coplanar back-to-back polygons
        # would make shadow rays and camera rays pick either one at random
        dict(name="lamp_back", material="white",
             vertices=[[p[0], LAMP_Y + LAMP_THICKNESS, p[2]] for p in LIGHT[::-1]]),
    ]
    if blue:
        w = np.array([X, yc, zc])
        centre = w + BLUE_FACTOR * (w - BLUE_TARGET)
        n = (w - centre) / np.linalg.norm(w - centre)
        u = np.array([0.0, 0.0, 1.0])
        v = np.cross(n, u)
        s = BLUE_SIZE / 2
        quad = [centre - s * u - s * v, centre + s * u - s * v, centre + s * u + s * v, centre - s * u + s * v]
        polys.append(dict(name="blue_light", material="blue", vertices=np.round(quad, 4).tolist()))
    boxes = [dict(name="tabletop", material="white", center=[280.0, 190.0, 300.0], size=[200.0, 16.0, 160.0])]
    for i, (dx, dz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        boxes.append(dict(name=f"leg{i + 1}", material="white",
                          center=[280.0 + dx * 82.0, 91.0, 300.0 + dz * 62.0], size=[16.0, 182.0, 16.0],
                          faces=["left", "right", "front", "back"]))
    return polys, boxes


# --- a scene of real size: an open-plan office -----------------------------------------------

OFFICE = (24000.0, 3200.0, 18000.0)  # x, y (up), z
OFFICE_GRID = (16, 12)  # workstations along x and z, 1.5 m apart
OFFICE_CAMERA = dict(origin=[12000.0, 2400.0, 400.0], target=[12000.0, 600.0, 9000.0], up=[0.0, 1.0, 0.0],
                     fov=70.0, resolution=[320, 240])
OFFICE_MATERIALS = {
    "wall": dict(reflectance=[0.75, 0.74, 0.7]),
    "floor": dict(reflectance=[0.35, 0.33, 0.3]),
    "wood": dict(reflectance=[0.55, 0.4, 0.25]),
    "fabric": dict(reflectance=[0.15, 0.2, 0.45]),
    "screen": dict(reflectance=[0.05, 0.05, 0.05]),
    "panel": dict(reflectance=[0.8, 0.8, 0.8], radiance=[6.0, 5.8, 5.4]),
}


def office():
    """An open-plan office, 24 m x 3.2 m x 18 m, lit by six ceiling panels (1.2 m x 0.6 m, 10 mm
    below the ceiling), with 16 x 12 workstations: a desk (a 1 m x 0.6 m top on four legs), a
    monitor on it, and a chair (seat, back, four legs); 10,380 polygons. Every piece touches the
    floor or the piece under it (contact lines)."""
    X, Y, Z = OFFICE
    polys = [
        dict(name="floor", material="floor", vertices=[[X, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, Z], [X, 0.0, Z]]),
        dict(name="ceiling", material="wall", vertices=[[X, Y, 0.0], [X, Y, Z], [0.0, Y, Z], [0.0, Y, 0.0]]),
        dict(name="back", material="wall", vertices=[[X, 0.0, Z], [0.0, 0.0, Z], [0.0, Y, Z], [X, Y, Z]]),
        dict(name="front", material="wall", vertices=[[0.0, 0.0, 0.0], [X, 0.0, 0.0], [X, Y, 0.0], [0.0, Y, 0.0]]),
        dict(name="left", material="wall", vertices=[[0.0, 0.0, Z], [0.0, 0.0, 0.0], [0.0, Y, 0.0], [0.0, Y, Z]]),
        dict(name="right", material="wall", vertices=[[X, 0.0, 0.0], [X, 0.0, Z], [X, Y, Z], [X, Y, 0.0]]),
    ]
    y = Y - 10.0
    for i in range(3):
        for k in range(2):
            cx, cz = X * (i + 0.5) / 3, Z * (k + 0.5) / 2
            polys.append(dict(name=f"panel{i}{k}", material="panel", vertices=[
                [cx + 600, y, cz - 300], [cx + 600, y, cz + 300], [cx - 600, y, cz + 300], [cx - 600, y, cz - 300]]))
    sides = ["left", "right", "front", "back"]
    boxes = []
    nx, nz = OFFICE_GRID
    for i in range(nx):
        for k in range(nz):
            cx, cz = X * (i + 0.5) / nx, Z * (k + 0.5) / nz
            w = f"ws{i:02d}{k:02d}"
            boxes.append(dict(name=f"{w}.desk", material="wood", center=[cx, 735.0, cz],
                              size=[1000.0, 30.0, 600.0]))
            for n, (dx, dz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
                boxes.append(dict(name=f"{w}.leg{n}", material="wood", center=[cx + dx * 470, 360.0, cz + dz * 270],
                                  size=[40.0, 720.0, 40.0], faces=sides))
            boxes.append(dict(name=f"{w}.monitor", material="screen", center=[cx, 950.0, cz + 150],
                              size=[500.0, 400.0, 40.0], faces=["top"] + sides))
            sz = cz - 550  # the chair, in front of the desk
            boxes.append(dict(name=f"{w}.seat", material="fabric", center=[cx, 450.0, sz], size=[450.0, 40.0, 450.0]))
            boxes.append(dict(name=f"{w}.back", material="fabric", center=[cx, 695.0, sz - 210],
                              size=[450.0, 450.0, 30.0], faces=["top"] + sides))
            for n, (dx, dz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
                boxes.append(dict(name=f"{w}.chairleg{n}", material="fabric",
                                  center=[cx + dx * 200, 215.0, sz + dz * 200], size=[30.0, 430.0, 30.0], faces=sides))
    return polys, boxes


# --- TOML writing -----------------------------------------------------------------------------

def fmt(v, digits=4):
    """A TOML value; floats rounded to ``digits`` decimals (4 for millimetres, 7 for metres: tilted
    polygons stay planar to the parser's 1e-5 of their size)."""
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        r = repr(round(float(v), digits))
        return r
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x, digits) for x in v) + "]"
    raise TypeError(v)


def write_scene(name, description, materials, polygons, boxes=(), camera=CAMERA, folder=HERE, source=None,
                digits=4):
    lines = [f"# {name}: generated by scenes/generate.py{source or ''}; edit that file, not this one.",
             f"description = {fmt(description)}", "", "[camera]"]
    lines += [f"{k} = {fmt(v, digits)}" for k, v in camera.items()]
    for mname, m in materials.items():
        lines += ["", f"[materials.{mname}]"] + [f"{k} = {fmt(v, digits)}" for k, v in m.items()]
    for p in polygons:
        lines += ["", "[[polygon]]"] + [f"{k} = {fmt(v, digits)}" for k, v in p.items()]
    for b in boxes:
        lines += ["", "[[box]]"] + [f"{k} = {fmt(v, digits)}" for k, v in b.items()]
    Path(folder, f"{name}.toml").write_text("\n".join(lines) + "\n")


def write_suite(folder=HERE, seed=0):
    """The scene suite (``scenes/suite.py``) at layout ``seed`` as ``suite-NAME.toml`` files in ``folder``."""
    import suite

    for name in suite.SUITE:
        desc, mats, polys, boxes, cam = suite.layout(name, seed)
        write_scene(f"suite-{name}", desc, mats, polys, boxes, camera=cam, folder=folder,
                    source=f" (scenes/suite.py, layout seed {seed})", digits=7)


def main():
    blocks = []
    for bname, faces in (("short_block", SHORT_BLOCK), ("tall_block", TALL_BLOCK)):
        blocks += [dict(name=f"{bname}.{f}", material="white", vertices=v) for f, v in faces.items()]
    write_scene("cornell-box", "The Cornell box (Cornell graphics lab measurements, mm), made planar.",
                MATERIALS, cornell_room() + blocks)
    write_scene("triangle-occluder",
                "The Cornell box with the blocks replaced by one triangle parallel to the floor, halfway up, "
                "two edges axis-aligned: its penumbra on the floor is a square with a truncated corner, "
                "its umbra a small triangle.",
                MATERIALS, cornell_room() + triangle_occluder(0.0))
    write_scene("triangle-occluder-rotated",
                "The triangle-occluder scene with the triangle turned 7 degrees about the vertical.",
                MATERIALS, cornell_room() + triangle_occluder(7.0))
    mats = dict(MATERIALS, blue=BLUE)
    polys, boxes = vega_room(blue=True)
    write_scene("vega-room",
                "A Room near Vega: a Cornell-sized room with a four-pane window in the left wall, the overhead "
                "light dropped 40 mm, a little table, and a small bluish light far outside the window.",
                mats, polys, boxes)
    polys, boxes = vega_room(blue=False)
    write_scene("vega-room-no-blue", "A Room near Vega without the blue light outside the window.",
                MATERIALS, polys, boxes)
    write_suite()
    polys, boxes = office()
    write_scene("office", "An open-plan office of real size (10,380 polygons): 24 m x 18 m, six ceiling panels, "
                "192 workstations of a desk, a monitor and a chair.", OFFICE_MATERIALS, polys, boxes,
                camera=OFFICE_CAMERA)


if __name__ == "__main__":
    main()
