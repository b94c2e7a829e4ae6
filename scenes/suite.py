"""The scene suite: configurations where radiosity, or discontinuity meshing, is known to be hard.

Each scene is a generator of a layout seed (a :class:`numpy.random.Generator`): the committed
scenes are seed 0 (``scenes/generate.py`` writes them as ``suite-NAME.toml``), and any other
seed draws another layout of the same configuration, its sizes, positions, angles and colours
moved within stated ranges, for the hold-out runs (``benchmarks/suite.py --layouts``). Units are
metres. Every scene is a closed room seen from inside at 256 x 192 pixels (the suite's references
cost a sixteenth of a 512 x 512 one per sample, so many configurations fit the time of one).

What each scene tests:

* ``cove``: an emitter 3 cm in front of a wall, facing it (cove lighting): its light reaches the
  room only through the gap at its edges; a lamp by the back wall over a shelf.
* ``ceiling-lamp``: a lamp 2 cm below the ceiling, facing down, and a smaller one by a corner: the
  ceiling and the corners next to them lit only indirectly, beside the emitters' planes.
* ``wall-lamp``: a small warm lamp 2 cm off a side wall, facing up: the wall and the ceiling lit at
  grazing angles, the corner where they meet; a ceiling light over a sideboard.
* ``plank``: a thin tilted double-sided plank (two polygons back to back) over a table.
* ``legs``: a table and four chairs: many small occluders (legs) and their contact shadows.
* ``colours``: three coloured lights over a column and a block: overlapping penumbrae.
* ``contact``: boxes standing on the floor and on each other, a slab leaning on a wall: contact
  shadows and contact lines.
* ``window``: a large window-like area light set into a wall, sofa-like boxes: soft shadows.
* ``studio``: a 4 x 3 x 5 m room with a ceiling lamp 2 cm below the ceiling, a warm wall lamp 2 cm
  off a side wall, a rotated square pillar and a tilted double-sided plank.

The Vega room (``vega-room``, built in) is the suite's small distant light.
"""

from __future__ import annotations

import math

import numpy as np

#: the suite's film
RESOLUTION = [256, 192]

WALL = [0.72, 0.70, 0.66]
FLOOR = [0.45, 0.35, 0.26]
CEILING = [0.80, 0.80, 0.78]


def _room(w, h, d, *, floor=FLOOR, wall=WALL, ceiling=CEILING, skip=()):
    """A closed room ``[0, w] x [0, h] x [0, d]`` of six inward-facing walls, and its materials."""
    polys = {
        "floor": [[0, 0, 0], [0, 0, d], [w, 0, d], [w, 0, 0]],
        "ceiling": [[0, h, 0], [w, h, 0], [w, h, d], [0, h, d]],
        "back": [[0, 0, d], [0, h, d], [w, h, d], [w, 0, d]],
        "front": [[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]],
        "left": [[0, 0, 0], [0, h, 0], [0, h, d], [0, 0, d]],
        "right": [[w, 0, 0], [w, 0, d], [w, h, d], [w, h, 0]],
    }
    mats = {"floor": "floor", "ceiling": "ceiling"}
    out = [dict(name=n, material=mats.get(n, "wall"), vertices=v) for n, v in polys.items() if n not in skip]
    return out, {"floor": dict(reflectance=floor), "wall": dict(reflectance=wall), "ceiling": dict(reflectance=ceiling)}


def _camera(w, h, d, *, fov=70.0, eye=None, target=None):
    eye = eye if eye is not None else [w / 2, 0.55 * h, 0.08 * d]
    target = target if target is not None else [w / 2, 0.4 * h, d]
    return dict(origin=[float(x) for x in eye], target=[float(x) for x in target], up=[0.0, 1.0, 0.0],
                fov=fov, resolution=list(RESOLUTION))


def _quad(c, u, v):
    """The rectangle ``c +- u +- v``, counter-clockwise seen from ``u x v``'s side."""
    c, u, v = (np.asarray(x, float) for x in (c, u, v))
    return [(c - u - v).tolist(), (c + u - v).tolist(), (c + u + v).tolist(), (c - u + v).tolist()]


def _lamp(radiance, reflectance=(0.5, 0.5, 0.5)):
    return dict(reflectance=list(reflectance), radiance=[float(x) for x in radiance])


def _u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def cove(rng):
    w, h, d = _u(rng, 3.6, 4.4), _u(rng, 2.6, 3.0), _u(rng, 3.6, 4.4)
    polys, mats = _room(w, h, d)
    gap = 0.03
    pw, ph = _u(rng, 1.2, 1.6) / 2, _u(rng, 0.8, 1.1) / 2
    cz, cy = _u(rng, 0.45, 0.6) * d, _u(rng, 0.55, 0.65) * h
    # the panel 3 cm from the right wall, facing it (+x): its back (a diffuse fixture) faces the room
    polys.append(dict(name="cove_panel", material="cove", vertices=_quad([w - gap, cy, cz], [0, 0, -pw], [0, ph, 0])))
    # a lamp by the back wall, facing the room (-z), over a shelf that shadows the floor
    lx = _u(rng, 0.3, 0.45) * w
    ly = _u(rng, 1.7, 2.0)
    polys.append(dict(name="back_lamp", material="small",
                      vertices=_quad([lx, ly, d - 0.02], [0.2, 0, 0], [0, -0.12, 0])))
    mats.update(cove=_lamp([1.6, 1.5, 1.35]), small=_lamp([20.0, 18.5, 16.0]), box=dict(reflectance=[0.5, 0.45, 0.4]))
    boxes = [dict(name="shelf", material="box", center=[lx, ly - 0.35, d - 0.2], size=[0.8, 0.03, 0.36]),
             dict(name="box", material="box", center=[0.4 * w, 0.225, 0.6 * d], size=[0.6, 0.45, 0.6],
                  rotate_y=_u(rng, 0, 40), faces=["top", "left", "right", "front", "back"])]
    return ("An emitter 3 cm in front of a wall and facing it (cove lighting): its light reaches the room only "
            "through the gap at its edges; a lamp by the back wall over a shelf.", mats, polys, boxes,
            _camera(w, h, d, target=[0.5 * w, 0.3 * h, d]))


def ceiling_lamp(rng):
    w, h, d = _u(rng, 3.4, 4.2), _u(rng, 2.6, 3.0), _u(rng, 3.6, 4.4)
    polys, mats = _room(w, h, d)
    lx, lz = _u(rng, 0.35, 0.65) * w, _u(rng, 0.45, 0.65) * d
    s = _u(rng, 0.25, 0.35)
    polys.append(dict(name="lamp", material="lamp", vertices=_quad([lx, h - 0.02, lz], [s, 0, 0], [0, 0, s])))
    # a second, smaller lamp near a corner, 2 cm below the ceiling
    polys.append(dict(name="corner_lamp", material="lamp",
                      vertices=_quad([0.12 * w, h - 0.02, 0.88 * d], [0.12, 0, 0], [0, 0, 0.12])))
    mats.update(lamp=_lamp([8.0, 7.6, 7.0]), box=dict(reflectance=[0.55, 0.5, 0.45]))
    boxes = [dict(name="cabinet", material="box", center=[0.75 * w, 0.5, 0.75 * d], size=[0.8, 1.0, 0.45],
                  rotate_y=_u(rng, -20, 20)),
             dict(name="table", material="box", center=[lx, 0.7, lz - 0.3], size=[0.9, 0.04, 0.6],
                  rotate_y=_u(rng, 0, 30)),
             dict(name="stool", material="box", center=[0.3 * w, 0.25, 0.5 * d], size=[0.4, 0.5, 0.4],
                  rotate_y=_u(rng, 0, 45), faces=["top", "left", "right", "front", "back"])]
    return ("A lamp 2 cm below the ceiling facing down, and a smaller one near a corner: the ceiling around them and "
            "the corners next to them are lit only indirectly, beside the emitters' planes; a table, a stool and a "
            "cabinet cast shadows.", mats, polys, boxes, _camera(w, h, d, eye=[w / 2, 0.62 * h, 0.06 * d],
                                                                 target=[w / 2, 0.45 * h, d]))


def wall_lamp(rng):
    w, h, d = _u(rng, 3.4, 4.2), _u(rng, 2.5, 2.9), _u(rng, 3.6, 4.4)
    polys, mats = _room(w, h, d)
    lz, ly = _u(rng, 0.45, 0.65) * d, _u(rng, 1.7, 2.0)
    # 2 cm off the left wall, facing up
    polys.append(dict(name="uplight", material="warm", vertices=_quad([0.02 + 0.1, ly, lz], [0.1, 0, 0], [0, 0, -0.2])))
    polys.append(dict(name="uplight_back", material="fixture",
                      vertices=_quad([0.02 + 0.1, ly - 0.001, lz], [0.1, 0, 0], [0, 0, 0.2])))
    # a ceiling light over a sideboard: the room's direct light and its shadows
    fx, fz = 0.55 * w, lz + _u(rng, 0.3, 0.6)
    polys.append(dict(name="fill", material="fill", vertices=_quad([fx, h - 0.01, fz], [0.2, 0, 0], [0, 0, 0.2])))
    mats.update(warm=_lamp([10.0, 7.0, 3.8]), fixture=dict(reflectance=[0.3, 0.3, 0.3]),
                fill=_lamp([6.0, 6.0, 6.4]), box=dict(reflectance=[0.5, 0.5, 0.55]))
    boxes = [dict(name="sideboard", material="box", center=[fx - 0.2, 0.4, fz + 0.2], size=[0.5, 0.8, 1.0],
                  rotate_y=_u(rng, -20, 20))]
    return ("A small warm lamp 2 cm off a side wall, facing up: the wall and the ceiling lit at grazing angles, and "
            "the corner where they meet; a ceiling light over a sideboard.", mats, polys, boxes,
            _camera(w, h, d, eye=[0.7 * w, 0.5 * h, 0.08 * d], target=[0.15 * w, 0.45 * h, 0.6 * d]))


def _plank(name, material, centre, length, width, tilt_deg, yaw_deg):
    """A thin plank as two polygons back to back, tilted about its long axis and turned about y."""
    t, a = math.radians(tilt_deg), math.radians(yaw_deg)
    u = np.array([math.cos(a), 0.0, -math.sin(a)]) * length / 2
    side = np.array([math.sin(a), 0.0, math.cos(a)])
    v = (side * math.cos(t) + np.array([0.0, math.sin(t), 0.0])) * width / 2
    top = _quad(centre, u, v)
    if np.cross(np.asarray(top[1]) - top[0], np.asarray(top[2]) - top[1])[1] < 0:
        top = top[::-1]
    return [dict(name=name, material=material, vertices=top),
            dict(name=name + "_under", material=material, vertices=top[::-1])]


def plank(rng):
    w, h, d = _u(rng, 3.4, 4.0), _u(rng, 2.6, 3.0), _u(rng, 3.6, 4.2)
    polys, mats = _room(w, h, d)
    polys.append(dict(name="lamp", material="lamp", vertices=_quad([0.5 * w, h - 0.01, 0.55 * d], [0.25, 0, 0],
                                                                   [0, 0, 0.25])))
    polys += _plank("plank", "wood", [0.5 * w + _u(rng, -0.2, 0.2), _u(rng, 1.2, 1.5), 0.55 * d],
                    _u(rng, 1.2, 1.6), _u(rng, 0.18, 0.26), _u(rng, 15, 35), _u(rng, 10, 40))
    mats.update(lamp=_lamp([10.0, 9.5, 9.0]), wood=dict(reflectance=[0.55, 0.4, 0.25]),
                table=dict(reflectance=[0.5, 0.5, 0.5]))
    boxes = [dict(name="table", material="table", center=[0.5 * w, 0.4, 0.6 * d], size=[1.2, 0.04, 0.8],
                  rotate_y=_u(rng, -10, 10))]
    for k, (sx, sz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        a = math.radians(boxes[0]["rotate_y"])
        ox, oz = sx * 0.55, sz * 0.35
        cx = 0.5 * w + ox * math.cos(a) + oz * math.sin(a)
        cz = 0.6 * d - ox * math.sin(a) + oz * math.cos(a)
        boxes.append(dict(name=f"leg{k}", material="table", center=[cx, 0.19, cz], size=[0.04, 0.38, 0.04],
                          rotate_y=boxes[0]["rotate_y"], faces=["left", "right", "front", "back"]))
    return ("A thin tilted double-sided plank (two polygons back to back) over a table: a thin, tilted occluder, "
            "and the table's contact shadows.", mats, polys, boxes, _camera(w, h, d))


def legs(rng):
    w, h, d = _u(rng, 3.6, 4.4), _u(rng, 2.6, 3.0), _u(rng, 3.8, 4.6)
    polys, mats = _room(w, h, d)
    polys.append(dict(name="lamp", material="lamp", vertices=_quad([0.5 * w, h - 0.01, 0.55 * d], [0.3, 0, 0],
                                                                   [0, 0, 0.3])))
    mats.update(lamp=_lamp([9.0, 8.6, 8.0]), wood=dict(reflectance=[0.5, 0.36, 0.22]),
                seat=dict(reflectance=[0.35, 0.4, 0.5]))
    cx, cz = 0.5 * w + _u(rng, -0.2, 0.2), 0.6 * d
    rot = _u(rng, -15, 15)
    boxes = [dict(name="table", material="wood", center=[cx, 0.74, cz], size=[1.4, 0.04, 0.9], rotate_y=rot)]
    a = math.radians(rot)

    def at(ox, oz):
        return cx + ox * math.cos(a) + oz * math.sin(a), cz - ox * math.sin(a) + oz * math.cos(a)

    for k, (sx, sz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        x, z = at(sx * 0.64, sz * 0.39)
        boxes.append(dict(name=f"tleg{k}", material="wood", center=[x, 0.36, z], size=[0.05, 0.72, 0.05],
                          rotate_y=rot, faces=["left", "right", "front", "back"]))
    for c, (ox, oz, turn) in enumerate([(0, -0.75, 0), (0, 0.75, 180), (-0.95, 0, 90), (0.95, 0, -90)]):
        x, z = at(ox, oz)
        r = rot + turn + _u(rng, -12, 12)
        boxes.append(dict(name=f"chair{c}.seat", material="seat", center=[x, 0.45, z], size=[0.42, 0.03, 0.42],
                          rotate_y=r))
        b = math.radians(r)
        for k, (sx, sz) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
            lx = x + sx * 0.18 * math.cos(b) + sz * 0.18 * math.sin(b)
            lz = z - sx * 0.18 * math.sin(b) + sz * 0.18 * math.cos(b)
            boxes.append(dict(name=f"chair{c}.leg{k}", material="seat", center=[lx, 0.2175, lz],
                              size=[0.03, 0.435, 0.03], rotate_y=r, faces=["left", "right", "front", "back"]))
    return ("A table and four chairs under a ceiling lamp: many small occluders (the legs) and their contact "
            "shadows.", mats, polys, boxes, _camera(w, h, d, eye=[0.5 * w, 0.6 * h, 0.08 * d],
                                                    target=[0.5 * w, 0.1 * h, 0.75 * d]))


def colours(rng):
    w, h, d = _u(rng, 3.6, 4.2), _u(rng, 2.6, 3.0), _u(rng, 3.6, 4.2)
    polys, mats = _room(w, h, d, wall=[0.75, 0.75, 0.75], floor=[0.6, 0.6, 0.6])
    cols = {"red": [12.0, 1.5, 1.0], "green": [1.2, 10.0, 1.5], "blue": [1.0, 2.0, 14.0]}
    for k, (name, rad) in enumerate(cols.items()):
        ang = 2 * math.pi * k / 3 + _u(rng, -0.3, 0.3)
        x, z = 0.5 * w + 0.7 * math.cos(ang), 0.55 * d + 0.7 * math.sin(ang)
        polys.append(dict(name=f"{name}_lamp", material=name, vertices=_quad([x, h - 0.01, z], [0.15, 0, 0],
                                                                            [0, 0, 0.15])))
        mats[name] = _lamp(rad)
    mats.update(box=dict(reflectance=[0.7, 0.7, 0.7]))
    boxes = [dict(name="column", material="box", center=[0.5 * w, 0.6, 0.55 * d], size=[0.25, 1.2, 0.25],
                  rotate_y=_u(rng, 0, 45), faces=["top", "left", "right", "front", "back"]),
             dict(name="block", material="box", center=[0.3 * w, 0.2, 0.4 * d], size=[0.5, 0.4, 0.3],
                  rotate_y=_u(rng, 0, 60), faces=["top", "left", "right", "front", "back"])]
    return ("Three coloured lights (red, green, blue) over a column and a block: overlapping penumbrae of several "
            "emitters.", mats, polys, boxes, _camera(w, h, d, target=[0.5 * w, 0.2 * h, 0.7 * d]))


def contact(rng):
    w, h, d = _u(rng, 3.4, 4.0), _u(rng, 2.6, 3.0), _u(rng, 3.6, 4.2)
    polys, mats = _room(w, h, d)
    polys.append(dict(name="lamp", material="lamp", vertices=_quad([0.4 * w, h - 0.01, 0.45 * d], [0.35, 0, 0],
                                                                   [0, 0, 0.2])))
    mats.update(lamp=_lamp([10.0, 9.5, 9.0]), box=dict(reflectance=[0.6, 0.55, 0.5]),
                slab=dict(reflectance=[0.4, 0.45, 0.5]))
    r1 = _u(rng, 0, 40)
    boxes = [dict(name="crate", material="box", center=[0.45 * w, 0.3, 0.6 * d], size=[0.6, 0.6, 0.6], rotate_y=r1,
                  faces=["top", "left", "right", "front", "back"]),
             dict(name="small", material="box", center=[0.45 * w, 0.75, 0.6 * d], size=[0.3, 0.3, 0.3],
                  rotate_y=r1 + _u(rng, 10, 35), faces=["top", "left", "right", "front", "back"]),
             dict(name="low", material="box", center=[0.7 * w, 0.1, 0.45 * d], size=[0.8, 0.2, 0.4],
                  rotate_y=_u(rng, -30, 30), faces=["top", "left", "right", "front", "back"])]
    # a slab leaning on the right wall: its lower edge on the floor, its upper on the wall
    lean = math.radians(_u(rng, 15, 25))
    ln, wd = 1.6, 0.5
    z0 = 0.7 * d
    base = np.array([w - ln * math.sin(lean), 0.0, z0])
    top = np.array([w, ln * math.cos(lean), z0])
    e = np.array([0.0, 0.0, wd])
    face = [base.tolist(), (base + e).tolist(), (top + e).tolist(), top.tolist()]
    n = np.cross(np.asarray(face[1]) - face[0], np.asarray(face[2]) - face[1])
    if n[0] > 0:  # its front faces the room (-x)
        face = face[::-1]
    polys += [dict(name="slab", material="slab", vertices=face)]
    return ("Boxes standing on the floor and on each other, and a slab leaning on a wall: contact shadows and "
            "contact lines.", mats, polys, boxes, _camera(w, h, d, target=[0.6 * w, 0.2 * h, 0.8 * d]))


def window(rng):
    w, h, d = _u(rng, 3.8, 4.4), _u(rng, 2.6, 3.0), _u(rng, 3.8, 4.6)
    polys, mats = _room(w, h, d, skip=("left",))
    # the left wall with a window-sized emitter set into it (the emitter fills the opening)
    wz0, wz1 = _u(rng, 0.2, 0.3) * d, _u(rng, 0.65, 0.8) * d
    wy0, wy1 = 0.8, _u(rng, 2.0, 2.3)
    polys.append(dict(name="left", material="wall", vertices=[[0, 0, 0], [0, h, 0], [0, h, d], [0, 0, d]],
                      holes=[[[0, wy0, wz0], [0, wy0, wz1], [0, wy1, wz1], [0, wy1, wz0]]]))
    polys.append(dict(name="window", material="sky", vertices=[[0, wy0, wz0], [0, wy1, wz0], [0, wy1, wz1],
                                                              [0, wy0, wz1]]))
    mats.update(sky=_lamp([2.2, 2.4, 2.8], reflectance=[0.0, 0.0, 0.0]), sofa=dict(reflectance=[0.45, 0.3, 0.25]))
    boxes = [dict(name="sofa", material="sofa", center=[0.55 * w, 0.22, 0.5 * d], size=[0.9, 0.44, 1.8],
                  rotate_y=_u(rng, -10, 10)),
             dict(name="sofa_back", material="sofa", center=[0.55 * w + 0.4, 0.6, 0.5 * d], size=[0.15, 0.4, 1.8],
                  rotate_y=0.0, faces=["top", "left", "right", "front", "back"]),
             dict(name="table", material="sofa", center=[0.3 * w, 0.2, 0.5 * d + _u(rng, -0.3, 0.3)],
                  size=[0.5, 0.4, 0.5], rotate_y=_u(rng, 0, 45), faces=["top", "left", "right", "front", "back"])]
    return ("A large window-like area light set into a wall, sofa-like boxes in the room: a large emitter and soft "
            "shadows.", mats, polys, boxes, _camera(w, h, d, eye=[0.85 * w, 0.55 * h, 0.1 * d],
                                                    target=[0.2 * w, 0.35 * h, 0.7 * d]))


def studio(rng):
    w, h, d = 4.0, 3.0, 5.0
    w, d = w * _u(rng, 0.95, 1.05), d * _u(rng, 0.95, 1.05)
    polys, mats = _room(w, h, d)
    polys.append(dict(name="ceiling_lamp", material="lamp",
                      vertices=_quad([0.5 * w, h - 0.02, 0.5 * d], [0.3, 0, 0], [0, 0, 0.3])))
    # the wall lamp 2 cm off the left wall, facing into the room (+x)
    wy, wz = _u(rng, 1.6, 1.9), _u(rng, 0.35, 0.5) * d
    polys.append(dict(name="wall_lamp", material="warm", vertices=_quad([0.02, wy, wz], [0, 0.08, 0], [0, 0, 0.12])))
    polys += _plank("plank", "wood", [0.62 * w, _u(rng, 1.0, 1.3), 0.6 * d], 1.4, 0.25, _u(rng, 20, 35),
                    _u(rng, 20, 40))
    mats.update(lamp=_lamp([9.0, 8.8, 8.5]), warm=_lamp([30.0, 20.0, 10.0]), wood=dict(reflectance=[0.55, 0.42, 0.3]),
                pillar=dict(reflectance=[0.6, 0.6, 0.62]))
    boxes = [dict(name="pillar", material="pillar", center=[0.3 * w, h / 2, 0.7 * d], size=[0.35, h, 0.35],
                  rotate_y=_u(rng, 20, 40), faces=["left", "right", "front", "back"])]
    return ("A 4 x 3 x 5 m studio: a ceiling lamp 2 cm below the ceiling, a small warm wall lamp 2 cm off a side wall, "
            "a rotated square pillar from floor to ceiling and a tilted double-sided plank.", mats, polys, boxes,
            _camera(w, h, d))


#: the suite: name -> generator of a layout seed
SUITE = {"cove": cove, "ceiling-lamp": ceiling_lamp, "wall-lamp": wall_lamp, "plank": plank, "legs": legs,
         "colours": colours, "contact": contact, "window": window, "studio": studio}


def layout(name, seed=0):
    """``(description, materials, polygons, boxes, camera)`` of suite scene ``name`` at layout ``seed``."""
    return SUITE[name](np.random.default_rng(seed))
