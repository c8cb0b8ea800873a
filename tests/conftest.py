"""Shared fixtures: small hand-made scenes."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from laxray import Body, Camera, Scene, Shelf

settings.register_profile("ci", deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def make_scene(bodies: list[Body], target_id: int, shelf: Shelf | None = None,
               camera: Camera | None = None) -> Scene:
    """A validated scene from bodies, on the default shelf and camera."""
    shelf = shelf or Shelf()
    camera = camera or Camera.default(shelf.width, shelf.depth, shelf.height)
    return Scene(shelf, camera, tuple(bodies), target_id).validate()


def box(i: int, x: float, y: float, sx: float = 0.05, sy: float = 0.05, yaw: float = 0.0,
        h: float = 0.1) -> Body:
    return Body(i, "box", h, center=(x, y), size=(sx, sy), yaw=yaw, color=(200, 80, 70))


def cyl(i: int, x: float, y: float, r: float = 0.03, h: float = 0.15) -> Body:
    return Body(i, "cylinder", h, center=(x, y), radius=r, color=(70, 110, 200))


def prism(i: int, pts: list[tuple[float, float]], h: float = 0.12) -> Body:
    return Body(i, "prism", h, footprint=tuple(pts), color=(220, 170, 60))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def assert_decides_alike(make, seed: int, occluders: int = 6) -> None:
    """A policy from ``make()`` decides the same twice on one frame, and searches a generated
    scene the same twice (from the observation alone: ``without_truth``)."""
    from laxray import generate_scene, render
    from laxray.perception.belief import ExactPerception
    from laxray.search import search

    scene = generate_scene(occluders, seed)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    pol = make()
    pol.reset(perc)
    first = pol.decide(obs, perc.update(obs))
    pol.reset(perc)
    assert pol.decide(obs, perc.update(obs)) == first
    assert search(scene, make()).actions == search(scene, make()).actions
