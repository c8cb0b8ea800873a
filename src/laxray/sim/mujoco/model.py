"""A shelf scene as an MJCF model: the shelf, free bodies, the blade, the camera.

Frames and units: MuJoCo's world frame is the shelf frame (x right across the shelf, y into it,
z up, origin on the floor at the middle of the open front edge), metres, kilograms, seconds.

What is modelled
----------------
- The shelf is static. For contact it is a floor plane at z = 0 (so that boxes, cylinders and
  prisms get their dedicated multi-point floor contacts; it extends in front of the open face,
  where no push takes a body) and box slabs 5 cm thick outside the interior: both side walls,
  the back and the top. For the camera it is what FOSS renders (:mod:`laxray.render`): the
  inner faces of floor, walls, back and top, and a frame around the opening whose front face
  lies in the plane y = 0 and reaches far beyond the field of view. The two sets are separate
  geoms (collision geoms are never drawn, drawn geoms never collide).
- Every body is a free rigid body of uniform density: a box, an exact cylinder, or a prism as
  the convex mesh of its footprint extruded to its height. It starts standing on the floor.
- Contacts: elliptic friction cones, sliding friction ``friction`` (between bodies and between a
  body and the shelf) and ``blade_friction`` (blade-body: the blade geom has the higher contact
  priority, so its friction applies), small torsional and rolling friction (``condim`` 6), and
  stiff constraints (``solref`` time constant ``contact_time``, impedance 0.95-0.99).
- The blade is FOSS's plate (:class:`laxray.sim.physics.Blade`): thickness along x, height,
  lower edge above the floor, running along -y from its tip for the shelf's depth plus 0.2 m.
  It hangs from the world on two slide joints (x and y; its height is fixed) driven by position
  servos with a force cap, and carries a net contact force sensor (the wrist force sensor).
- A probe box on a mocap body, which never collides, measures distances from the volume the
  blade is about to sweep to every other geom (:func:`mujoco.mj_geomDistance`).

What is not: deformation, air drag, the arm behind the blade (the blade is a point-mass-like
slider), bodies falling off the front edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...render import FRAME_COLOR, SHELF_COLOR
from ...scene import Body, Scene
from ..physics import Blade
from .params import MujocoParams

#: Geom groups: what each render pass draws.
GROUP_SHELF, GROUP_OCCLUDER, GROUP_TARGET, GROUP_BLADE, GROUP_PROBE, GROUP_COLLISION = range(6)
#: Thickness of the collision slabs of the shelf, metres.
WALL = 0.05
#: Thickness of the drawn slabs (only their inner faces are seen), metres.
SLAB = 0.02
#: How far the drawn frame reaches beyond the opening, metres (beyond any field of view).
RIM = 20.0
#: Near and far clipping planes of the camera, metres.
ZNEAR, ZFAR = 0.01, 50.0
#: How far the blade runs out beyond the shelf's depth, metres.
BLADE_OVERHANG = 0.2


@dataclass(frozen=True)
class Layout:
    """Where the scene's parts are in the compiled model.

    Attributes
    ----------
    body_ids : tuple of int
        Scene body ids, in scene order.
    mj_bodies : tuple of int
        MuJoCo body index of each scene body.
    mj_geoms : tuple of int
        MuJoCo geom index of each scene body.
    qpos_adr, dof_adr : tuple of int
        Address of each body's free joint in ``qpos`` (7 numbers) and ``qvel`` (6).
    origins : numpy.ndarray
        ``(n, 2)`` planar origin of each body's frame at the start (box and cylinder centre,
        prism vertex mean).
    blade_body, blade_geom, probe_body, probe_geom : int
        MuJoCo indices of the blade and the probe.
    blade_qpos, blade_dof : tuple of int
        ``qpos`` and ``qvel`` addresses of the blade's x and y slides.
    blade_length : float
        Length of the blade along y, metres.
    camera : int
        The scene camera's index.
    shelf_geoms : tuple of int
        Collision geoms of the shelf (floor plane, walls, back, top).
    """

    body_ids: tuple[int, ...]
    mj_bodies: tuple[int, ...]
    mj_geoms: tuple[int, ...]
    qpos_adr: tuple[int, ...]
    dof_adr: tuple[int, ...]
    origins: np.ndarray
    blade_body: int
    blade_geom: int
    probe_body: int
    probe_geom: int
    blade_qpos: tuple[int, int]
    blade_dof: tuple[int, int]
    blade_length: float
    camera: int
    shelf_geoms: tuple[int, ...]

    def index(self, body_id: int) -> int:
        """Position of a scene body id in this layout."""
        return self.body_ids.index(body_id)


def _f(*values: float) -> str:
    return " ".join(f"{float(v):.17g}" for v in values)


def _rgba(color: tuple[int, int, int]) -> str:
    return _f(*(c / 255.0 for c in color), 1.0)


def _box(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float],
         attrs: str) -> str:
    centre = [(a + b) / 2 for a, b in zip(lo, hi, strict=True)]
    half = [(b - a) / 2 for a, b in zip(lo, hi, strict=True)]
    return f'<geom name="{name}" type="box" pos="{_f(*centre)}" size="{_f(*half)}" {attrs}/>'


def _shelf_geoms(scene: Scene) -> list[str]:
    s = scene.shelf
    w, d, h = s.width / 2, s.depth, s.height
    seen = f'class="visual" rgba="{_rgba(SHELF_COLOR)}"'
    frame = f'class="visual" rgba="{_rgba(FRAME_COLOR)}"'
    t, r = SLAB, RIM
    out = [
        # drawn: the frame (front face in the plane y = 0, a hole exactly the opening) ...
        _box("frame_below", (-w - r, 0, -r), (w + r, t, 0), frame),
        _box("frame_above", (-w - r, 0, h), (w + r, t, h + r), frame),
        _box("frame_left", (-w - r, 0, 0), (-w, t, h), frame),
        _box("frame_right", (w, 0, 0), (w + r, t, h), frame),
        # ... and the inside, behind it
        _box("floor_seen", (-w, t, -t), (w, d, 0), seen),
        _box("top_seen", (-w, t, h), (w, d, h + t), seen),
        _box("left_seen", (-w - t, t, 0), (-w, d, h), seen),
        _box("right_seen", (w, t, 0), (w + t, d, h), seen),
        _box("back_seen", (-w - t, d, -t), (w + t, d + t, h + t), seen),
    ]
    wall = 'class="wall"'
    tw = WALL
    out += [
        f'<geom name="floor" type="plane" pos="{_f(0, d / 2, 0)}" size="{_f(w, d / 2, 0.1)}" '
        f'{wall}/>',
        _box("left_wall", (-w - tw, -tw, -tw), (-w, d + tw, h + tw), wall),
        _box("right_wall", (w, -tw, -tw), (w + tw, d + tw, h + tw), wall),
        _box("back_wall", (-w, d, -tw), (w, d + tw, h + tw), wall),
        _box("top_wall", (-w, -tw, h), (w, d, h + tw), wall),
    ]
    return out


def _body_xml(body: Body, target: bool, density: float,
              sleep: bool) -> tuple[str, str, tuple[float, float]]:
    """``(asset, worldbody element, planar origin)`` of one scene body."""
    group = GROUP_TARGET if target else GROUP_OCCLUDER
    geom = (f'name="geom_{body.id}" group="{group}" density="{_f(density)}" '
            f'rgba="{_rgba(body.color)}"')
    asset = ""
    if body.kind == "box":
        (cx, cy), (sx, sy) = body.center, body.size
        q = (math.cos(body.yaw / 2), 0.0, 0.0, math.sin(body.yaw / 2))
        shape = f'<geom type="box" size="{_f(sx / 2, sy / 2, body.height / 2)}" {geom}/>'
        frame = f'pos="{_f(cx, cy, body.height / 2)}" quat="{_f(*q)}"'
        origin = (cx, cy)
    elif body.kind == "cylinder":
        cx, cy = body.center
        shape = f'<geom type="cylinder" size="{_f(body.radius, body.height / 2)}" {geom}/>'
        frame = f'pos="{_f(cx, cy, body.height / 2)}"'
        origin = (cx, cy)
    else:
        cx, cy = body.position
        ring = [(x - cx, y - cy) for x, y in body.footprint]
        verts = [(x, y, 0.0) for x, y in ring] + [(x, y, body.height) for x, y in ring]
        asset = (f'<mesh name="prism_{body.id}" inertia="convex" '
                 f'vertex="{_f(*np.ravel(verts))}"/>')
        shape = f'<geom type="mesh" mesh="prism_{body.id}" {geom}/>'
        frame = f'pos="{_f(cx, cy, 0.0)}"'
        origin = (cx, cy)
    asleep = ' sleep="init"' if sleep else ""
    element = (f'<body name="body_{body.id}" {frame}{asleep}><freejoint name="free_{body.id}"/>'
               f'{shape}</body>')
    return asset, element, origin


def blade_length(scene: Scene) -> float:
    """Length of the blade along y: from its tip out through the open front, metres."""
    return scene.shelf.depth + BLADE_OVERHANG


def scene_xml(scene: Scene, params: MujocoParams, friction: float, blade: Blade) -> str:
    """The MJCF model of ``scene`` (see the module docstring for what it holds).

    Parameters
    ----------
    scene : Scene
        Bodies, shelf and camera.
    params : MujocoParams
        Physics parameters.
    friction : float
        This episode's sliding friction between bodies and with the shelf.
    blade : Blade
        Blade geometry.

    Returns
    -------
    str
        MJCF text.
    """
    p = params
    cam = scene.camera
    if not math.isclose(cam.fx, cam.fy, rel_tol=1e-9):
        raise ValueError(f"the MuJoCo renderer needs square pixels (fx == fy); this camera has "
                         f"fx {cam.fx} and fy {cam.fy}")
    rot = cam.rotation
    fovy = math.degrees(2 * math.atan(cam.height / 2 / cam.fy))
    # MuJoCo cameras look along -z with y up: x = OpenCV x, y = -(OpenCV y)
    xyaxes = _f(*rot[:, 0], *(-rot[:, 1]))
    assets, bodies = [], []
    for b in scene.bodies:
        asset, element, _ = _body_xml(b, b.id == scene.target_id, p.density, p.sleep)
        if asset:
            assets.append(asset)
        bodies.append(element)
    length = blade_length(scene)
    kp = p.blade_stiffness
    kv = 2 * math.sqrt(kp * p.blade_mass)
    cap = 2 * p.force_limit
    mid = blade.z + blade.height / 2
    friction_attr = _f(friction, p.torsional_friction, p.rolling_friction)
    blade_friction = _f(p.blade_friction, p.torsional_friction, p.rolling_friction)
    solref = _f(p.contact_time, 1.0)
    return f"""<mujoco model="laxray-shelf">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(p.timestep)}" cone="elliptic" impratio="{_f(p.impratio)}"
          integrator="implicitfast" solver="Newton" iterations="50" ls_iterations="20"
          tolerance="1e-10" sleep_tolerance="{_f(p.settle_speed / 2)}">
    <flag sleep="{'enable' if p.sleep else 'disable'}"/>
  </option>
  <statistic extent="1" center="0 {_f(scene.shelf.depth / 2)} {_f(scene.shelf.height / 2)}"/>
  <visual>
    <global offwidth="{cam.width}" offheight="{cam.height}"/>
    <quality offsamples="0" numslices="96" shadowsize="0"/>
    <map znear="{_f(ZNEAR)}" zfar="{_f(ZFAR)}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>
  <default>
    <geom condim="6" friction="{friction_attr}" solref="{solref}"
          solimp="0.95 0.99 0.001 0.5 2"/>
    <default class="visual"><geom contype="0" conaffinity="0" group="{GROUP_SHELF}"/></default>
    <default class="wall"><geom group="{GROUP_COLLISION}" rgba="1 1 1 1"/></default>
  </default>
  <asset>
    {"".join(assets)}
  </asset>
  <worldbody>
    <camera name="scene" pos="{_f(*cam.position)}" xyaxes="{xyaxes}" fovy="{_f(fovy)}"
            ipd="0"/>
    {"".join(_shelf_geoms(scene))}
    {"".join(bodies)}
    <body name="blade" pos="{_f(0, 0, mid)}">
      <joint name="blade_x" type="slide" axis="1 0 0"/>
      <joint name="blade_y" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="{_f(p.blade_mass)}" diaginertia="0.01 0.01 0.01"/>
      <geom name="blade" type="box" pos="{_f(0, -length / 2, 0)}"
            size="{_f(blade.thickness / 2, length / 2, blade.height / 2)}"
            group="{GROUP_BLADE}" priority="1" friction="{blade_friction}" density="0"
            rgba="0.6 0.6 0.65 1"/>
    </body>
    <body name="probe" mocap="true" pos="0 -10 0">
      <geom name="probe" type="box" size="0.01 0.01 0.01" contype="0" conaffinity="0"
            group="{GROUP_PROBE}" density="0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="blade_x" joint="blade_x" kp="{_f(kp)}" kv="{_f(kv)}"
              forcerange="{_f(-cap, cap)}"/>
    <position name="blade_y" joint="blade_y" kp="{_f(kp)}" kv="{_f(kv)}"
              forcerange="{_f(-cap, cap)}"/>
  </actuator>
  <sensor>
    <contact name="blade_force" body1="blade" reduce="netforce" data="found force"/>
  </sensor>
</mujoco>
"""


def build(mujoco, scene: Scene, params: MujocoParams, friction: float,
          blade: Blade):  # noqa: ANN001, ANN201 - mujoco module and MjModel
    """Compile ``scene`` into ``(MjModel, Layout)``."""
    model = mujoco.MjModel.from_xml_string(scene_xml(scene, params, friction, blade))
    obj = mujoco.mjtObj
    mj_bodies, mj_geoms, qadr, dadr, origins = [], [], [], [], []
    for b in scene.bodies:
        bid = mujoco.mj_name2id(model, obj.mjOBJ_BODY, f"body_{b.id}")
        jid = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, f"free_{b.id}")
        mj_bodies.append(bid)
        mj_geoms.append(mujoco.mj_name2id(model, obj.mjOBJ_GEOM, f"geom_{b.id}"))
        qadr.append(int(model.jnt_qposadr[jid]))
        dadr.append(int(model.jnt_dofadr[jid]))
        origins.append(b.position)
    jx = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "blade_x")
    jy = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "blade_y")
    shelf = tuple(mujoco.mj_name2id(model, obj.mjOBJ_GEOM, n)
                  for n in ("floor", "left_wall", "right_wall", "back_wall", "top_wall"))
    layout = Layout(
        body_ids=tuple(b.id for b in scene.bodies), mj_bodies=tuple(mj_bodies),
        mj_geoms=tuple(mj_geoms), qpos_adr=tuple(qadr), dof_adr=tuple(dadr),
        origins=np.array(origins, dtype=float).reshape(-1, 2),
        blade_body=mujoco.mj_name2id(model, obj.mjOBJ_BODY, "blade"),
        blade_geom=mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "blade"),
        probe_body=mujoco.mj_name2id(model, obj.mjOBJ_BODY, "probe"),
        probe_geom=mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "probe"),
        blade_qpos=(int(model.jnt_qposadr[jx]), int(model.jnt_qposadr[jy])),
        blade_dof=(int(model.jnt_dofadr[jx]), int(model.jnt_dofadr[jy])),
        blade_length=blade_length(scene),
        camera=mujoco.mj_name2id(model, obj.mjOBJ_CAMERA, "scene"),
        shelf_geoms=shelf)
    return model, layout
