"""The search loop: observe -> perceive -> decide -> push, until the target is revealed.

This is the one place where the ground truth and the robot's view meet: the loop asks the
world (:mod:`laxray.sim.world`: FOSS by default, or MuJoCo) for a camera frame, hands
perception and the policy only :meth:`Observation.without_truth`, has the world execute the
chosen push as the blade's path (:func:`laxray.motion.blade_path`, the waypoints a robot gets
from ``laxray plan``), and scores success with the world's true visible fraction.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .motion import blade_path
from .observation import Observation
from .perception.belief import Perception
from .perception.factory import PERCEPTIONS, make_perception
from .perception.frame import robot_view
from .policy.actions import Action
from .policy.base import Policy, make_policy
from .robot.sensor import SensorNoise
from .scene import Scene
from .sim.physics import Blade
from .sim.world import Outcome, World, make_world

__all__ = ["PERCEPTIONS", "Episode", "StepRecord", "make_perception", "search"]


@dataclass
class StepRecord:
    """One push of an episode."""

    action: dict
    distance: float
    moved: list[int]
    stopped_by: str
    visible_fraction: float
    entropy: float
    decision_time: float
    #: What a physical world measured (drift, turn, toppled, target shift); empty in FOSS.
    physics: dict = field(default_factory=dict)


@dataclass
class Episode:
    """What a search did.

    Attributes
    ----------
    success : bool
        Whether the target reached the visible-fraction threshold within the budget.
    steps : int
        Pushes executed (refused ones included: the robot tried them).
    actions : list of dict
        Each push as :meth:`Action.to_dict`.
    records : list of StepRecord
        Per push: what moved, why it stopped, visible fraction and entropy after it, and the
        time the decision took.
    end : str
        ``"revealed"``, ``"budget"`` or ``"no-action"`` (the policy found no valid push).
    initial_visible : float
        Visible fraction before the first push.
    initial_entropy : float
        Entropy of the first belief.
    policy, perception : str
        What ran.
    """

    success: bool
    steps: int
    actions: list[dict]
    records: list[StepRecord]
    end: str
    initial_visible: float
    initial_entropy: float
    policy: str
    perception: str
    meta: dict = field(default_factory=dict)

    @property
    def decision_times(self) -> list[float]:
        """Seconds per decision."""
        return [r.decision_time for r in self.records]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return asdict(self)


def physics_record(out: Outcome) -> dict[str, Any]:
    """What a physical world measured of a push, as a step record keeps it."""
    d = out.to_dict()
    return {k: d[k] for k in ("shift", "drift", "turn", "toppled", "target_shift")}


def search(scene: Scene, policy: str | Policy = "default", perception: str | Perception = "exact",
           max_steps: int = 10, success: float = 0.9, fusion: str = "min",
           blade: Blade | None = None, weights: str | None = None,
           noise: SensorNoise | None = None, noise_seed: int = 0,
           world: str | World = "foss", world_seed: int = 0) -> Episode:
    """Search for the target by pushing occluders.

    Parameters
    ----------
    scene : Scene
        Ground truth; only the simulator and the scorer read it.
    policy : str or Policy
        ``default`` (the best policy here, ``reveal``), ``reveal-<n>``, the paper's
        ``uniform``, ``dar``, ``der-1``, ``der-2``, ``der-3`` (any ``der-<n>``), or an object.
    perception : str or Perception
        ``"exact"`` (pose enumeration), ``"learned"`` (the occupancy network) or a
        perception object.
    max_steps : int
        Push budget.
    success : float
        Visible fraction of the target that counts as found.
    fusion : {"min", "poses"}
        History fusion for the named perception.
    blade : Blade, optional
        The blade of a world given by name (its mid-height is the height of the blade path).
    weights : str, optional
        Weights file for ``perception="learned"`` (default: the shipped network).
    noise : SensorNoise, optional
        A sensor model (:data:`laxray.robot.sensor.PRIMESENSE` for ``--noise``). Each frame is then
        corrupted by it, and perception and the policy get only what a robot would compute
        from that frame: depth-discontinuity segmentation and the colour-detected target
        (:func:`laxray.perception.frame.robot_view`), not the renderer's segmentation. Named
        perceptions then accept missing readings.
    noise_seed : int
        Seed of the sensor noise (with ``noise``): the same seed gives the same frames.
    world : str or World
        Where the pushes happen and are judged: ``"foss"`` (the default, the first-order world
        the policies also plan with), ``"mujoco"`` (contact physics; ``laxray[mujoco]``) or a
        :class:`~laxray.sim.world.World`.
    world_seed : int
        What the world draws per episode (e.g. friction from a range).

    Returns
    -------
    Episode
    """
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    if not 0.0 < success <= 1.0:
        raise ValueError(f"success threshold must be in (0, 1], got {success}")
    pol = make_policy(policy)
    perc = make_perception(perception, fusion, weights, allow_missing=noise is not None)
    pol.reset(perc)
    blade = blade or Blade()
    w = world if isinstance(world, World) else make_world(world, blade=blade)
    w.reset(scene, seed=world_seed)
    mid_height = blade.z + 0.5 * blade.height
    rng = np.random.default_rng([int(noise_seed), 7])

    def observe() -> Observation:
        obs = w.observe()
        if noise is None:
            return obs.without_truth()
        return robot_view(noise.apply_to_observation(obs, rng), noise.effective_sigma)

    vf = w.truth().visible_fraction
    obs = observe()
    belief = perc.update(obs)
    episode = Episode(False, 0, [], [], "budget", vf, belief.entropy, pol.name,
                      perception if isinstance(perception, str)
                      else getattr(perception, "name", type(perception).__name__))
    if noise is not None:
        episode.meta["noise"] = noise.to_dict()
    if w.name != "foss":
        episode.meta["world"] = w.describe()
    if vf >= success:
        episode.success, episode.end = True, "revealed"
        max_steps = 0
    for _ in range(max_steps):
        t0 = time.perf_counter()
        action: Action | None = pol.decide(obs, belief)
        dt = time.perf_counter() - t0
        if action is None:
            episode.end = "no-action"
            break
        out = w.execute(blade_path(action.start, action.direction, action.distance,
                                   mid_height=mid_height))
        vf = w.truth().visible_fraction
        obs = observe()
        belief = perc.update(obs, belief)
        episode.steps += 1
        episode.actions.append(action.to_dict())
        episode.records.append(StepRecord(action.to_dict(), out.distance, list(out.moved),
                                          out.stopped_by, vf, belief.entropy, dt,
                                          {} if w.name == "foss" else physics_record(out)))
        if vf >= success:
            episode.success, episode.end = True, "revealed"
            break
    if w is not world:
        w.close()  # a world this made (a world object given stays the caller's)
    return episode
