"""The loaded scene: materials, camera and surfaces of planar polygons, with the data derived
from them (convex pieces, frames, bounds), kept by the objects themselves.

A scene is made by :func:`radiosity.scene.format.parse_scene` (the TOML format) or by the
importers (:mod:`radiosity.scene.importer`); see ``docs/scene-format.md``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol

#: convex decomposition tries at most this many slab directions (a polygon's longest edges')
SLAB_DIRECTIONS = 24
#: polygons of more vertices are cut into convex pieces by Hertel and Mehlhorn's method
HM_VERTICES = 64
#: convex pieces of more vertices are cut into pieces of at most this many (the element arrays are
#: padded to the most vertices of any element: a convex floor of 10,000 vertices would make every
#: element of the scene 10,000 vertices wide)
PIECE_VERTICES = 32


@dataclass(frozen=True)
class Material:
    name: str
    reflectance: np.ndarray  #: (3,) float, each in [0, 1)
    radiance: np.ndarray  #: (3,) float, emitted radiance (Mitsuba's area emitter)

    @property
    def emissive(self) -> bool:
        return bool(np.any(self.radiance > 0))


@dataclass(frozen=True)
class Camera:
    origin: np.ndarray  #: (3,) float
    target: np.ndarray  #: (3,) float
    up: np.ndarray  #: (3,) float
    fov: float  #: horizontal field of view, degrees
    resolution: tuple  #: (width, height)


class Memoized:
    """Derived data kept by the object it is derived from (a ``_memo`` dict field)."""

    def memo(self, key, build):
        """``build(self)``, computed once and kept by this object under ``key``: the derived data
        other modules compute from it (contact lines, a hierarchy of its surfaces, apertures)
        without writing into its fields. The object's contents never change after parsing."""
        cache = self._memo
        if key not in cache:
            cache[key] = build(self)
        return cache[key]


@dataclass
class Surface(Memoized):
    """One planar input polygon (possibly with holes).

    Attributes
    ----------
    outer : (n, 3) float
        Outer contour, counter-clockwise seen from the front.
    holes : list of (k, 3) float
        Inner contours, clockwise seen from the front.
    normal : (3,) float
        Unit front normal.
    area : float
        Area with the holes removed.
    frame : tuple of (3,) float
        ``(origin, u, v, n)`` of the surface's plane, ``u`` along the first edge.
    """

    name: str
    material: str
    outer: np.ndarray
    holes: list
    origin_kind: str  # "polygon", "box" or "mesh"
    normal: np.ndarray = field(init=False)
    area: float = field(init=False)
    frame: tuple = field(init=False)
    _pieces: list = field(init=False, default=None, repr=False)
    _memo: dict = field(init=False, default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        av = geo.area_vector(self.outer) + sum((geo.area_vector(h) for h in self.holes), np.zeros(3))
        self.area = float(np.linalg.norm(av))
        self.normal = av / self.area if self.area > 0 else np.array([0.0, 0.0, 1.0])
        self.frame = geo.plane_frame(self.normal, self.outer[0], self.outer[1] - self.outer[0])

    def outer_2d(self):
        """Outer contour in the surface frame, ``(n, 2)``, counter-clockwise."""
        return geo.to_2d(self.outer, self.frame)

    def holes_2d(self):
        """Inner contours in the surface frame, list of ``(k, 2)``, clockwise."""
        return [geo.to_2d(h, self.frame) for h in self.holes]

    def convex_pieces(self):
        """Convex pieces covering the surface, list of ``(k, 3)`` float,
        counter-clockwise seen from the front.

        The slab direction of the decomposition is chosen among the directions
        of the polygon's edges as the one giving the fewest pieces, and among
        those the largest smallest angle.
        """
        if self._pieces is None and len(self.outer) + sum(len(h) for h in self.holes) > HM_VERTICES:
            # many vertices: one Hertel-Mehlhorn decomposition (O(n log n)) instead of slabs
            # (O(n^2) per direction tried)
            frame = self.frame
            pieces = geo.convex_pieces_hm(geo.to_2d(self.outer, frame), [geo.to_2d(h, frame) for h in self.holes])
            self._pieces = [geo.to_3d(p, frame) for p in pieces]
        if self._pieces is None:
            best = None
            contours = [self.outer] + list(self.holes)
            edges = np.concatenate([np.roll(c, -1, axis=0) - c for c in contours])
            if len(edges) > SLAB_DIRECTIONS:  # the longest edges' directions, in contour order
                keep = np.sort(np.argsort(-np.linalg.norm(edges, axis=1), kind="stable")[:SLAB_DIRECTIONS])
                edges = edges[keep]
            for e in edges:
                frame = geo.plane_frame(self.normal, self.outer[0], e)
                pieces = geo.convex_pieces_2d(geo.to_2d(self.outer, frame),
                                              [geo.to_2d(h, frame) for h in self.holes])
                score = (len(pieces), -min(geo.min_angle_2d(p) for p in pieces))
                if best is None or score < best[0]:
                    best = (score, frame, pieces)
                if len(pieces) == 1:
                    break
            _, frame, pieces = best
            self._pieces = [geo.to_3d(p, frame) for p in pieces]
        if any(len(p) > PIECE_VERTICES for p in self._pieces):
            self._pieces = [q for p in self._pieces for q in geo.limit_convex_vertices(p, PIECE_VERTICES)]
        return self._pieces

    def triangles(self):
        """A triangulation of the surface (holes respected).

        Returns
        -------
        vertices : (k, 3) float
        faces : (t, 3) int, counter-clockwise seen from the front
        """
        verts, faces = [], []
        for piece in self.convex_pieces():
            base = sum(len(v) for v in verts)
            verts.append(piece)
            faces.extend([(base, base + i, base + i + 1) for i in range(1, len(piece) - 1)])
        return np.concatenate(verts), np.array(faces, dtype=np.int64)

    def loop_triangles(self):
        """A triangulation on the contours' own vertices: ``vertices`` are the outer contour's
        then each hole's, in order (no vertex added), ``-> (k, 3) float, (t, 3) int`` counter-
        clockwise seen from the front; :func:`radiosity.scene.facets.mesh_loops` recovers the contours
        from it exactly. Falls back to :meth:`triangles` where the triangulation does not cover
        the surface's area."""
        import manifold3d

        contours = [self.outer] + list(self.holes)
        faces = np.asarray(manifold3d.triangulate([geo.to_2d(c, self.frame) for c in contours]), dtype=np.int64)
        verts = np.concatenate(contours)
        if len(faces):
            t2 = geo.to_2d(verts, self.frame)[faces]
            a = 0.5 * ((t2[:, 1, 0] - t2[:, 0, 0]) * (t2[:, 2, 1] - t2[:, 0, 1])
                       - (t2[:, 2, 0] - t2[:, 0, 0]) * (t2[:, 1, 1] - t2[:, 0, 1]))
            if a.min() > 0 and abs(a.sum() - self.area) <= 1e-9 * self.area:
                return verts, faces
        return self.triangles()


def twin_pairs(surfaces, diagonal):
    """Pairs ``(i, j)``, ``i < j``, of surfaces that are one polygon seen from both sides: the same
    contours within ``tol.merge`` of ``diagonal`` (rounded to a grid a thousand times coarser),
    opposite normals."""
    q = tol.merge * diagonal * 1e3
    seen, out = {}, []
    for k, srf in enumerate(surfaces):
        pts = np.concatenate([srf.outer] + list(srf.holes))
        key = (len(srf.outer), len(srf.holes), tuple(sorted(map(tuple, np.round(pts / q).astype(np.int64)))))
        j = seen.get(key)
        if j is not None and float(surfaces[j].normal @ srf.normal) < -1 + 1e-9:
            out.append((j, k))
            del seen[key]
        else:
            seen[key] = k
    return out


@dataclass
class Scene(Memoized):
    name: str
    path: Path
    description: str
    materials: dict
    surfaces: list
    camera: Camera
    digest: str = ""
    _piece_arrays: tuple = field(init=False, default=None, repr=False, compare=False)
    _bbox: tuple = field(init=False, default=None, repr=False, compare=False)
    _twins: list = field(init=False, default=None, repr=False, compare=False)
    _memo: dict = field(init=False, default_factory=dict, repr=False, compare=False)

    def twins(self):
        """The two-sided surfaces: pairs ``(i, j)``, ``i < j``, of surfaces that are one polygon seen
        from both sides (the same contours within ``tol.merge`` of the scene's size, opposite
        normals), as importers and scene files write a thin two-sided plate (computed once)."""
        if self._twins is None:
            self._twins = twin_pairs(self.surfaces, self.diagonal)
        return list(self._twins)

    def material_of(self, surface) -> Material:
        return self.materials[surface.material]

    @property
    def emitters(self):
        """Indices of the surfaces whose material emits."""
        return [i for i, s in enumerate(self.surfaces) if self.materials[s.material].emissive]

    def surface_index(self, name):
        for i, s in enumerate(self.surfaces):
            if s.name == name:
                return i
        raise KeyError(f"scene {self.name!r} has no surface {name!r}")

    def convex_piece_arrays(self):
        """Every convex piece of every surface, padded (computed once).

        Returns
        -------
        verts : (M, V, 3) float
        nverts : (M,) int
        owner : (M,) int
            The surface of each piece.
        normal : (M, 3) float
            Unit front normals.
        """
        if self._piece_arrays is None:
            polys, owner = [], []
            for k, s in enumerate(self.surfaces):
                for p in s.convex_pieces():
                    polys.append(p)
                    owner.append(k)
            verts, nv = geo.pad_polygons(polys)
            av = geo.polygon_area_vectors(verts)
            self._piece_arrays = (verts, nv, np.array(owner), av / np.linalg.norm(av, axis=1, keepdims=True))
        return self._piece_arrays

    @property
    def bbox(self):
        """The surfaces' bounding box ``(lo, hi)``, computed once (every tolerance scales with its
        diagonal, asked for in loops over the surfaces)."""
        if self._bbox is None:
            pts = np.concatenate([s.outer for s in self.surfaces])
            self._bbox = (pts.min(axis=0), pts.max(axis=0))
        return self._bbox[0].copy(), self._bbox[1].copy()

    @property
    def diagonal(self) -> float:
        lo, hi = self.bbox
        return float(np.linalg.norm(hi - lo))

    @property
    def total_area(self) -> float:
        return float(sum(s.area for s in self.surfaces))

    def summary(self) -> dict:
        lo, hi = self.bbox
        return {
            "scene": self.name,
            "file": str(self.path),
            "polygons": len(self.surfaces),
            "emitters": [self.surfaces[i].name for i in self.emitters],
            "total_area": self.total_area,
            "bbox": [lo.tolist(), hi.tolist()],
            "hash": self.digest,
        }




def scene_hash(scene: Scene) -> str:
    """Content hash of a scene's geometry, materials and camera (hex, 16 digits)."""
    def r(a):
        return [float(f"{x:.9g}") for x in np.asarray(a, dtype=float).ravel()]

    doc = {
        "camera": [r(scene.camera.origin), r(scene.camera.target), r(scene.camera.up),
                   float(f"{scene.camera.fov:.9g}"), list(scene.camera.resolution)],
        "materials": {k: [r(m.reflectance), r(m.radiance)] for k, m in sorted(scene.materials.items())},
        "surfaces": [[s.name, s.material, r(s.outer), [r(h) for h in s.holes]] for s in scene.surfaces],
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
