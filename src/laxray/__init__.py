"""laxray: mechanical search on shelves (LAX-RAY) and FOSS, the First-Order Shelf Simulator."""

from typing import Any

from .camera import Camera
from .observation import Observation
from .render import render, visible_fraction
from .scene import Body, Scene, SceneError, Shelf, load_scene, save_scene
from .sim import Blade, GenerationError, PushResult, generate_scene, push

__version__ = "0.1.0"

__all__ = [
    "Blade", "Body", "Camera", "GenerationError", "Observation", "PushResult", "Scene",
    "SceneError", "Shelf", "ShelfSearchContinuousEnv", "ShelfSearchEnv", "agent", "Episode",
    "generate_scene", "load_scene", "push", "render", "run_search", "save_scene",
    "visible_fraction",
    "__version__",
]


def _register() -> None:
    # entry points are strings: the environments' module is imported only by gymnasium.make
    import gymnasium

    for env_id, entry in (("laxray/ShelfSearch-v0", "laxray.envs.shelf:ShelfSearchEnv"),
                          ("laxray/ShelfSearchContinuous-v0",
                           "laxray.envs.shelf:ShelfSearchContinuousEnv")):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry)


_register()

_LAZY = {"agent": ("envs.agents", "agent"), "ShelfSearchEnv": ("envs.shelf", "ShelfSearchEnv"),
         "ShelfSearchContinuousEnv": ("envs.shelf", "ShelfSearchContinuousEnv"),
         "run_search": ("search", "search"), "Episode": ("search", "Episode")}


def __getattr__(name: str) -> Any:
    """``laxray.run_search``, ``laxray.Episode``, ``laxray.agent``, ``laxray.ShelfSearchEnv`` and
    ``laxray.ShelfSearchContinuousEnv``, imported on first use (so that ``import laxray`` stays
    light)."""
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
