"""Named benchmark conditions: how a condition's scenes are drawn, its sensor and its world.

A condition changes what the benchmark measures without changing which scenes it draws: scene
``i`` with ``c`` occluders under root seed ``s`` has the same generator seed in every condition
(:func:`laxray.bench.runner.scene_seed`); the condition decides the generator's options (the
target's aspect ratio, the occluder distribution, a jittered camera), the sensor model applied
to every frame, and the world that executes and judges the pushes.

``paper`` is the paper's protocol (the 0.07 m cube, the paper's occluders, the default camera,
a noiseless frame, FOSS); its episodes are stored without a condition, so every record written
before conditions existed belongs to it. See ``docs/robustness.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..scene import Scene

#: The condition whose episodes carry no condition at all (records and keys as they always were).
PAPER = "paper"


@dataclass(frozen=True)
class Condition:
    """One named condition.

    Attributes
    ----------
    name : str
        What ``--condition`` takes and records hold.
    description : str
        One line, for tables and ``--help``.
    target_aspect : str or None
        Width:height ratio of the box target (:func:`laxray.sim.generate.target_size_from_aspect`,
        same volume as the paper's cube); None for the paper's 0.07 m cube.
    occluder_set : str
        Name in :data:`laxray.sim.generate.OCCLUDER_SETS`: ``paper``, ``held-out`` or ``deep``.
    camera_jitter : bool
        A random camera pose around the default per scene (``Camera.jittered``).
    noise : str
        Sensor model, as :class:`~laxray.bench.runner.Task` records it: ``""`` or
        ``"primesense"`` (perception from the noisy frame).
    world : str
        :func:`laxray.sim.world.world_spec` of the world: ``""`` for FOSS.
    training : bool
        Scenes for fitting the learned models on, not a test: left out of ``laxray suite``'s
        default conditions.
    """

    name: str
    description: str
    target_aspect: str | None = None
    occluder_set: str = "paper"
    camera_jitter: bool = False
    noise: str = ""
    world: str = ""
    training: bool = False

    @property
    def key(self) -> str:
        """What a task and a record hold: ``""`` for :data:`PAPER`, else the name."""
        return "" if self.name == PAPER else self.name

    def generator_options(self) -> dict:
        """Keyword arguments of :func:`laxray.sim.generate.generate_scene` beyond the count and
        the seed (empty for the paper's scenes)."""
        from ..sim.generate import OCCLUDER_SETS

        opts: dict = {}
        if self.target_aspect is not None:
            opts["target_aspect"] = self.target_aspect
        if self.occluder_set != "paper":
            opts["occluders"] = OCCLUDER_SETS[self.occluder_set]
        if self.camera_jitter:
            opts["camera_jitter"] = True
        return opts

    def scene(self, occluders: int, seed: int) -> Scene:
        """Scene of this condition with ``occluders`` occluders from generator seed ``seed``."""
        from ..sim.generate import generate_scene

        return generate_scene(occluders, seed, **self.generator_options())


_MUJOCO_WORLD = "mujoco:friction=0.3"  # sim.world.world_spec("mujoco", friction=0.3)

#: Every condition by name, in the order tables list them.
CONDITIONS: dict[str, Condition] = {c.name: c for c in (
    Condition(PAPER, "the paper's scenes: 0.07 m cube, paper occluders, default camera, "
                     "noiseless frame"),
    Condition("aspect-1:2", "target box of aspect 1:2 (width:height), the cube's volume",
              target_aspect="1:2"),
    Condition("aspect-2:1", "target box of aspect 2:1 (width:height), the cube's volume",
              target_aspect="2:1"),
    Condition("aspect-3:1", "target box of aspect 3:1 (width:height), the cube's volume",
              target_aspect="3:1"),
    Condition("aspect-4:1", "target box of aspect 4:1 (width:height), the cube's volume",
              target_aspect="4:1"),
    Condition("held-out-shapes", "held-out occluders: prisms, taller and wider bodies",
              occluder_set="held-out"),
    Condition("camera-jitter", "a random camera pose around the default per scene",
              camera_jitter=True),
    Condition("primesense", "PrimeSense-like sensor noise, perception from the noisy frame",
              noise="primesense"),
    Condition("mujoco", "the paper's scenes in the MuJoCo world, friction 0.3",
              world=_MUJOCO_WORLD),
    Condition("hard", "held-out shapes + camera jitter + PrimeSense noise",
              occluder_set="held-out", camera_jitter=True, noise="primesense"),
    Condition("deep-boxes", "for training: the paper's bodies, boxes up to 2.5 times as deep "
              "as wide", occluder_set="deep", training=True),
)}
#: What ``laxray suite`` runs by default: every condition but ``mujoco`` (its own time) and
#: those for training.
SUITE_CONDITIONS = tuple(n for n, c in CONDITIONS.items() if n != "mujoco" and not c.training)


def get_condition(name: str) -> Condition:
    """The condition called ``name`` (``""`` is :data:`PAPER`).

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    """
    key = (name or PAPER).lower()
    if key not in CONDITIONS:
        raise ValueError(f"unknown condition {name!r} (known: {', '.join(CONDITIONS)})")
    return CONDITIONS[key]


def condition_slug(name: str) -> str:
    """A folder-friendly form of a condition's name (``aspect-1:2`` -> ``aspect-1-2``)."""
    return get_condition(name).name.replace(":", "-")


def condition_label(name: str) -> str:
    """How a table's header names a condition."""
    c = get_condition(name)
    return f"{c.name} ({c.description})"
