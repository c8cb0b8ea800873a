"""FOSS, the First-Order Shelf Simulator: scene generation and first-order pushes."""

from .generate import (
    HELD_OUT_OCCLUDERS,
    OCCLUDER_SETS,
    PAPER_OCCLUDERS,
    GenerationError,
    OccluderSpec,
    generate_scene,
    target_size_from_aspect,
)
from .physics import Blade, PushResult, push

__all__ = ["HELD_OUT_OCCLUDERS", "OCCLUDER_SETS", "PAPER_OCCLUDERS", "Blade", "GenerationError",
           "OccluderSpec", "PushResult", "generate_scene", "push", "target_size_from_aspect"]
