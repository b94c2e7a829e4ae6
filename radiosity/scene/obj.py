"""OBJ and MTL files as scene data: faces as polygons, materials, and a camera where it sees the
scene (an OBJ has none). :func:`radiosity.scene.importer.import_scene` reads an ``.obj`` through
:func:`obj_scene`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from radiosity.scene.facets import clean_faces, clean_note
from radiosity.scene.files import MAX_SCENE_BYTES, SceneError, decode_text, read_bytes_file, read_near

_OBJ_IGNORED = {"vt", "vn", "vp", "s", "mg", "lod", "usemap", "maplib", "shadow_obj", "trace_obj"}
_MTL_USED = {"newmtl", "kd", "ke"}


def read_obj(path, data, *, with_materials=True):
    """Faces of an OBJ file as polygons.

    Returns
    -------
    polygons : list of (name, material or None, (k, 3) float)
        ``name``: the object (``o``, else ``g``) and the face's number in it.
    libraries : list of str
        ``mtllib`` file names.
    notes : list of str
    """
    verts, polys, libs, ignored = [], [], [], {}
    obj, mat, count = "mesh", None, {}
    for ln, raw in enumerate(decode_text(data).splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, *rest = line.split()
        where = f"line {ln}"
        if key == "v":
            try:
                verts.append([float(x) for x in rest[:3]])
            except ValueError:
                raise SceneError(path, where, f"a vertex needs three numbers: {raw.strip()!r}") from None
            if len(rest) < 3:
                raise SceneError(path, where, f"a vertex needs three numbers: {raw.strip()!r}")
        elif key == "f":
            idx = []
            for tok in rest:
                try:
                    k = int(tok.split("/")[0])
                except ValueError:
                    raise SceneError(path, where, f"bad face index {tok!r}") from None
                k = k - 1 if k > 0 else len(verts) + k
                if not 0 <= k < len(verts):
                    raise SceneError(path, where, f"face index {tok!r} refers to no vertex ({len(verts)} so far)")
                idx.append(k)
            if len(idx) < 3:
                raise SceneError(path, where, f"a face needs at least 3 vertices, got {len(idx)}")
            n = count.get(obj, 0)
            count[obj] = n + 1
            polys.append((f"{obj}.{n}", mat, np.array([verts[k] for k in idx])))
        elif key in ("o", "g"):
            obj = " ".join(rest) or "mesh"
        elif key == "usemtl":
            mat = " ".join(rest)
        elif key == "mtllib":
            libs.extend(rest)
        elif key in _OBJ_IGNORED:
            ignored[key] = ignored.get(key, 0) + 1
        else:
            raise SceneError(path, where, f"OBJ statement {key!r} is not read (polygon faces only: "
                                          "v, f, o, g, usemtl, mtllib)")
    notes = [f"{path.name}: ignored {n} '{k}' statement(s) (texture coordinates, normals and smoothing "
             "do not enter a flat-polygon solution)" for k, n in sorted(ignored.items())]
    if not with_materials and (libs or any(p[1] for p in polys)):
        notes.append(f"{path.name}: usemtl/mtllib ignored (the XML shape's BSDF applies)")
    polys, counts = clean_faces(polys)
    notes += clean_note(path, counts)
    return polys, libs, notes


def read_mtl(path, data, *, approximate=False):
    """``{name: {"reflectance": [...], "radiance": [...]}}`` of an MTL file, and notes.

    A material the solver cannot represent (its diffuse colour ``Kd`` black and a specular ``Ks``
    with an ``illum`` that uses it, or a diffuse texture ``map_Kd``) is refused, all of them in one
    error, unless ``approximate``: then a specular one takes ``Ks`` as its albedo and a textured one
    ``Kd`` times its texture's mean colour, each with a note. Other parts a diffuse surface does not
    have (``Ks`` beside a diffuse colour, ``Ns``, ``illum``, ...) are noted, every material named,
    those with the most specular light first."""
    mats, ignored, cur, extra = {}, {}, None, {}
    for ln, raw in enumerate(decode_text(data).splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, *rest = line.split()
        k = key.lower()
        if k == "newmtl":
            cur = " ".join(rest)
            mats[cur] = {"reflectance": [0.5, 0.5, 0.5]}
            extra[cur] = {}
            continue
        if cur is None:
            raise SceneError(path, f"line {ln}", f"{key!r} before any newmtl")
        if k in ("kd", "ke", "ks"):
            try:
                rgb = [float(x) for x in rest[:3]]
            except ValueError:
                raise SceneError(path, f"material {cur!r}", f"{key} needs numbers: {raw.strip()!r}") from None
            if len(rgb) == 1:
                rgb = rgb * 3
            if len(rgb) != 3:
                raise SceneError(path, f"material {cur!r}", f"{key} needs one or three numbers")
            if k == "ks":
                extra[cur]["ks"] = rgb
            else:
                mats[cur]["reflectance" if k == "kd" else "radiance"] = rgb
        elif k == "illum" and rest:
            extra[cur]["illum"] = rest[0]
        elif k == "map_kd" and rest:
            extra[cur]["map_kd"] = rest[-1]
        if k not in ("kd", "ke"):
            ignored.setdefault(key, []).append(cur)
    notes, refused = [], []
    for name, e in extra.items():
        ks = e.get("ks", [0.0, 0.0, 0.0])
        specular = max(ks) > 0 and e.get("illum", "2") not in ("0", "1")
        if specular and max(mats[name]["reflectance"]) == 0:
            if not approximate:
                refused.append(f"{name!r} (Kd 0 0 0, Ks {' '.join(f'{x:g}' for x in ks)}: a specular surface, "
                               "black if only Kd is read)")
                continue
            mats[name]["reflectance"] = [min(x, 1.0) for x in ks]
            notes.append(f"{path.name}: material {name!r} approximated as diffuse with its specular colour Ks "
                         f"{_fmt3(ks)} as albedo")
        if "map_kd" in e:
            if not approximate:
                refused.append(f"{name!r} (a diffuse texture, map_Kd {e['map_kd']})")
                continue
            mean = _texture_mean(path, e["map_kd"])
            mats[name]["reflectance"] = [float(a * b) for a, b in zip(mats[name]["reflectance"], mean)]
            notes.append(f"{path.name}: material {name!r} approximated as diffuse with Kd times its texture's mean "
                         f"colour {_fmt3(mean)} ({e['map_kd']})")
    if refused:
        raise SceneError(path, None, f"{len(refused)} material(s) the solver cannot represent (its surfaces are "
                                     "diffuse): " + "; ".join(refused) + ". Import with `radiosity import FILE "
                                     "--approximate-materials --out SCENE.toml` to approximate them as diffuse")
    weight = {n: -max(extra[n].get("ks", [0.0])) for n in mats}
    notes += [f"{path.name}: '{k}' ignored (the solver's surfaces are diffuse: only Kd and Ke are read) in "
              f"{', '.join(sorted(set(v), key=lambda n: (weight[n], n)))}" for k, v in sorted(ignored.items())]
    return mats, notes


def _texture_mean(mtl, name):
    """The mean linear colour of an MTL's texture file (8-bit images are sRGB)."""
    import imageio.v3 as iio

    f = (Path(mtl).parent / name)
    try:
        raw = np.asarray(iio.imread(f))
    except (OSError, ValueError) as e:
        raise SceneError(mtl, f"texture {name!r}", f"cannot be read: {e}") from None
    img = raw.astype(np.float64)
    if img.ndim == 2:
        img = img[..., None].repeat(3, axis=-1)
    img = img[..., :3]
    if np.issubdtype(raw.dtype, np.integer):
        x = img / float(np.iinfo(raw.dtype).max)
        img = np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    return [float(v) for v in img.reshape(-1, 3).mean(axis=0)]


def _fmt3(v):
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def _first_hits(origin, dirs, tris):
    """For rays from ``origin`` (3,) along ``dirs`` (k, 3): the index of the first triangle of
    ``tris`` (m, 3, 3) each hits, -1 for none (Moller-Trumbore, in chunks of triangles)."""
    best_t = np.full(len(dirs), np.inf)
    best = np.full(len(dirs), -1)
    for s0 in range(0, len(tris), 2048):
        t3 = tris[s0:s0 + 2048]
        e1, e2 = t3[:, 1] - t3[:, 0], t3[:, 2] - t3[:, 0]
        p = np.cross(dirs[:, None, :], e2[None])
        det = (p * e1[None]).sum(-1)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin[None, None, :] - t3[None, :, 0]
        u = (s * p).sum(-1) * inv
        q = np.cross(s, e1[None])
        v = (dirs[:, None, :] * q).sum(-1) * inv
        t = (q * e2[None]).sum(-1) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
        t = np.where(hit, t, np.inf)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(len(dirs)), j]
        closer = tj < best_t
        best_t[closer], best[closer] = tj[closer], s0 + j[closer]
    return best


def default_camera(polygons):
    """A camera for a file that has none (an OBJ): of eight candidates, four looking at the scene
    from outside along +-x and +-z and four inside its bounds looking across them, the one whose
    view rays (32 x 32) hit the most front-facing surface; all points in view from outside.
    ``polygons``: list of (n, 3) vertex arrays, each counter-clockwise seen from its front."""
    pts = np.concatenate(polygons)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = 0.5 * (lo + hi)
    fov = 40.0
    tris, normals = [], []
    for poly in polygons:
        n = np.cross(poly - poly.mean(0), np.roll(poly, -1, 0) - poly.mean(0)).sum(0)
        if np.linalg.norm(n) == 0:
            continue
        for k in range(1, len(poly) - 1):
            tris.append((poly[0], poly[k], poly[k + 1]))
            normals.append(n / np.linalg.norm(n))
    tris, normals = np.asarray(tris, float).reshape(-1, 3, 3), np.asarray(normals, float).reshape(-1, 3)
    g = np.tan(math.radians(fov / 2)) * np.linspace(-0.95, 0.95, 32)
    cands = []
    for axis, sign in ((2, 1.0), (2, -1.0), (0, 1.0), (0, -1.0)):
        look = np.zeros(3)
        look[axis] = sign  # the direction the camera looks along
        side = [k for k in (0, 2) if k != axis][0]
        half = 0.5 * max(float(hi[side] - lo[side]), float(hi[1] - lo[1]), 1e-9)
        d = 1.15 * half / math.tan(math.radians(fov / 2))
        outside = c.copy()
        outside[axis] = (lo[axis] if sign > 0 else hi[axis]) - sign * d
        inside = c.copy()
        inside[axis] = c[axis] - sign * 0.45 * (hi[axis] - lo[axis])
        cands += [(outside, look), (inside, look)]
    best, best_score = None, -1
    for origin, look in cands:
        right = np.cross(look, [0.0, 1.0, 0.0])
        dirs = look[None, None] + g[None, :, None] * right[None, None] + g[::-1, None, None] * np.array([0, 1.0, 0])
        dirs = dirs.reshape(-1, 3)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        hit = _first_hits(origin, dirs, tris) if len(tris) else np.full(len(dirs), -1)
        ok = hit >= 0
        score = int(((normals[hit[ok]] * dirs[ok]).sum(1) < 0).sum())
        if score > best_score:
            best, best_score = (origin, look), score
    origin, _ = best
    return {"origin": [float(x) for x in origin], "target": [float(x) for x in c], "up": [0.0, 1.0, 0.0],
            "fov": fov, "resolution": [512, 512]}


def obj_scene(path, allow_outside, approximate=False):
    data = read_bytes_file(path, MAX_SCENE_BYTES * 16, "OBJ file")
    polys, libs, notes = read_obj(path, data)
    if not polys:
        raise SceneError(path, None, "no faces")
    mats = {}
    for lib in libs:
        f, b = read_near(path, lib, allow_outside, f"material library {lib!r}", MAX_SCENE_BYTES)
        m, n = read_mtl(f, b, approximate=approximate)
        mats.update(m)
        notes += n
    used = []
    for _, m, _ in polys:
        if m is not None and m not in mats:
            raise SceneError(path, f"material {m!r}", "used (usemtl) but defined in no material library "
                                                     f"({', '.join(libs) or 'none given'})")
        if m not in used:
            used.append(m)
    materials = {}
    for m in used:
        if m is None:
            materials["default"] = {"reflectance": [0.5, 0.5, 0.5]}
            notes.append(f"{path.name}: faces before any usemtl get material 'default' (reflectance 0.5)")
        else:
            materials[m] = mats[m]
    if "default" in mats and None in used:
        raise SceneError(path, "material 'default'", "defined in the library and also needed for faces with no usemtl")
    camera = default_camera([p for _, _, p in polys])
    notes.append(f"{path.name}: an OBJ has no camera: one placed at {_fmt3(camera['origin'])} looking at "
                 f"{_fmt3(camera['target'])}, the view of the eight tried that sees the most front-facing surface "
                 "(edit [camera] in the written scene file)")
    return {"description": f"Imported from {path.name}.", "camera": camera, "materials": materials,
            "polygon": [{"name": n, "material": m if m is not None else "default", "vertices": p.tolist()}
                        for n, m, p in polys]}, notes


# ----------------------------------------------------------------------------
# Mitsuba XML
# ----------------------------------------------------------------------------
