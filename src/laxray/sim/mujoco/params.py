"""Physical parameters of the MuJoCo world, checked, with their units.

Every length is in metres, time in seconds, mass in kilograms, force in newtons. The defaults
are measured values where there are any: sliding friction 0.3 between bodies and between a body
and the shelf (wood on plywood measures 0.25-0.3), 0.25 between the blade and a body (the
pusher-object friction of the MIT push dataset, Yu et al. 2016), bodies of density 500 kg/m^3
(light wood, cardboard boxes with contents), and a 40 N force limit on the blade (a collaborative
arm's safety stop).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any


@dataclass(frozen=True)
class MujocoParams:
    """What the MuJoCo world simulates with.

    Attributes
    ----------
    friction : float
        Sliding friction between bodies and between a body and the shelf (coefficient, >= 0).
    friction_range : tuple of float, optional
        ``(lo, hi)``: draw ``friction`` per episode from U(lo, hi) (seeded by the episode's
        seed); ``friction`` is then unused.
    blade_friction : float
        Sliding friction between the blade and a body.
    torsional_friction : float
        Torsional friction (metres: the radius of the contact patch it models).
    rolling_friction : float
        Rolling friction (metres).
    density : float
        Density of every body, kg/m^3.
    force_limit : float
        The blade's safety stop: the move ends when the net contact force on the blade (averaged
        over ``force_window``) exceeds this, newtons.
    force_window : float
        Averaging window of the blade's force measurement (a wrist force sensor's filter), s.
    speed : float
        The blade's cruising speed along a path, m/s.
    accel : float
        The blade's acceleration and deceleration at the ends of each move, m/s^2 (below the
        deceleration friction gives a body, mu g, so a pushed body stops with the blade).
    blade_mass : float
        Mass of the blade and what moves with it, kg.
    blade_stiffness : float
        Stiffness of the blade's position servo, N/m (critically damped).
    timestep : float
        Simulation step, s.
    contact_time : float
        Time constant of the contact constraints (MuJoCo ``solref[0]``), s; at least twice the
        timestep.
    impratio : float
        Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``); above 1 it
        makes static friction stiffer.
    settle_speed : float
        A body is at rest below this linear speed (m/s) and this angular speed (rad/s).
    settle_time : float
        Longest the world waits for the bodies to come to rest after a push, s.
    sleep : bool
        Let bodies at rest sleep (MuJoCo's sleeping islands): a body slower than
        ``settle_speed / 2`` for a few steps is taken out of the simulation until something
        awake touches it. Bodies start asleep, standing exactly where the scene has them.
    """

    friction: float = 0.3
    friction_range: tuple[float, float] | None = None
    blade_friction: float = 0.25
    torsional_friction: float = 1e-3
    rolling_friction: float = 1e-5
    density: float = 500.0
    force_limit: float = 40.0
    force_window: float = 0.02
    speed: float = 0.15
    accel: float = 1.0
    blade_mass: float = 1.0
    blade_stiffness: float = 5000.0
    timestep: float = 0.002
    contact_time: float = 0.004
    impratio: float = 1.0
    settle_speed: float = 2e-3
    settle_time: float = 1.0
    sleep: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.sleep, bool):
            raise ValueError(f"MuJoCo world option sleep must be True or False, got "
                             f"{self.sleep!r}")
        for f in fields(self):
            if f.name in ("friction_range", "sleep"):
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"MuJoCo world option {f.name} must be a finite number, "
                                 f"got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("friction", "blade_friction", "torsional_friction", "rolling_friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative, got {getattr(self, name)}")
        for name in ("density", "force_limit", "force_window", "speed", "accel", "blade_mass",
                     "blade_stiffness", "timestep", "contact_time", "impratio", "settle_speed",
                     "settle_time"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.contact_time < 2 * self.timestep:
            raise ValueError(f"contact_time ({self.contact_time} s) must be at least twice the "
                             f"timestep ({self.timestep} s) for stable contacts")
        if self.friction_range is not None:
            r = self.friction_range
            if (isinstance(r, str) or not hasattr(r, "__len__") or len(r) != 2
                    or not all(isinstance(x, int | float) and not isinstance(x, bool)
                               and math.isfinite(x) for x in r)):
                raise ValueError(f"friction_range must be two numbers (lo, hi), got {r!r}")
            lo, hi = float(r[0]), float(r[1])
            if lo < 0:
                raise ValueError(f"friction_range must not be negative, got {(lo, hi)}")
            if lo > hi:
                raise ValueError(f"friction_range needs lo <= hi, got lo {lo} > hi {hi}")
            object.__setattr__(self, "friction_range", (lo, hi))

    @classmethod
    def from_options(cls, **options: Any) -> MujocoParams:
        """Parameters from keyword options; an unknown name raises ``ValueError`` naming it."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise ValueError(f"unknown MuJoCo world option{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(map(repr, unknown))} (known: {', '.join(known)})")
        return cls(**options)

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, JSON-friendly."""
        d = asdict(self)
        if self.friction_range is not None:
            d["friction_range"] = list(self.friction_range)
        return d
