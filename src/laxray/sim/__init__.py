"""FOSS, the First-Order Shelf Simulator: scene generation and first-order pushes."""

from .generate import GenerationError, generate_scene, target_size_from_aspect
from .physics import Blade, PushResult, push

__all__ = ["Blade", "GenerationError", "PushResult", "generate_scene", "push",
           "target_size_from_aspect"]
