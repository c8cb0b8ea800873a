"""Fidelity of FOSS: the same pushes in FOSS and in the MuJoCo world, by kind of push.

Run from the repository root (needs MuJoCo: ``pip install -e '.[mujoco]'``)::

    python benchmarks/fidelity_mujoco.py                   # 300 scenes, 60 lone bodies a kind
    python benchmarks/fidelity_mujoco.py --scenes 20 --lone 8        # quicker
    python benchmarks/fidelity_mujoco.py --figure fidelity.png       # and the picture

Every push starts from a fresh ``reset`` of both worlds (:class:`~laxray.sim.world.FossWorld`
and :class:`~laxray.sim.mujoco.MujocoWorld` at its defaults, friction 0.3) and is executed as
the blade's path (:func:`laxray.motion.blade_path`, mid-height 0.025 m). Two sets of pushes:

* **scene**: the pushes a policy chooses from, taken as ``benchmarks/speed_mujoco.py`` takes
  them: every feasible push of a seen occluder, left and right
  (:func:`laxray.policy.actions.candidates` on the first frame), on 8-occluder scenes (even
  seeds the paper's occluders, odd seeds the held-out set with prisms). Each push is put in the
  first group that fits: *near the target* (FOSS stops it at the target, or a body FOSS moves
  ends within 2 cm of it); *stopped by a wall* (in FOSS); *blade meets another body* (FOSS moves
  a body that the blade's plate itself sweeps: the plate runs from the open front to its tip,
  so a push also sweeps what stands in front of the pushed body); *chain* (FOSS moves more
  than the pushed body: bodies the pushed one meets in the push direction); else by the pushed
  body's kind: *box, axis-aligned* (yaw within 3 degrees of a multiple of 90), *box, yawed*,
  *cylinder*, *prism*.
* **lone**: one body of each kind alone on the shelf (the target in a back corner, out of the
  way), drawn from the generator's distributions (paper and held-out in turn), pushed 0.05 to
  0.30 m left or right from 5 mm beside it, three times, the same body, start x and distance:
  with the blade's tip at 1/3 of the body's depth (short of its centre), at its centre's depth
  (the policies' default, :func:`laxray.sim.physics.default_start`), and inserted deeper, the
  tip at 3/4 of its depth.

Per group: *tip contact* (share of pushes whose blade meets the body with its tip: the body's
centre, its vertex mean, is deeper than the blade's tip by more than a tenth of the body's
half-depth); *same bodies move* (the moved sets agree: FOSS's bodies that moved >= 5 mm,
MuJoCo's that moved >= 5 mm or turned >= 2 degrees); the pushed body's final position, MuJoCo
against FOSS: *short* (how much less far MuJoCo moved it along the push than FOSS, mm; negative:
farther) and *error* (the distance between the two final positions, mm), median / 90th
percentile; *left behind* (MuJoCo moved it less than half as far as FOSS); *drift* (|y change|
in MuJoCo, mm) and *turn* (|yaw change| in MuJoCo, degrees), median / p90; *target >= 1 cm*
(share of pushes that moved the target that far; FOSS never moves it); *toppled* (pushes after
which a body no longer stands); *stop agrees* (both completed, or FOSS stopped by a wall or the
target and MuJoCo's blade by its force limit). A second table takes the single-body pushes
(lone, and scene pushes of one body) by where the blade meets the body: the tip past the
centre (deeper by > 0.1 half-depth), at the centre (within 0.1), short of it by 0.1 to 0.25
half-depth, or by more (for a round body: a contact normal more than 14 degrees off the push,
outside the blade's friction cone, atan 0.25).

Pushes FOSS refuses (a hidden body in the blade's way in) are left out and counted.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from collections import Counter
from dataclasses import dataclass

import numpy as np
from speed_search import machine

MID = 0.025            # the blade's mid-height (FOSS's blade: 0.01 to 0.04 m)
CLEARANCE = 0.005      # blade to body at the start, as the policies' candidates keep it
TARGET_MOVED = 0.01    # the target counts as disturbed from this shift, metres
NEAR_TARGET = 0.02     # a push is near the target when a moved body ends this close to it
LEFT_BEHIND = 0.5      # MuJoCo moved the pushed body less than this share of FOSS's move
TIP = 0.1              # tip contact: the centre deeper than the tip by this share of the
                       # body's half-depth (a round body's contact normal ~6 deg off the push)
SLIP = 0.25            # ... and beyond the blade's friction cone for a round body (sin 14 deg)
AXIS_TOL = math.radians(3.0)
KINDS = ("box, axis-aligned", "box, yawed", "cylinder", "prism")
SCENE_GROUPS = ("near the target", "stopped by a wall", "blade meets another body", "chain")


@dataclass
class Sample:
    """One push in both worlds."""

    source: str          # "scene" or "lone"
    group: str
    kind: str
    body: int
    scene: object        # the scene before (laxray.Scene)
    path: object         # laxray.motion.BladePath
    foss_after: object
    mj_after: object
    foss: object         # Outcome
    mj: object           # Outcome
    offset: float        # (body centre y - blade tip y) / the body's half-depth
    pair: int = -1       # lone bodies: the index shared by the three insertion depths
    depth: str = ""      # lone bodies: "1/3", "centre" or "3/4"
    # measured
    same_moved: bool = False
    progress_foss: float = 0.0
    progress_mj: float = 0.0
    error: float = 0.0
    drift: float = 0.0
    turn: float = 0.0
    stop_agrees: bool = False

    @property
    def tip(self) -> bool:
        return self.offset > TIP

    @property
    def short(self) -> float:
        return self.progress_foss - self.progress_mj

    @property
    def left_behind(self) -> bool:
        return self.progress_foss >= 0.01 and self.progress_mj < LEFT_BEHIND * self.progress_foss

    @property
    def disturbed(self) -> bool:
        return self.mj.target_shift >= TARGET_MOVED


def kind_of(body) -> str:
    """The kind label of a body."""
    if body.kind == "box":
        a = body.yaw % (math.pi / 2)
        return KINDS[0] if min(a, math.pi / 2 - a) <= AXIS_TOL else KINDS[1]
    return body.kind


def run_push(foss, world, scene, path, seed: int):
    """The same path in both worlds from the scene: (FOSS outcome, its scene after, MuJoCo
    outcome, MuJoCo's scene before the push (settled), MuJoCo's scene after)."""
    foss.reset(scene)
    f = foss.execute(path)
    world.reset(scene, seed=seed)
    mj_before = world.current_scene()
    m = world.execute(path)
    return f, foss.scene, m, mj_before, world.current_scene()


def measure(s: Sample, mj_before) -> Sample:
    """Fill in the sample's figures."""
    from laxray.sim.mujoco.world import MOVED_SHIFT

    sign = s.path.sign
    i = s.body
    x0, _ = s.scene.body(i).position
    xm0, ym0 = mj_before.body(i).position
    xf, yf = s.foss_after.body(i).position
    xm, ym = s.mj_after.body(i).position
    s.progress_foss = sign * (xf - x0)
    s.progress_mj = sign * (xm - xm0)
    s.error = math.hypot(xm - xf, ym - yf)
    s.drift = abs(ym - ym0)
    s.turn = abs(math.degrees(s.mj.turn.get(i, 0.0)))
    foss_moved = {k for k in s.foss.moved if s.foss.shift.get(k, 0.0) >= MOVED_SHIFT}
    s.same_moved = foss_moved == set(s.mj.moved)
    f, m = s.foss.stopped_by, s.mj.stopped_by
    s.stop_agrees = (f == m) or (f in ("wall", "target") and m == "force")
    return s


def centre_offset(scene, body_id: int, tip_y: float) -> float:
    """How much deeper the body's centre is than the blade's tip, in half-depths of the body
    (> 0: the blade's face ends short of the centre and meets the body with its tip)."""
    shape = scene.body(body_id).shape
    _, y0, _, y1 = shape.bounds
    return (float(shape.centroid[1]) - tip_y) / (0.5 * (y1 - y0))


def blade_meets(scene, path, travelled: float) -> list[int]:
    """Bodies the blade itself sweeps over by more than 1 mm in FOSS (its plate runs from the
    open front to the tip, so a push also sweeps whatever stands between the front and the
    tip's depth)."""
    from laxray.geometry import Footprint
    from laxray.sim.physics import Blade

    blade = Blade()
    (x, tip), t = path.start, blade.thickness / 2
    xe = x + path.sign * travelled
    a, b = min(x, xe) - t, max(x, xe) + t
    swept = Footprint(np.array([[a, -blade.reach], [b, -blade.reach], [b, tip], [a, tip]]))
    return [k.id for k in scene.bodies if k.height > blade.z and swept.gap(k.shape) < -1e-3]


def scene_group(scene, body, path, f, foss_after) -> str:
    """The group of a push from a generated scene (the first that fits)."""
    from laxray.sim.mujoco.world import MOVED_SHIFT

    moved = [k for k in f.moved if f.shift.get(k, 0.0) >= MOVED_SHIFT]
    target = foss_after.target.shape
    if f.stopped_by == "target" or any(
            foss_after.body(k).shape.gap(target) < NEAR_TARGET for k in f.moved):
        return "near the target"
    if f.stopped_by == "wall":
        return "stopped by a wall"
    if set(moved) & (set(blade_meets(scene, path, f.distance)) - {body.id}):
        return "blade meets another body"
    if len(moved) > 1:
        return "chain"
    return kind_of(body)


def scene_pushes(args, foss, world, refused: Counter) -> list[Sample]:
    """Every candidate push of the first frame of each generated scene."""
    from laxray.motion import blade_path
    from laxray.policy.actions import candidates
    from laxray.render import render
    from laxray.sim.generate import HELD_OUT_OCCLUDERS, generate_scene

    out = []
    for k in range(args.scenes):
        seed = args.seed + k
        scene = generate_scene(8, seed=seed, occluders=HELD_OUT_OCCLUDERS if seed % 2 else None)
        for a in candidates(render(scene)):
            path = blade_path(a.start, a.direction, a.distance, mid_height=MID)
            f, fa, m, mb, ma = run_push(foss, world, scene, path, seed)
            if f.refused:
                refused["scene"] += 1
                continue
            body = scene.body(a.label)
            group = scene_group(scene, body, path, f, fa)
            s = Sample("scene", group, kind_of(body), a.label, scene, path, fa, ma, f, m,
                       centre_offset(scene, a.label, a.start[1]))
            out.append(measure(s, mb))
    return out


def lone_body(kind: str, rng: np.random.Generator, held_out: bool):
    """A body of ``kind`` at the origin, from the generator's distributions."""
    from laxray import Body
    from laxray.sim.generate import HELD_OUT_OCCLUDERS, PAPER_OCCLUDERS

    spec = HELD_OUT_OCCLUDERS if held_out or kind == "prism" else PAPER_OCCLUDERS
    if kind.startswith("box"):
        side = rng.uniform(*spec.cuboid_side)
        h = spec.cuboid_height[0] if spec.cuboid_height[0] == spec.cuboid_height[1] \
            else rng.uniform(*spec.cuboid_height)
        yaw = 0.0 if kind == KINDS[0] else float(rng.uniform(math.radians(10), math.radians(80)))
        return Body(1, "box", float(h), center=(0.0, 0.0), size=(float(side), float(side)),
                    yaw=yaw, color=(200, 80, 70))
    if kind == "cylinder":
        return Body(1, "cylinder", float(rng.uniform(*spec.cylinder_height)), center=(0.0, 0.0),
                    radius=float(rng.uniform(*spec.cylinder_radius)), color=(70, 110, 200))
    n = int(rng.integers(spec.prism_vertices[0], spec.prism_vertices[1] + 1))
    r = rng.uniform(*spec.prism_radius)
    step = 2 * math.pi / n
    ang = rng.uniform(0, 2 * math.pi) + step * (np.arange(n) + rng.uniform(-0.3, 0.3, n))
    pts = tuple((float(r * math.cos(t)), float(r * math.sin(t))) for t in np.sort(ang))
    return Body(1, "prism", float(rng.uniform(*spec.prism_height)), footprint=pts,
                color=(220, 170, 60))


DEPTHS = ("1/3", "centre", "3/4")


def lone_pushes(args, foss, world, refused: Counter) -> list[Sample]:
    """Lone bodies of each kind, each pushed with the blade's tip at 1/3 of the body's depth,
    at its centre's depth and at 3/4 of its depth (the same body, start x and distance)."""
    from laxray import Body, Camera, Scene, Shelf
    from laxray.motion import blade_path
    from laxray.scene import TARGET_COLOR

    shelf = Shelf()
    hw = shelf.width / 2
    cam = Camera.default(shelf.width, shelf.depth, shelf.height)
    rng = np.random.default_rng(args.seed + 1_000_000)
    t2 = 0.005
    out = []
    pair = 0
    for kind in KINDS:
        for i in range(args.lone):
            body = lone_body(kind, rng, held_out=bool(i % 2))
            direction = "right" if rng.random() < 0.5 else "left"
            sign = 1.0 if direction == "right" else -1.0
            distance = float(rng.uniform(0.05, 0.30))
            bx0, _, bx1, _ = body.shape.bounds
            half = max(-bx0, bx1)
            # pushed right: room for the blade on its left and for the push before the right
            # wall (2 cm to spare); the target in the back corner behind the push
            lo, hi = -hw + half + 0.025, hw - 0.02 - half - distance
            x = sign * float(rng.uniform(lo, max(lo, hi)))
            y = float(rng.uniform(0.10, 0.38))
            body = body.translated(x, y)
            target = Body(2, "box", 0.07, center=(-sign * 0.22, 0.52), size=(0.07, 0.07),
                          color=TARGET_COLOR)
            scene = Scene(shelf, cam, (body, target), 2).validate()
            x0, y0, x1, y1 = body.shape.bounds
            xs = x0 - CLEARANCE - t2 if direction == "right" else x1 + CLEARANCE + t2
            tips = {"1/3": y0 + (y1 - y0) / 3, "centre": float(body.shape.centroid[1]),
                    "3/4": y0 + 0.75 * (y1 - y0)}
            for depth in DEPTHS:
                path = blade_path((xs, tips[depth]), direction, distance, mid_height=MID)
                f, fa, m, mb, ma = run_push(foss, world, scene, path, args.seed + pair)
                if f.refused:
                    refused["lone"] += 1
                    continue
                s = Sample("lone", f"{kind}, tip at {depth} depth", kind, 1, scene, path, fa,
                           ma, f, m, centre_offset(scene, 1, tips[depth]), pair, depth)
                out.append(measure(s, mb))
            pair += 1
    return out


# -- the table ---------------------------------------------------------------------------------

def _pair(v, scale: float = 1.0, fmt: str = "{:.0f}") -> str:
    if not len(v):
        return "-"
    a = np.asarray(v, float) * scale
    return f"{fmt.format(np.median(a))} / {fmt.format(np.percentile(a, 90))}"


def _share(flags) -> str:
    return f"{100 * np.mean(flags):.0f} %" if len(flags) else "-"


def row(name: str, ss: list[Sample]) -> str:
    return (f"| {name} | {len(ss)} | {_share([s.tip for s in ss])} | "
            f"{_share([s.same_moved for s in ss])} | "
            f"{_pair([s.short for s in ss], 1e3)} | {_pair([s.error for s in ss], 1e3)} | "
            f"{_share([s.left_behind for s in ss])} | {_pair([s.drift for s in ss], 1e3)} | "
            f"{_pair([s.turn for s in ss], fmt='{:.1f}')} | "
            f"{_share([s.disturbed for s in ss])} | {sum(bool(s.mj.toppled) for s in ss)} | "
            f"{_share([s.stop_agrees for s in ss])} |")


HEADER = ("| group | pushes | tip contact | same bodies move | short, mm | error, mm | "
          "left behind | drift y, mm | turn, deg | target >= 1 cm | toppled | stop agrees |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|")


def table(samples: list[Sample]) -> list[str]:
    lines = [HEADER]
    for kind in KINDS:
        for depth in DEPTHS:
            ss = [s for s in samples if s.source == "lone" and s.kind == kind
                  and s.depth == depth]
            if ss:
                lines.append(row(f"lone {kind}, tip at {depth} depth", ss))
    for group in KINDS + SCENE_GROUPS:
        ss = [s for s in samples if s.source == "scene" and s.group == group]
        if ss:
            lines.append(row(f"scene: {group}", ss))
    scene = [s for s in samples if s.source == "scene"]
    if scene:
        lines.append(row("scene: all", scene))
    return lines


CONTACT = (("tip past the centre", -math.inf, -TIP),
           ("tip at the centre", -TIP, TIP),
           ("tip contact, centre deeper", TIP, SLIP),
           ("tip contact, centre much deeper", SLIP, math.inf))


def contact_table(samples: list[Sample]) -> list[str]:
    """Single-body pushes (lone, and scene pushes that FOSS says move one body) by where the
    blade meets the body."""
    lines = ["| pushed body | blade meets it | pushes | left behind | short, mm | "
             "short, % of FOSS's move | drift y, mm | turn, deg |",
             "|---|---|---|---|---|---|---|---|"]
    single = [s for s in samples if s.source == "lone" or s.group in KINDS]
    for kind in KINDS:
        for name, lo, hi in CONTACT:
            ss = [s for s in single if s.kind == kind and lo < s.offset <= hi]
            if ss:
                rel = [s.short / s.progress_foss for s in ss if s.progress_foss >= 0.01]
                lines.append(f"| {kind} | {name} | {len(ss)} | "
                             f"{_share([s.left_behind for s in ss])} | "
                             f"{_pair([s.short for s in ss], 1e3)} | {_pair(rel, 100)} | "
                             f"{_pair([s.drift for s in ss], 1e3)} | "
                             f"{_pair([s.turn for s in ss], fmt='{:.1f}')} |")
    return lines


# -- the picture -------------------------------------------------------------------------------

def _median_case(ss: list[Sample], key) -> Sample | None:
    if not ss:
        return None
    v = np.array([key(s) for s in ss])
    return ss[int(np.argmin(np.abs(v - np.median(v))))]


def pick_cases(samples: list[Sample]) -> list[tuple[str, Sample]]:
    """A few typical cases: the median one of a group by the figure that group is about."""
    cases = []
    lone = [s for s in samples if s.source == "lone"]
    for kind, depth, key, name in (("cylinder", "1/3", lambda s: s.short, "lone cylinder"),
                                   (KINDS[1], "centre", lambda s: s.turn, "lone yawed box")):
        c = _median_case([s for s in lone if s.kind == kind and s.depth == depth], key)
        if c is None:
            continue
        for d in DEPTHS if kind == "cylinder" else ("centre", "3/4"):
            same = [s for s in lone if s.pair == c.pair and s.depth == d]
            if same:
                cases.append((f"{name}, tip at {d} depth", same[0]))
    for group, key in (("chain", lambda s: s.error), ("stopped by a wall", lambda s: s.error),
                       ("near the target", lambda s: s.mj.target_shift)):
        c = _median_case([s for s in samples if s.source == "scene" and s.group == group], key)
        if c is not None:
            cases.append((f"scene push: {group}", c))
    return cases


def _patch(body, **style):
    from matplotlib.patches import Circle, Polygon

    shape = body.shape
    if body.kind == "cylinder":
        return Circle(tuple(shape.vertices[0]), shape.radius, **style)
    return Polygon(shape.vertices, closed=True, **style)


def draw_case(ax, title: str, s: Sample) -> None:
    """Top-down: the scene before (filled), FOSS's bodies after (dashed), MuJoCo's (solid)."""
    from matplotlib.patches import FancyArrowPatch

    from laxray.viz.figures import topdown

    topdown(ax, s.scene, camera=False, labels=False, title=None)
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    for p in ax.patches[1:]:
        p.set_alpha(0.35)
    for t in list(ax.texts):  # "open front", far outside a zoomed view
        t.remove()
    ids = {k for k in s.foss.moved if s.foss.shift[k] >= 1e-3} | set(s.mj.moved) | {s.body}
    pts = []
    for i in ids:
        for sc in (s.scene, s.foss_after, s.mj_after):
            x0, y0, x1, y1 = sc.body(i).shape.bounds
            pts += [(x0, y0), (x1, y1)]
        ax.add_patch(_patch(s.foss_after.body(i), fill=False, ls="--", lw=1.4,
                            edgecolor="black", zorder=7))
        ax.add_patch(_patch(s.mj_after.body(i), fill=False, lw=2.0, edgecolor="red", zorder=6))
    if s.mj.target_shift >= 1e-3 or s.group == "near the target":
        t = s.scene.target_id
        ax.add_patch(_patch(s.mj_after.body(t), fill=False, lw=2.0, edgecolor="red", zorder=6))
        x0, y0, x1, y1 = s.scene.body(t).shape.bounds
        pts += [(x0, y0), (x1, y1)]
    (bx, by), sign = s.path.start, s.path.sign
    end = bx + sign * s.path.distance
    ax.add_patch(FancyArrowPatch((bx, by), (end, by), arrowstyle="-|>", mutation_scale=10,
                                 lw=1.4, color="0.1", zorder=8))
    ax.plot([bx, bx], [-0.02, by], color="0.1", lw=2.5, zorder=8)  # the blade at its start
    pts += [(bx, by), (end, by)]
    pts = np.array(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, half = (lo + hi) / 2, max(hi - lo) / 2 + 0.025
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    ax.tick_params(labelsize=6)
    i = s.body
    ax.set_title(f"{title}\nbody {i} moved: FOSS {s.progress_foss * 100:.1f} cm, MuJoCo "
                 f"{s.progress_mj * 100:.1f} cm\nMuJoCo: turn {s.turn:.0f} deg, drift "
                 f"{s.drift * 100:.1f} cm"
                 + (f", target {s.mj.target_shift * 100:.1f} cm" if s.mj.target_shift >= 1e-3
                    else ""), fontsize=7)


def figure(samples: list[Sample], path: str) -> str:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from laxray.viz.figures import save_figure

    cases = pick_cases(samples)
    cols = 4
    rows = max(1, math.ceil(len(cases) / cols))
    fig = Figure(figsize=(3.0 * cols, 3.3 * rows + 0.5), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (title, s) in zip(axes, cases, strict=False):
        draw_case(ax, title, s)
    for ax in axes[len(cases):]:
        ax.set_axis_off()
    fig.legend(handles=[Line2D([], [], color="0.5", lw=6, alpha=0.5, label="before"),
                        Line2D([], [], color="black", ls="--", lw=1.6, label="FOSS after"),
                        Line2D([], [], color="red", lw=1.8, label="MuJoCo after"),
                        Line2D([], [], color="0.1", lw=2.5, label="blade and its push")],
               loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle("The same pushes in FOSS and MuJoCo (friction 0.3), seen from above",
                 fontsize=10)
    return str(save_figure(fig, path))


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and print its tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=300, help="8-occluder scenes (default 300)")
    ap.add_argument("--lone", type=int, default=60,
                    help="lone bodies of each kind, each pushed 3 times (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="first scene seed (default 0)")
    ap.add_argument("--figure", default=None, help="write the picture to this path")
    args = ap.parse_args(argv)
    os.environ.setdefault("LP_NUM_THREADS", "1")  # Mesa llvmpipe's threads, if it renders

    from laxray.sim.mujoco import MujocoWorld
    from laxray.sim.mujoco.world import MOVED_SHIFT
    from laxray.sim.world import FossWorld

    world, foss = MujocoWorld(), FossWorld()
    import mujoco

    print(f"machine: {machine()}, mujoco {mujoco.__version__}, MUJOCO_GL="
          f"{os.environ.get('MUJOCO_GL')}")
    print(f"command: python {shlex.join(sys.argv)}")
    p = world.params
    print(f"world: friction {p.friction}, blade friction {p.blade_friction}, density "
          f"{p.density} kg/m^3, blade speed {p.speed} m/s, force limit {p.force_limit} N, "
          f"timestep {p.timestep * 1e3:.1f} ms")
    refused: Counter[str] = Counter()
    samples = lone_pushes(args, foss, world, refused) + scene_pushes(args, foss, world, refused)
    world.close()
    scene = [s for s in samples if s.source == "scene"]
    print(f"pushes: {len(samples)}: {len(samples) - len(scene)} of {args.lone} lone bodies of "
          f"each kind (each {len(DEPTHS)} times), {len(scene)} from {args.scenes} 8-occluder "
          f"scenes (seeds {args.seed}..{args.seed + args.scenes - 1}); FOSS refused "
          f"{refused['scene']} scene and {refused['lone']} lone pushes (left out)")
    ends = Counter((s.foss.stopped_by, s.mj.stopped_by) for s in samples)
    print("ended (FOSS -> MuJoCo): " + ", ".join(f"{a} -> {b} {n}"
                                                  for (a, b), n in sorted(ends.items())))
    print()
    print("\n".join(table(samples)))
    print()
    print("\n".join(contact_table(samples)))
    # what the plate sweeps over the whole planned push (the policies check only its way in)
    swept = [set(blade_meets(s.scene, s.path, s.path.distance)) - {s.body} for s in scene]
    target = sum(s.scene.target_id in k for s, k in zip(scene, swept, strict=True))
    print(f"\nthe blade's plate, over the planned push, sweeps another body (> 1 mm) in "
          f"{sum(bool(k) for k in swept)} of {len(scene)} scene pushes, the target in {target}; "
          f"the group 'blade meets another body' is those where FOSS moves such a body >= 5 mm "
          f"(and neither the target nor a wall stops the push)")
    for group in ("blade meets another body", "chain"):
        ss = [s for s in scene if s.group == group]
        members = [(s, k) for s in ss for k in s.foss.moved
                   if k != s.body and s.foss.shift[k] >= MOVED_SHIFT]
        if members:
            err = [math.hypot(*np.subtract(s.mj_after.body(k).position,
                                           s.foss_after.body(k).position)) for s, k in members]
            lost = sum(k not in s.mj.moved for s, k in members)
            print(f"\n{group}: FOSS moves {len(members)} bodies besides the pushed ones; MuJoCo "
                  f"left {lost} of them where they stood; their position error "
                  f"{_pair(err, 1e3)} mm (median / p90)", end="")
    print()
    if args.figure:
        print(f"figure: {figure(samples, args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
