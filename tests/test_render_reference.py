"""The renderer against an independent reference: triangle meshes ray-cast with trimesh/embree.

The reference builds its own triangles for every body (boxes and prisms from their footprint
polygon, cylinders as 256-sided trimesh cylinders), for the shelf's inside (floor, side walls,
back, top) and for the frame plane ``y = 0`` around the open face, then casts one ray per pixel.
Depth is the camera-frame z of the first hit. Nothing but the camera's ray directions and the
scene description is shared with :mod:`laxray.render`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from laxray import Body, Camera, Scene, Shelf, generate_scene, render  # noqa: E402
from laxray.camera import look_at  # noqa: E402
from laxray.render import visible_fraction  # noqa: E402

try:  # embree when it is there, else trimesh's own (slower) intersector
    from trimesh.ray.ray_pyembree import RayMeshIntersector
except ImportError:  # pragma: no cover - depends on the environment
    pytest.importorskip("rtree", reason="trimesh's default ray intersector needs rtree "
                        "(or install embreex)")
    from trimesh.ray.ray_triangle import RayMeshIntersector

#: Share of pixels that must agree (silhouette pixels may go either way on grazing rays).
AGREE = 0.995
#: Depth tolerance, metres.
DEPTH_TOL = 1e-3
#: Half-size of the frame plane around the opening, metres (far beyond any pixel's hit).
FRAME_EXTENT = 20.0
CYLINDER_SECTIONS = 256


# ---------------------------------------------------------------------------------------------
# reference meshes


def _quad(a, b, c, d) -> tuple[np.ndarray, np.ndarray]:
    return np.array([a, b, c, d], dtype=float), np.array([[0, 1, 2], [0, 2, 3]])


def _shelf_parts(shelf: Shelf) -> list[tuple[np.ndarray, np.ndarray]]:
    """Inside faces of the shelf and the frame around the opening, as triangles."""
    w, d, h = shelf.width / 2, shelf.depth, shelf.height
    big = FRAME_EXTENT
    return [
        _quad((-w, 0, 0), (w, 0, 0), (w, d, 0), (-w, d, 0)),        # floor
        _quad((-w, 0, h), (w, 0, h), (w, d, h), (-w, d, h)),        # top
        _quad((-w, 0, 0), (-w, d, 0), (-w, d, h), (-w, 0, h)),      # left wall
        _quad((w, 0, 0), (w, d, 0), (w, d, h), (w, 0, h)),          # right wall
        _quad((-w, d, 0), (w, d, 0), (w, d, h), (-w, d, h)),        # back
        # the plane y = 0 with a rectangular hole for the opening: four quads around it
        _quad((-big, 0, -big), (big, 0, -big), (big, 0, 0), (-big, 0, 0)),    # below
        _quad((-big, 0, h), (big, 0, h), (big, 0, big), (-big, 0, big)),      # above
        _quad((-big, 0, 0), (-w, 0, 0), (-w, 0, h), (-big, 0, h)),            # left
        _quad((w, 0, 0), (big, 0, 0), (big, 0, h), (w, 0, h)),                # right
    ]


def _extruded_polygon(poly: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed prism over a convex polygon: bottom and top fans plus one quad per edge."""
    n = len(poly)
    bottom = np.column_stack([poly, np.zeros(n)])
    top = np.column_stack([poly, np.full(n, height)])
    verts = np.vstack([bottom, top])
    faces = []
    for i in range(1, n - 1):
        faces.append([0, i + 1, i])             # bottom (facing down)
        faces.append([n, n + i, n + i + 1])     # top
    for i in range(n):
        j = (i + 1) % n
        faces.append([i, j, n + j])
        faces.append([i, n + j, n + i])
    return verts, np.array(faces)


def _body_part(body: Body) -> tuple[np.ndarray, np.ndarray]:
    if body.kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=body.radius, height=body.height,
                                         sections=CYLINDER_SECTIONS)
        cx, cy = body.center
        verts = np.asarray(mesh.vertices) + np.array([cx, cy, 0.5 * body.height])
        # trimesh's cylinder spans z in [-h/2, h/2] around its centre
        assert np.isclose(verts[:, 2].min(), 0.0) and np.isclose(verts[:, 2].max(), body.height)
        return verts, np.asarray(mesh.faces)
    if body.kind == "box":
        cx, cy = body.center
        sx, sy = body.size
        c, s = math.cos(body.yaw), math.sin(body.yaw)
        local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2
        poly = local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])
        return _extruded_polygon(poly, body.height)
    return _extruded_polygon(np.array(body.footprint, dtype=float), body.height)


def _scene_mesh(scene: Scene, only: int | None = None):
    """One mesh of the whole scene (or of body ``only``) and the label of each face."""
    parts: list[tuple[np.ndarray, np.ndarray, int]] = []
    if only is None:
        parts += [(v, f, 0) for v, f in _shelf_parts(scene.shelf)]
    for b in scene.bodies:
        if only is None or b.id == only:
            v, f = _body_part(b)
            parts.append((v, f, b.id))
    verts, faces, labels = [], [], []
    offset = 0
    for v, f, label in parts:
        verts.append(v)
        faces.append(f + offset)
        labels.append(np.full(len(f), label, dtype=np.int32))
        offset += len(v)
    mesh = trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)
    return mesh, np.concatenate(labels)


def reference_render(scene: Scene, only: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Depth (float64, NaN on a miss) and labels (-1 on a miss) of every pixel."""
    cam = scene.camera
    mesh, labels = _scene_mesh(scene, only)
    rays = cam.ray_directions().reshape(-1, 3)
    origins = np.broadcast_to(cam.position, rays.shape).copy()
    tri = np.asarray(RayMeshIntersector(mesh).intersects_first(origins, rays))
    depth = np.full(len(rays), np.nan)
    seg = np.full(len(rays), -1, dtype=np.int32)
    hit = tri >= 0
    # exact (float64) intersection with the plane of the triangle embree reported
    p0 = mesh.triangles[tri[hit], 0]
    nrm = mesh.face_normals[tri[hit]]
    d = rays[hit]
    lam = np.einsum("ij,ij->i", p0 - origins[hit], nrm) / np.einsum("ij,ij->i", d, nrm)
    points = origins[hit] + lam[:, None] * d
    # camera-frame z of the hit point (the rays are scaled to camera z = 1, so this is lam)
    depth[hit] = (points - cam.position) @ cam.rotation[:, 2]
    seg[hit] = labels[tri[hit]]
    shape = (cam.height, cam.width)
    return depth.reshape(shape), seg.reshape(shape)


# ---------------------------------------------------------------------------------------------
# scenes


def _hand_made() -> Scene:
    """A prism (pentagon), a triangular prism, a tall cylinder and a yawed box target."""
    shelf = Shelf(0.7, 0.5, 0.45)
    bodies = (
        Body(1, "prism", 0.16, footprint=((-0.20, 0.10), (-0.12, 0.08), (-0.08, 0.16),
                                          (-0.14, 0.22), (-0.22, 0.18)), color=(200, 80, 70)),
        Body(2, "prism", 0.09, footprint=((0.05, 0.05), (0.18, 0.07), (0.10, 0.15)),
             color=(70, 110, 200)),
        Body(3, "cylinder", 0.30, center=(0.0, 0.30), radius=0.045, color=(220, 170, 60)),
        Body(4, "box", 0.07, center=(0.20, 0.35), size=(0.09, 0.05), yaw=0.6,
             color=(40, 190, 60)),
    )
    return Scene(shelf, Camera.default(0.7, 0.5, 0.45), bodies, 4).validate()


def _odd_camera() -> Scene:
    """A generated scene seen by a non-square camera with fx != fy and an off-centre axis."""
    base = generate_scene(6, seed=11)
    pose = look_at(np.array([0.08, -0.55, 0.42]), np.array([-0.03, 0.32, 0.02]))
    cam = Camera(200, 150, 170.0, 160.0, 92.3, 81.7, pose)
    return base.with_camera(cam)


CASES = {
    **{f"seed{s}-n{n}": (lambda s=s, n=n: generate_scene(n, seed=s))
       for s, n in [(0, 2), (1, 4), (2, 8), (3, 2), (4, 4), (5, 8)]},
    "jittered-n8": lambda: generate_scene(8, seed=7, camera_jitter=True),
    "hand-made-prism": _hand_made,
    "odd-camera": _odd_camera,
}


# ---------------------------------------------------------------------------------------------
# tests


def _report(mask: np.ndarray, a: np.ndarray, b: np.ndarray, limit: int = 5) -> str:
    vs, us = np.nonzero(mask)
    return "; ".join(f"(u={u}, v={v}): laxray {a[v, u]!r} reference {b[v, u]!r}"
                     for u, v in list(zip(us, vs, strict=True))[:limit])


@pytest.mark.parametrize("name", list(CASES))
def test_matches_reference(name: str) -> None:
    scene = CASES[name]()
    obs = render(scene)
    ref_depth, ref_seg = reference_render(scene)
    depth = obs.depth.astype(np.float64)
    seg = obs.segmentation

    # every pixel sees something in both, or nothing in both
    assert np.array_equal(np.isnan(depth), ref_seg < 0), name

    # segmentation over the pixels either renderer gives to a body
    body = (seg > 0) | (ref_seg > 0)
    assert body.any()
    same = seg == ref_seg
    share = same[body].mean()
    assert share >= AGREE, (f"{name}: segmentation agrees on {share:.4%} of {body.sum()} body "
                            f"pixels; " + _report(body & ~same, seg, ref_seg))

    # depth: within 1 mm wherever both see the same thing ...
    both = same & ~np.isnan(depth)
    err = np.abs(depth - ref_depth)
    bad = both & (err > DEPTH_TOL)
    assert not bad.any(), (f"{name}: {bad.sum()} pixels with the same label differ in depth by "
                           f"up to {err[bad].max() * 1000:.3f} mm; " +
                           _report(bad, depth, ref_depth))
    # ... and on nearly every pixel of the image
    close = (err <= DEPTH_TOL) | (np.isnan(depth) & np.isnan(ref_depth))
    assert close.mean() >= AGREE, f"{name}: depth agrees on {close.mean():.4%} of pixels"

    # the target's modal mask is its segmentation; the amodal mask is the target alone
    assert np.array_equal(obs.target_mask, seg == scene.target_id)
    _, amodal_seg = reference_render(scene, only=scene.target_id)
    amodal = amodal_seg == scene.target_id
    either = amodal | obs.amodal_mask
    assert either.any()
    share = (amodal == obs.amodal_mask)[either].mean()
    assert share >= AGREE, f"{name}: amodal mask agrees on {share:.4%} of its pixels"
    # visible fraction as the reference counts it
    ref_fraction = (ref_seg == scene.target_id).sum() / amodal.sum()
    assert abs(visible_fraction(scene) - ref_fraction) <= 0.01 + 2 * (1 - AGREE)


def test_shelf_alone_matches_reference() -> None:
    """The shelf around a lone, visible target, from a jittered camera."""
    scene = generate_scene(0, seed=3, max_visible=1.0, camera_jitter=True)
    obs = render(scene)
    ref_depth, ref_seg = reference_render(scene)
    shelf = (obs.segmentation == 0) & (ref_seg == 0)
    err = np.abs(obs.depth.astype(np.float64) - ref_depth)[shelf]
    assert shelf.mean() > 0.9
    assert err.max() <= DEPTH_TOL
