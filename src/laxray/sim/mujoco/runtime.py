"""Loading MuJoCo and its OpenGL backend, with one clear error when either is missing.

MuJoCo picks its OpenGL backend from the environment variable ``MUJOCO_GL`` when it is first
imported. Importing :mod:`laxray.sim.mujoco` sets it to ``egl`` (headless rendering through
Mesa's or the GPU driver's EGL) if it is not set already, so that a machine without a display
renders out of the box; set ``MUJOCO_GL=osmesa`` (software, needs libosmesa6) or ``glfw`` (a
display) before importing to choose another.
"""

from __future__ import annotations

import os
from types import ModuleType

os.environ.setdefault("MUJOCO_GL", "egl")

#: What to do when MuJoCo or its renderer cannot be used.
FIX = ("install MuJoCo with pip install 'laxray[mujoco]'; on a machine without a display set "
       "MUJOCO_GL=egl (needs Mesa's EGL, apt install libegl1) or MUJOCO_GL=osmesa (apt install "
       "libosmesa6) before starting Python")


class MujocoUnavailable(RuntimeError):
    """MuJoCo, or an OpenGL context for its renderer, is not available on this machine."""


def require_mujoco() -> ModuleType:
    """The ``mujoco`` module; raises :class:`MujocoUnavailable` naming the fix.

    Raises
    ------
    MujocoUnavailable
        When ``import mujoco`` fails.
    """
    try:
        import mujoco
    except Exception as exc:  # ImportError, or an OSError/AttributeError from a GL backend
        raise MujocoUnavailable(f"the MuJoCo world needs MuJoCo ({type(exc).__name__}: {exc}): "
                                f"{FIX}") from exc
    return mujoco


def unavailable(what: str, exc: BaseException) -> MujocoUnavailable:
    """The error for a renderer that cannot start (``what`` failed with ``exc``)."""
    backend = os.environ.get("MUJOCO_GL", "")
    return MujocoUnavailable(f"the MuJoCo world cannot render: {what} failed with MUJOCO_GL="
                             f"{backend!r} ({type(exc).__name__}: {exc}): {FIX}")
