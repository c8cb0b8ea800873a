"""The MuJoCo world: contact physics with friction, a force-limited blade, MuJoCo's renderer.

``make_world("mujoco", **options)`` builds a :class:`MujocoWorld`. Importing this package
sets the environment variable ``MUJOCO_GL`` to ``egl`` (headless rendering) unless it is set
already; MuJoCo itself is imported only when a world is made, and a missing MuJoCo or OpenGL
raises :class:`MujocoUnavailable` with the fix.
"""

from .params import MujocoParams
from .runtime import MujocoUnavailable
from .world import MujocoWorld

__all__ = ["MujocoParams", "MujocoUnavailable", "MujocoWorld"]
