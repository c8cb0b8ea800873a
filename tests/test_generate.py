"""Scene generation: the paper's distributions, hidden targets, determinism."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from laxray import Camera, GenerationError, generate_scene, render, visible_fraction
from laxray.sim.generate import (
    CUBOID_HEIGHT,
    CUBOID_SIDE,
    CYLINDER_HEIGHT,
    CYLINDER_RADIUS,
    target_size_from_aspect,
)
from laxray.sim.physics import Blade, overlaps


@given(st.integers(0, 100_000), st.sampled_from([0, 1, 2, 4, 6, 8]))
def test_generated_scene_meets_the_constraints(seed, n):
    s = generate_scene(n, seed, max_visible=0.0 if n else 1.0)
    assert len(s.bodies) == n + 1
    assert s.target.kind == "box" and s.target.size == (0.07, 0.07) and s.target.height == 0.07
    assert s.target.color == (40, 190, 60)
    assert overlaps(s, tol=0.0) == []
    hw = s.shelf.width / 2
    t = Blade().thickness
    for b in s.bodies:
        x0, y0, x1, y1 = b.shape.bounds
        assert x0 >= -hw + t - 1e-12 and x1 <= hw - t + 1e-12
        assert y0 >= t - 1e-12 and y1 <= s.shelf.depth - t + 1e-12
        if b.id == s.target_id:
            continue
        if b.kind == "box":
            assert b.size[0] == b.size[1]
            assert CUBOID_SIDE[0] <= b.size[0] <= CUBOID_SIDE[1]
            assert b.height == CUBOID_HEIGHT
        else:
            assert b.kind == "cylinder"
            assert CYLINDER_RADIUS[0] <= b.radius <= CYLINDER_RADIUS[1]
            assert CYLINDER_HEIGHT[0] <= b.height <= CYLINDER_HEIGHT[1]
    if n > 0:
        assert visible_fraction(s) == 0.0
        obs = render(s)
        assert not obs.target_mask.any() and obs.amodal_mask.any()


def test_same_seed_same_scene_across_processes():
    here = [json.dumps(generate_scene(n, 42, camera_jitter=True).to_dict()) for n in (2, 8)]
    code = ("import json, laxray; print(json.dumps([json.dumps(laxray.generate_scene(n, 42, "
            "camera_jitter=True).to_dict()) for n in (2, 8)]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out) == here
    assert generate_scene(4, 1).to_dict() != generate_scene(4, 2).to_dict()


def test_max_visible_allows_partly_visible_targets():
    fracs = [visible_fraction(generate_scene(2, s, max_visible=0.5)) for s in range(20)]
    assert all(f <= 0.5 for f in fracs)
    assert any(f > 0 for f in fracs)


def test_jitter_moves_the_camera_but_keeps_the_floor_in_view():
    a = generate_scene(4, 3)
    b = generate_scene(4, 3, camera_jitter=True)
    assert a.camera != b.camera
    for seed in range(10):
        cam = generate_scene(2, seed, camera_jitter=True).camera
        hw = 0.3
        assert cam.sees([[-hw, 0, 0], [hw, 0, 0], [-hw, 0.6, 0], [hw, 0.6, 0]])
    assert Camera.default().sees([[-0.3, 0, 0], [0.3, 0, 0], [-0.3, 0.6, 0], [0.3, 0.6, 0]],
                                 margin=2.0)


def test_target_aspect_sizes():
    for aspect, ratio in (("1:2", 0.5), ("1:1", 1.0), ("2:1", 2.0), ("3:1", 3.0), ("4:1", 4.0)):
        sx, sy, h = target_size_from_aspect(aspect)
        assert sx / h == pytest.approx(ratio)
        assert sx * sy * h == pytest.approx(0.07**3)
    s = generate_scene(4, 0, target_aspect="2:1")
    assert s.target.size[0] / s.target.height == pytest.approx(2.0)
    with pytest.raises(ValueError, match="W:H"):
        target_size_from_aspect("wide")


def test_bad_arguments_and_impossible_requests():
    with pytest.raises(ValueError, match="between 0 and 30"):
        generate_scene(31, 0)
    with pytest.raises(ValueError, match="without occluders"):
        generate_scene(0, 0)
    with pytest.raises(ValueError, match="integer"):
        generate_scene(2.5, 0)
    with pytest.raises(GenerationError):
        generate_scene(1, 0, max_layouts=3, cylinder_fraction=0.0)
    with pytest.raises(GenerationError, match="does not fit"):
        generate_scene(1, 0, target_size=(1.0, 1.0, 0.1))


def test_yaw_is_in_range():
    s = generate_scene(8, 5)
    for b in s.bodies:
        if b.kind == "box":
            assert 0 <= b.yaw <= math.pi


# ---------------------------------------------------------------------------------------------
# occluder distributions


def test_the_paper_distribution_is_the_default():
    from laxray.sim import PAPER_OCCLUDERS

    for seed in range(5):
        a = generate_scene(6, seed)
        b = generate_scene(6, seed, occluders=PAPER_OCCLUDERS)
        assert [x.shape.vertices.tolist() for x in a.bodies] == \
            [x.shape.vertices.tolist() for x in b.bodies]
        assert all(o.kind in ("box", "cylinder") for o in a.occluders)
        assert all(o.height == pytest.approx(0.10) for o in a.occluders if o.kind == "box")


def test_held_out_occluders_differ_from_the_paper():
    from laxray.render import visible_fraction
    from laxray.sim import HELD_OUT_OCCLUDERS

    kinds, tall = set(), 0
    for seed in range(12):
        s = generate_scene(6, seed, occluders=HELD_OUT_OCCLUDERS)
        assert visible_fraction(s) == 0.0
        kinds |= {o.kind for o in s.occluders}
        tall += sum(o.height > 0.2 for o in s.occluders)
        for o in s.occluders:
            if o.kind == "prism":
                assert 3 <= len(o.footprint) <= 6
    assert kinds == {"box", "cylinder", "prism"} and tall > 0
    again = generate_scene(6, 4, occluders=HELD_OUT_OCCLUDERS)
    assert again.to_dict() == generate_scene(6, 4, occluders=HELD_OUT_OCCLUDERS).to_dict()


def test_deep_occluders_are_the_papers_with_oblong_boxes():
    from laxray.render import visible_fraction
    from laxray.sim import OCCLUDER_SETS

    ratios = []
    for seed in range(8):
        deep = generate_scene(6, seed, occluders=OCCLUDER_SETS["deep"])
        paper = generate_scene(6, seed)
        assert visible_fraction(deep) == 0.0
        assert {o.kind for o in deep.occluders} <= {"box", "cylinder"}
        ratios += [o.size[1] / o.size[0] for o in deep.occluders if o.kind == "box"]
        assert all(o.size[0] == o.size[1] for o in paper.occluders if o.kind == "box")
    assert min(ratios) >= 0.4 - 1e-9 and max(ratios) <= 2.5 + 1e-9
    assert min(ratios) < 0.8 and max(ratios) > 1.5


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"cuboid_side": (0.1, 0.05)}, "cuboid_side"),
    ({"cuboid_depth": (0.0, 2.0)}, "cuboid_depth"),
    ({"prism_vertices": (2, 5)}, "prism_vertices"),
    ({"prism_fraction": 1.5}, "prism_fraction"),
])
def test_occluder_spec_refuses_bad_ranges(kwargs, message):
    from laxray.sim import OccluderSpec

    with pytest.raises(ValueError, match=message):
        OccluderSpec(**kwargs)


def test_cli_target_aspect_and_occluder_set(tmp_path, capsys):
    import json

    from laxray.cli import main
    from laxray.sim import target_size_from_aspect

    out = tmp_path / "s.json"
    argv = ["scene", "--occluders", "5", "--seed", "2", "--target-aspect", "2:1",
            "--occluder-set", "held-out", "-o", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    target = next(b for b in d["bodies"] if b["id"] == d["target_id"])
    sx, sy, h = target_size_from_aspect("2:1")
    assert target["size"] == pytest.approx([sx, sy]) and target["height"] == pytest.approx(h)
    capsys.readouterr()
    for bad, fragment in ((["--target-aspect", "wide"], "W:H"),
                          (["--target-aspect", "1:2", "--target-size", ".1", ".1", ".1"],
                           "either --target-size or --target-aspect"),
                          (["--occluder-set", "mine"], "invalid choice")):
        target = tmp_path / "never.json"
        code = main(["scene", "--occluders", "5", "--seed", "2", *bad, "-o", str(target)])
        err = capsys.readouterr().err
        assert code == 2 and fragment in err and "Traceback" not in err
        assert not target.exists()
