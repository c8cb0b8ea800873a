"""The search loop: observe -> perceive -> decide -> push, until the target is revealed.

This is the one place where the ground truth and the robot's view meet: the loop renders the
scene, hands the policy and perception only :meth:`Observation.without_truth`, executes the
chosen push in FOSS, and scores success with the scene's true visible fraction.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .observation import Observation
from .perception.belief import Perception
from .perception.factory import PERCEPTIONS, make_perception
from .perception.frame import robot_view
from .policy.actions import Action
from .policy.base import Policy, make_policy
from .render import render, visible_fraction
from .scene import Scene

__all__ = ["PERCEPTIONS", "Episode", "StepRecord", "make_perception", "search"]
from .robot.sensor import SensorNoise
from .sim.physics import Blade, push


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


def search(scene: Scene, policy: str | Policy = "default", perception: str | Perception = "exact",
           max_steps: int = 10, success: float = 0.9, fusion: str = "min",
           blade: Blade | None = None, weights: str | None = None,
           noise: SensorNoise | None = None, noise_seed: int = 0) -> Episode:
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
        The simulated blade.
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
    rng = np.random.default_rng([int(noise_seed), 7])

    def observe(scene: Scene) -> Observation:
        obs = render(scene)
        if noise is None:
            return obs.without_truth()
        return robot_view(noise.apply_to_observation(obs, rng), noise.effective_sigma)

    vf = visible_fraction(scene)
    obs = observe(scene)
    belief = perc.update(obs)
    episode = Episode(False, 0, [], [], "budget", vf, belief.entropy, pol.name,
                      perception if isinstance(perception, str)
                      else getattr(perception, "name", type(perception).__name__))
    if noise is not None:
        episode.meta["noise"] = noise.to_dict()
    if vf >= success:
        episode.success, episode.end = True, "revealed"
        return episode
    for _ in range(max_steps):
        t0 = time.perf_counter()
        action: Action | None = pol.decide(obs, belief)
        dt = time.perf_counter() - t0
        if action is None:
            episode.end = "no-action"
            break
        scene, result = push(scene, None, action.direction, action.distance, blade=blade,
                             start=action.start)
        vf = visible_fraction(scene)
        obs = observe(scene)
        belief = perc.update(obs, belief)
        episode.steps += 1
        episode.actions.append(action.to_dict())
        episode.records.append(StepRecord(action.to_dict(), result.distance, list(result.moved),
                                          result.stopped_by, vf, belief.entropy, dt))
        if vf >= success:
            episode.success, episode.end = True, "revealed"
            break
    return episode
