"""Chains only where they hold together: the seen centre offset of touching bodies."""

from __future__ import annotations

import pytest
from conftest import box, cyl, make_scene

from laxray import render
from laxray.policy.actions import body_views
from laxray.policy.options import chain_offset, push_options
from laxray.policy.reveal import Reveal

TARGET = box(3, -0.02, 0.48, sx=0.07, sy=0.07, h=0.07)


def aligned():
    """Cylinders 1 and 2 side by side at the same depth, 5 mm apart: a push through both
    centres."""
    return make_scene([cyl(1, -0.05, 0.25), cyl(2, 0.015, 0.25), TARGET], 3)


def off_centre():
    """Cylinder 2 touches cylinder 1 (5 mm apart) with its centre 5 cm deeper: pushed right,
    it is met far off its centre line (in MuJoCo it slides away deeper)."""
    return make_scene([cyl(1, -0.05, 0.25), cyl(2, -0.008, 0.30), TARGET], 3)


def _chains(obs, **kwargs):
    return [a for a in push_options(obs, **kwargs) if a.label == 1 and a.direction == "right"]


def _offset(scene) -> float:
    by = {v.label: v for v in body_views(render(scene).without_truth())}
    return chain_offset(by[1], by[2])


def test_the_offset_is_small_for_an_aligned_pair_and_large_for_an_off_centre_one():
    assert _offset(aligned()) == pytest.approx(0.0, abs=0.1)
    assert _offset(off_centre()) > 0.6
    # symmetric in the two bodies
    by = {v.label: v for v in body_views(render(off_centre()).without_truth())}
    assert chain_offset(by[2], by[1]) == pytest.approx(chain_offset(by[1], by[2]))


def test_hold_keeps_an_aligned_chain_and_drops_an_off_centre_one():
    a, b = render(aligned()).without_truth(), render(off_centre()).without_truth()
    # without the test both are planned as chains of two
    assert _chains(a) and all(x.group == (2,) for x in _chains(a))
    assert _chains(b) and all(x.group == (2,) for x in _chains(b))
    # with it the aligned chain stays as it was, the off-centre one is not planned
    assert _chains(a, hold=0.5) == _chains(a)
    assert _chains(b, hold=0.5) == []
    # pushes that carry nothing along are not affected
    lone = [x for x in push_options(b) if not x.group]
    assert [x for x in push_options(b, hold=0.5) if not x.group] == lone


def test_reveal_passes_chain_hold_to_its_push_options():
    obs = render(off_centre()).without_truth()
    views = body_views(obs)
    chains = [a for a in Reveal().options(obs, views) if a.group]
    assert any(a.label == 1 for a in chains)
    held = Reveal(chain_hold=0.5).options(obs, views)
    assert not any(a.group and a.label == 1 for a in held)
