"""The blade in MuJoCo: a force-limited position servo along straight moves, and sweep checks.

Physics (SI units, shelf frame). The blade is a rigid plate of mass ``blade_mass`` on two
slide joints (x and y; its height is fixed for a push). Each joint has a position servo of
stiffness ``blade_stiffness``, critically damped, with velocity feed-forward, whose force is
capped at twice the force limit (an arm's joint torque limits). A move from one point to the
next follows a trapezoidal speed profile (``accel`` up to ``speed`` and back down), as an arm's
Cartesian planner does; with ``accel`` below mu g a pushed body decelerates with the blade
instead of sliding on.

The force limit is a safety stop on the wrist force sensor: the net contact force on the blade
(MuJoCo's ``contact`` sensor, ``reduce="netforce"``), averaged over ``force_window`` as a force
sensor's filter does, is compared with ``force_limit`` every step; above it the servo target is
set to where the blade is, so the blade halts (within a millimetre or so: its own momentum) and
the contact forces relax. Nothing is clamped or reset: the bodies keep whatever the contact
gave them.

A move through free space may be made instantly (the blade is placed at its end): that is
honest when nothing lies in the volume the blade would sweep, which :meth:`BladeDriver.clearance`
measures exactly with MuJoCo's signed geom distances against a probe box the size of that
volume. Moves whose volume is not clear are simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..physics import Blade
from .model import Layout
from .params import MujocoParams

#: Penetration below which a swept volume counts as clear (touching is clear), metres.
CLEAR_TOLERANCE = 1e-4
#: A move has arrived when the blade is this close to its end, metres ...
ARRIVED = 5e-4
#: ... and slower than this, m/s.
STILL = 5e-3
#: Longest the servo is given to settle at the end of a move or after a stop, s.
HOLD_TIME = 0.25

#: Why a simulated move ended.
MOVE_COMPLETED = "completed"
MOVE_FORCE = "force"


@dataclass(frozen=True)
class Move:
    """What one simulated move did.

    Attributes
    ----------
    ended : str
        ``completed`` or ``force``.
    start, end : numpy.ndarray
        Blade tip ``(x, y)`` before and after.
    peak_force : float
        Largest filtered net contact force on the blade, newtons.
    steps : int
        Simulation steps taken.
    """

    ended: str
    start: np.ndarray
    end: np.ndarray
    peak_force: float
    steps: int


def profile(length: float, speed: float, accel: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoidal motion profile sampled at the end of each step.

    Returns
    -------
    s, v : numpy.ndarray
        Distance along the move and speed at ``dt, 2 dt, ...`` until the move's end.
    """
    if length <= 0:
        return np.zeros(0), np.zeros(0)
    t_acc = speed / accel
    if accel * t_acc * t_acc >= length:  # triangular: never reaches the cruising speed
        t_acc = math.sqrt(length / accel)
        top = accel * t_acc
        cruise = 0.0
    else:
        top = speed
        cruise = (length - accel * t_acc * t_acc) / speed
    total = 2 * t_acc + cruise
    n = max(1, math.ceil(total / dt - 1e-9))
    t = np.minimum(np.arange(1, n + 1) * dt, total)
    t2 = t - t_acc - cruise
    s = np.where(t < t_acc, 0.5 * accel * t * t,
                 np.where(t < t_acc + cruise, 0.5 * accel * t_acc * t_acc + top * (t - t_acc),
                          length - 0.5 * accel * np.maximum(t_acc - t2, 0.0) ** 2))
    v = np.where(t < t_acc, accel * t,
                 np.where(t < t_acc + cruise, top, np.maximum(accel * (t_acc - t2), 0.0)))
    s[-1], v[-1] = length, 0.0
    return s, v


class BladeDriver:
    """Moves the blade in a compiled shelf model.

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` module.
    model, data : mujoco.MjModel, mujoco.MjData
        The world's model and state.
    layout : Layout
        Indices in the model.
    params : MujocoParams
        Speed, acceleration, force limit, servo.
    blade : Blade
        Blade geometry.
    """

    def __init__(self, mujoco: Any, model: Any, data: Any, layout: Layout,
                 params: MujocoParams, blade: Blade) -> None:
        self._mj = mujoco
        self.model, self.data, self.layout = model, data, layout
        self.params, self.blade = params, blade
        self._qadr = np.array(layout.blade_qpos)
        self._dadr = np.array(layout.blade_dof)
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "blade_force")
        self._sensor = int(model.sensor_adr[sid])
        self._window = max(1, round(params.force_window / model.opt.timestep))
        self._mocap = int(model.body_mocapid[layout.probe_body])
        # the floor plane (shelf_geoms[0]) is left out: the blade never reaches down to it
        self._bodies = tuple(layout.mj_geoms)
        self._walls = tuple(layout.shelf_geoms[1:])
        # velocity feed-forward: a position servo's target leads by kv / kp times the speed
        self._lead = 2 * math.sqrt(params.blade_stiffness * params.blade_mass) \
            / params.blade_stiffness

    # -- state ------------------------------------------------------------------------------
    def tip(self) -> np.ndarray:
        """Blade tip ``(x, y)`` now."""
        return self.data.qpos[self._qadr].copy()

    def height(self) -> float:
        """Height of the blade's mid-plane above the floor."""
        return float(self.model.body_pos[self.layout.blade_body, 2])

    def set_height(self, mid: float) -> None:
        """Put the blade's mid-plane at ``mid`` (while it is out of the shelf)."""
        self.model.body_pos[self.layout.blade_body, 2] = mid
        self._mj.mj_kinematics(self.model, self.data)

    def place(self, xy: np.ndarray) -> None:
        """Put the blade tip at ``xy`` at rest, its servo holding it there."""
        d = self.data
        d.qpos[self._qadr] = xy
        d.qvel[self._dadr] = 0.0
        d.ctrl[:2] = xy
        self._mj.mj_kinematics(self.model, d)

    # -- sweeps -----------------------------------------------------------------------------
    def swept_box(self, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of the volume the blade newly sweeps moving its tip p -> q.

        For a move along x or y that is exactly the volume the blade enters (not the one it
        occupies already); for any other move it is the bounding box of the whole sweep.
        """
        t, length = self.blade.thickness / 2, self.layout.blade_length
        z = self.height()
        h = self.blade.height / 2
        (px, py), (qx, qy) = p, q
        dx, dy = qx - px, qy - py
        if abs(dy) < 1e-12 and abs(dx) >= 1e-12:
            xs = (qx - t, px - t) if dx < 0 else (px + t, qx + t)
            ys = (py - length, py)
        elif abs(dx) < 1e-12 and abs(dy) >= 1e-12:
            xs = (px - t, px + t)
            ys = (qy - length, py - length) if dy < 0 else (py, qy)
        else:
            xs = (min(px, qx) - t, max(px, qx) + t)
            ys = (min(py, qy) - length, max(py, qy))
        return np.array([xs[0], ys[0], z - h]), np.array([xs[1], ys[1], z + h])

    def clearance(self, p: np.ndarray, q: np.ndarray,
                  against: str = "all") -> tuple[float, int | None]:
        """Smallest signed distance from the volume swept p -> q to a body or the shelf.

        Parameters
        ----------
        p, q : numpy.ndarray
            Blade tip ``(x, y)`` before and after the move.
        against : {"all", "bodies", "shelf"}
            What to measure the distance to.

        Returns
        -------
        distance : float
            Metres (negative: overlap; ``inf`` for a move of zero length).
        geom : int or None
            The MuJoCo geom nearest (or most overlapped).
        """
        if np.allclose(p, q, atol=1e-12):
            return math.inf, None
        mj, m, d = self._mj, self.model, self.data
        lo, hi = self.swept_box(p, q)
        half = np.maximum((hi - lo) / 2, 1e-6)
        g = self.layout.probe_geom
        m.geom_size[g] = half
        m.geom_rbound[g] = float(np.linalg.norm(half))
        m.geom_aabb[g] = (0.0, 0.0, 0.0, *half)
        d.mocap_pos[self._mocap] = (lo + hi) / 2
        mj.mj_kinematics(m, d)
        best, which = math.inf, None
        others = {"all": self._bodies + self._walls, "bodies": self._bodies,
                  "shelf": self._walls}[against]
        for other in others:
            dist = mj.mj_geomDistance(m, d, g, int(other), 0.05, None)
            if dist < best:
                best, which = dist, int(other)
        d.mocap_pos[self._mocap] = (0.0, -10.0, 0.0)
        mj.mj_kinematics(m, d)
        return best, which

    def is_clear(self, p: np.ndarray, q: np.ndarray) -> bool:
        """Whether the blade may be placed from p to q without touching anything on the way."""
        return self.clearance(p, q)[0] > -CLEAR_TOLERANCE

    # -- simulated moves --------------------------------------------------------------------
    def drive(self, q: np.ndarray, *, limit: float | None = None) -> Move:
        """Drive the blade tip in a straight line to ``q`` under its servo, force-limited.

        Parameters
        ----------
        q : numpy.ndarray
            End point ``(x, y)``.
        limit : float, optional
            Force limit (default ``params.force_limit``).

        Returns
        -------
        Move
        """
        mj, m, d, p = self._mj, self.model, self.data, self.params
        limit = p.force_limit if limit is None else limit
        start = d.ctrl[:2].copy()  # the servo's target: where the blade was told to be
        q = np.asarray(q, dtype=float)
        delta = q - start
        length = float(np.hypot(*delta))
        s, v = profile(length, p.speed, p.accel, m.opt.timestep)
        unit = delta / length if length > 0 else np.zeros(2)
        ctrls = start + np.outer(s + self._lead * v, unit)
        ctrl, sensor = d.ctrl, d.sensordata
        k = self._sensor
        window = self._window
        hist = np.zeros((window, 3))
        total = np.zeros(3)
        peak = 0.0
        ended = MOVE_COMPLETED
        steps = 0

        def step() -> float:
            nonlocal total, steps
            mj.mj_step(m, d)
            f = sensor[k + 1:k + 4]
            i = steps % window
            total += f - hist[i]
            hist[i] = f
            steps += 1
            return math.sqrt(total[0] ** 2 + total[1] ** 2 + total[2] ** 2) / window

        for c in ctrls:
            ctrl[0], ctrl[1] = c
            force = step()
            peak = max(peak, force)
            if force > limit:
                ended = MOVE_FORCE
                break
        if ended == MOVE_FORCE:
            ctrl[:2] = d.qpos[self._qadr]  # the safety stop: hold where the blade is
            target = None
        else:
            ctrl[:2] = q
            target = q
        for _ in range(round(HOLD_TIME / m.opt.timestep)):
            qp, qv = d.qpos[self._qadr], d.qvel[self._dadr]
            if (np.hypot(*qv) < STILL
                    and (target is None or np.hypot(*(qp - target)) < ARRIVED)):
                break
            force = step()
            peak = max(peak, force)
            if target is not None and force > limit:
                ended = MOVE_FORCE
                ctrl[:2] = d.qpos[self._qadr]
                target = None
        return Move(ended, start, self.tip(), peak, steps)
