"""Speed of FOSS (render, push, scene generation) and of the same scenes in PyBullet.

Run from the repository root::

    python benchmarks/speed_foss.py            # full run
    python benchmarks/speed_foss.py --quick    # a few seconds, fewer repetitions

Every figure is a median over many timed calls, taken after a warm-up that loads (or, on the
first run ever, compiles) the numba kernels. FOSS is compared with PyBullet in DIRECT mode on
the same scenes: PyBullet renders with its CPU TinyRenderer from the same camera pose and
intrinsics and simulates one second (240 steps of 1/240 s) of a push; FOSS renders and makes a
first-order push. See ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata

import numpy as np

from laxray import Camera, Scene, generate_scene, push, render

#: Targets: medians in milliseconds, and the speed-up over PyBullet on render + push.
TARGET_RENDER_MS = 2.0
TARGET_PUSH_MS = 0.2
TARGET_GENERATE_MS = 20.0
TARGET_SPEEDUP = 10.0

N_OCCLUDERS = 8
PUSH_DISTANCE = 0.05  # metres; PyBullet pushes at this speed for one second
BULLET_STEPS = 240    # one simulated second at PyBullet's default 1/240 s step


# ---------------------------------------------------------------------------------------------
# timing


@dataclass(frozen=True)
class Timing:
    """Samples of one measured operation, in seconds."""

    name: str
    samples: np.ndarray

    @property
    def median_ms(self) -> float:
        """Median, milliseconds."""
        return float(np.median(self.samples)) * 1e3

    @property
    def p90_ms(self) -> float:
        """90th percentile, milliseconds."""
        return float(np.percentile(self.samples, 90)) * 1e3

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.samples.size)


def time_calls(name: str, count: int, prepare: Callable[[int], Callable[[], object]]) -> Timing:
    """Time ``count`` calls with ``perf_counter``, garbage collection off while timing.

    Parameters
    ----------
    name : str
        Label of the measurement.
    count : int
        Number of samples.
    prepare : callable
        ``prepare(i)`` returns the call timed as sample ``i``; it runs outside the timed region
        (that is where fresh scene copies are made).

    Returns
    -------
    Timing
    """
    out = np.empty(count)
    gc.collect()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for i in range(count):
            call = prepare(i)
            t0 = time.perf_counter()
            call()
            out[i] = time.perf_counter() - t0
    finally:
        if was_enabled:
            gc.enable()
    return Timing(name, out)


def fresh(scene: Scene) -> Scene:
    """A copy of ``scene`` with nothing cached on it (as a scene fresh out of a push)."""
    return scene.with_bodies(scene.bodies)


# ---------------------------------------------------------------------------------------------
# machine


def cpu_model() -> str:
    """CPU model name from ``/proc/cpuinfo`` (or what :mod:`platform` knows)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines() -> list[str]:
    """Machine, interpreter and library versions, one fact a line."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count() or 0

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    import numba

    return [
        f"cpu: {cpu_model()}",
        f"cores: {os.cpu_count()} logical, {usable} usable by this process",
        f"os: {platform.platform()}",
        f"python: {platform.python_version()} ({platform.python_implementation()})",
        f"numpy: {np.__version__}",
        f"numba: {numba.__version__}",
        f"pybullet: {version('pybullet')}",
        f"laxray: {version('laxray')}",
    ]


# ---------------------------------------------------------------------------------------------
# FOSS workloads


def successful_pushes(scenes: Sequence[Scene]) -> list[tuple[Scene, int, str]]:
    """Every (scene, occluder, direction) whose push of :data:`PUSH_DISTANCE` moves something."""
    found = []
    for scene in scenes:
        for body in scene.occluders:
            for direction in ("left", "right"):
                _, result = push(scene, body.id, direction, PUSH_DISTANCE)
                if not result.refused and result.distance > 0.0:
                    found.append((scene, body.id, direction))
    return found


def first_calls() -> tuple[list[Scene], dict[str, float]]:
    """The first generation, render and push of this process, timed (seconds).

    They load the numba kernels from the on-disk cache, or compile them when there is none.
    Returns the generated scene too, so that nothing is wasted.
    """
    out = {}
    t0 = time.perf_counter()
    scene = generate_scene(N_OCCLUDERS, seed=0)
    out["generate_scene"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    render(scene)
    out["render"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    push(scene, scene.occluders[0].id, "left", PUSH_DISTANCE)
    out["push"] = time.perf_counter() - t0
    return [scene], out


# ---------------------------------------------------------------------------------------------
# PyBullet


def gl_view_matrix(camera: Camera) -> np.ndarray:
    """OpenGL view matrix (world to GL eye: x right, y up, looking down -z) of an OpenCV pose."""
    cv_to_gl = np.diag([1.0, -1.0, -1.0, 1.0])
    return cv_to_gl @ np.asarray(camera.world_to_camera)


def gl_projection_matrix(camera: Camera, near: float, far: float) -> np.ndarray:
    """OpenGL projection matrix of pinhole intrinsics, for PyBullet's TinyRenderer.

    TinyRenderer samples image column ``u`` at window ``x = u`` and image row ``v`` (row 0 at
    the top, as PyBullet returns images) at window ``y = height - 1 - v``; with OpenCV pixel
    centres at integers that gives the principal-point terms below (checked against FOSS's
    depth in :func:`bullet_agreement`).
    """
    w, h = camera.width, camera.height
    return np.array([
        [2 * camera.fx / w, 0.0, 1 - 2 * camera.cx / w, 0.0],
        [0.0, 2 * camera.fy / h, 2 * (camera.cy + 1) / h - 1, 0.0],
        [0.0, 0.0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def _column_major(m: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(m).T.reshape(-1)]


class BulletScene:
    """A FOSS scene rebuilt in a PyBullet DIRECT client: static shelf boxes, dynamic bodies."""

    WALL = 0.02   # shelf wall thickness, metres (outside the interior)
    MASS = 0.2    # kilograms, every body
    NEAR, FAR = 0.01, 5.0

    def __init__(self, scene: Scene) -> None:
        import pybullet as p

        self.p = p
        self.scene = scene
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self._shelf()
        self.uid_to_id: dict[int, int] = {}
        self.id_to_uid: dict[int, int] = {}
        for body in scene.bodies:
            uid = self._body(body)
            self.uid_to_id[uid] = body.id
            self.id_to_uid[body.id] = uid
        cam = scene.camera
        self.view = _column_major(gl_view_matrix(cam))
        self.proj = _column_major(gl_projection_matrix(cam, self.NEAR, self.FAR))
        self.state = p.saveState(physicsClientId=self.client)

    def _static_box(self, lo: Sequence[float], hi: Sequence[float]) -> None:
        p = self.p
        half = [0.5 * (b - a) for a, b in zip(lo, hi, strict=True)]
        centre = [0.5 * (a + b) for a, b in zip(lo, hi, strict=True)]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.75, 0.65, 1],
                                  physicsClientId=self.client)
        p.createMultiBody(0.0, col, vis, centre, physicsClientId=self.client)

    def _shelf(self) -> None:
        s = self.scene.shelf
        w, d, h, t = s.width / 2, s.depth, s.height, self.WALL
        rim = 0.3  # frame around the opening; every front face lies in the plane y = 0
        self._static_box((-w - t, 0, -t), (w + t, d + t, 0))          # floor
        self._static_box((-w - t, 0, h), (w + t, d + t, h + t))       # top
        self._static_box((-w - t, 0, 0), (-w, d, h))                   # left wall
        self._static_box((w, 0, 0), (w + t, d, h))                     # right wall
        self._static_box((-w, d, 0), (w, d + t, h))                    # back
        self._static_box((-w - rim, 0, -rim), (w + rim, t, -t))        # frame: below
        self._static_box((-w - rim, 0, h + t), (w + rim, t, h + rim))  # frame: above
        self._static_box((-w - rim, 0, -t), (-w - t, t, h + t))        # frame: left
        self._static_box((w + t, 0, -t), (w + rim, t, h + t))          # frame: right

    def _body(self, body) -> int:
        p, c = self.p, self.client
        rgba = [v / 255 for v in body.color] + [1.0]
        z = 0.5 * body.height
        orn = [0.0, 0.0, 0.0, 1.0]
        if body.kind == "box":
            half = [0.5 * body.size[0], 0.5 * body.size[1], z]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba,
                                      physicsClientId=c)
            pos = [body.center[0], body.center[1], z]
            orn = p.getQuaternionFromEuler([0.0, 0.0, body.yaw])
        elif body.kind == "cylinder":
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=body.radius,
                                         height=body.height, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=body.radius, length=body.height,
                                      rgbaColor=rgba, physicsClientId=c)
            pos = [body.center[0], body.center[1], z]
        else:  # prism: convex hull of its footprint at the floor and at its height
            cx, cy = body.position
            ring = [[x - cx, y - cy] for x, y in body.footprint]
            verts = [[x, y, -z] for x, y in ring] + [[x, y, z] for x, y in ring]
            col = p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, rgbaColor=rgba,
                                      indices=_prism_indices(len(ring)), physicsClientId=c)
            pos = [cx, cy, z]
        return p.createMultiBody(self.MASS, col, vis, pos, orn, physicsClientId=c)

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Depth (metres along the optical axis) and body-id segmentation from TinyRenderer."""
        p, cam = self.p, self.scene.camera
        _, _, _, zbuf, seg = p.getCameraImage(cam.width, cam.height, self.view, self.proj,
                                              renderer=p.ER_TINY_RENDERER,
                                              physicsClientId=self.client)
        zbuf = np.reshape(zbuf, (cam.height, cam.width))
        n, f = self.NEAR, self.FAR
        depth = f * n / (f - (f - n) * zbuf)
        ids = np.vectorize(lambda u: self.uid_to_id.get(int(u), 0), otypes=[np.int32])
        return depth, ids(np.reshape(seg, (cam.height, cam.width)))

    def render_only(self) -> None:
        """The timed call: one 256 x 256 TinyRenderer frame, as PyBullet returns it."""
        cam = self.scene.camera
        self.p.getCameraImage(cam.width, cam.height, self.view, self.proj,
                              renderer=self.p.ER_TINY_RENDERER, physicsClientId=self.client)

    def reset(self) -> None:
        """Back to the scene as built."""
        self.p.restoreState(self.state, physicsClientId=self.client)

    def simulate_push(self, body_id: int, direction: str) -> None:
        """One simulated second with the body driven sideways at the push speed, as by a blade."""
        p, c = self.p, self.client
        uid = self.id_to_uid[body_id]
        v = [(-1.0 if direction == "left" else 1.0) * PUSH_DISTANCE, 0.0, 0.0]
        for _ in range(BULLET_STEPS):
            p.resetBaseVelocity(uid, linearVelocity=v, physicsClientId=c)
            p.stepSimulation(physicsClientId=c)

    def close(self) -> None:
        """Disconnect the client."""
        self.p.disconnect(physicsClientId=self.client)


def _prism_indices(n: int) -> list[int]:
    idx = []
    for i in range(1, n - 1):
        idx += [0, i + 1, i, n, n + i, n + i + 1]
    for i in range(n):
        j = (i + 1) % n
        idx += [i, j, n + j, i, n + j, n + i]
    return idx


def bullet_agreement(bullet: BulletScene) -> tuple[float, float, float]:
    """How closely PyBullet's frame matches FOSS's: evidence that both hold the same scene.

    Returns
    -------
    labels : float
        Share of body pixels (either renderer) that both give the same body id.
    depth : float
        Share of all pixels whose depths agree within 1 mm.
    gap : float
        Median depth difference on body pixels both label alike, metres.
    """
    obs = render(bullet.scene)
    depth, seg = bullet.render()
    body = (obs.segmentation > 0) | (seg > 0)
    same = body & (obs.segmentation == seg)
    err = np.abs(depth - obs.depth)
    gap = float(np.median(err[same])) if same.any() else math.nan
    return float(same.sum() / max(body.sum(), 1)), float(np.mean(err <= 1e-3)), gap


# ---------------------------------------------------------------------------------------------
# report


def _row(name: str, t: Timing | None, median_ms: float | None = None, target: str = "",
         verdict: str = "") -> str:
    med = t.median_ms if t is not None else median_ms
    p90 = f"{t.p90_ms:9.3f}" if t is not None else f"{'':9s}"
    n = f"{t.n:7d}" if t is not None else f"{'':7s}"
    return f"{name:46s} {med:10.3f} {p90} {n}  {target:10s} {verdict}"


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the report; returns the exit status (0)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed repetitions per FOSS scene/push and generated seeds "
                         "(default 200, 20 with --quick); PyBullet gets a tenth (at least 3)")
    ap.add_argument("--quick", action="store_true", help="fewer scenes and repetitions")
    args = ap.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (20 if args.quick else 200)
    if repeats < 1:
        ap.error("--repeats must be at least 1")
    n_scenes = 3 if args.quick else 8
    bullet_repeats = max(3, repeats // 10)

    print("FOSS speed benchmark")
    print("command: " + shlex.join(getattr(sys, "orig_argv", [sys.executable, *sys.argv])))
    for line in machine_lines():
        print(line)
    print(f"settings: {n_scenes} scenes of {N_OCCLUDERS} occluders (seeds 0..{n_scenes - 1}), "
          f"256 x 256 default camera, {repeats} repeats (PyBullet {bullet_repeats}), "
          f"push distance {PUSH_DISTANCE} m")

    scenes, first = first_calls()
    scenes += [generate_scene(N_OCCLUDERS, seed=s) for s in range(1, n_scenes)]
    print("first calls (numba kernels loaded from the on-disk cache, or compiled without one): "
          + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in first.items()))
    for _ in range(3):  # steady state before timing
        for s in scenes:
            render(fresh(s))

    # --- FOSS -------------------------------------------------------------------------------
    def prep_render(i: int) -> Callable[[], object]:
        s = fresh(scenes[i % len(scenes)])
        return lambda: render(s)

    t_render = time_calls("render", repeats * len(scenes), prep_render)

    rng = np.random.default_rng(0)
    cams = [scenes[0].camera.jittered(rng) for _ in range(repeats)]

    def prep_render_cold(i: int) -> Callable[[], object]:
        s, cam = fresh(scenes[i % len(scenes)]), cams[i]
        return lambda: render(s, cam)

    t_render_cold = time_calls("render, new camera", len(cams), prep_render_cold)

    pushes = successful_pushes(scenes)
    reasons: dict[str, int] = {}
    for s, bid, d in pushes:
        r = push(s, bid, d, PUSH_DISTANCE)[1].stopped_by
        reasons[r] = reasons.get(r, 0) + 1

    def prep_push(i: int) -> Callable[[], object]:
        s, bid, d = pushes[i % len(pushes)]
        s = fresh(s)
        return lambda: push(s, bid, d, PUSH_DISTANCE)

    t_push = time_calls("push", repeats * len(pushes), prep_push)

    def prep_generate(i: int) -> Callable[[], object]:
        return lambda: generate_scene(N_OCCLUDERS, seed=1000 + i)

    t_gen = time_calls("generate", repeats, prep_generate)

    # --- PyBullet ---------------------------------------------------------------------------
    b_render: list[np.ndarray] = []
    b_sim: list[np.ndarray] = []
    b_build: list[float] = []
    agree: list[tuple[float, float, float]] = []
    for s in scenes:
        t0 = time.perf_counter()
        bullet = BulletScene(s)
        b_build.append(time.perf_counter() - t0)
        try:
            agree.append(bullet_agreement(bullet))
            bullet.render_only()  # warm-up
            b_render.append(time_calls("pybullet render", bullet_repeats,
                                       lambda _i, b=bullet: b.render_only).samples)
            jobs = [(bid, d) for sc, bid, d in pushes if sc is s] or [(s.occluders[0].id, "left")]

            def prep_sim(i: int, jobs=jobs, bullet=bullet) -> Callable[[], object]:
                bullet.reset()
                bid, d = jobs[i % len(jobs)]
                return lambda: bullet.simulate_push(bid, d)

            b_sim.append(time_calls("pybullet sim", max(bullet_repeats, len(jobs)),
                                    prep_sim).samples)
        finally:
            bullet.close()
    t_b_render = Timing("pybullet render", np.concatenate(b_render))
    t_b_sim = Timing("pybullet 1 s", np.concatenate(b_sim))
    t_b_build = Timing("pybullet build", np.array(b_build))

    foss = t_render.median_ms + t_push.median_ms
    bullet_total = t_b_render.median_ms + t_b_sim.median_ms
    speedup = bullet_total / foss

    print(f"pushes: {len(pushes)} distinct successful pushes over {n_scenes} scenes, "
          + ", ".join(f"{k} {v}" for k, v in sorted(reasons.items())))
    print("PyBullet scene check, TinyRenderer frame vs FOSS per scene: body pixels labelled "
          "alike " + ", ".join(f"{a:.1%}" for a, _, _ in agree)
          + "; pixels with depth within 1 mm " + ", ".join(f"{d:.1%}" for _, d, _ in agree)
          + "; median depth gap on body pixels " + ", ".join(f"{g * 1e3:.2f}" for *_, g in agree)
          + " mm")
    print()
    print(f"{'measurement':46s} {'median ms':>10s} {'p90 ms':>9s} {'samples':>7s}  "
          f"{'target':10s} result")
    print("-" * 96)
    print(_row("FOSS render (8 occluders, 256x256)", t_render, target="<= 2 ms",
               verdict=_verdict(t_render.median_ms <= TARGET_RENDER_MS)))
    print(_row("FOSS render, new camera (background uncached)", t_render_cold))
    print(_row("FOSS push (successful, 5 cm)", t_push, target="<= 0.2 ms",
               verdict=_verdict(t_push.median_ms <= TARGET_PUSH_MS)))
    print(_row("FOSS generate_scene(8, seed)", t_gen, target="<= 20 ms",
               verdict=_verdict(t_gen.median_ms <= TARGET_GENERATE_MS)))
    print(_row("PyBullet getCameraImage (TinyRenderer)", t_b_render))
    print(_row("PyBullet 240 x stepSimulation (1 s push)", t_b_sim))
    print(_row("PyBullet scene build (not in the ratio)", t_b_build))
    print(_row("FOSS render + push", None, foss))
    print(_row("PyBullet render + 1 s simulation", None, bullet_total))
    print(f"{'speed-up, PyBullet / FOSS (render + push)':46s} {speedup:9.1f}x {'':9s} {'':7s}  "
          f"{'>= 10x':10s} {_verdict(speedup >= TARGET_SPEEDUP)}")
    print("-" * 96)
    ok = (t_render.median_ms <= TARGET_RENDER_MS and t_push.median_ms <= TARGET_PUSH_MS
          and t_gen.median_ms <= TARGET_GENERATE_MS and speedup >= TARGET_SPEEDUP)
    print("all targets met" if ok else "some targets missed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
