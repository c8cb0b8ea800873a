"""laxray: mechanical search on shelves (LAX-RAY) and FOSS, the First-Order Shelf Simulator."""

from .camera import Camera
from .observation import Observation
from .render import render, visible_fraction
from .scene import Body, Scene, SceneError, Shelf, load_scene, save_scene
from .sim import Blade, GenerationError, PushResult, generate_scene, push

__version__ = "0.1.0"

__all__ = [
    "Blade", "Body", "Camera", "GenerationError", "Observation", "PushResult", "Scene",
    "SceneError", "Shelf", "generate_scene", "load_scene", "push", "render", "save_scene",
    "visible_fraction", "__version__",
]
