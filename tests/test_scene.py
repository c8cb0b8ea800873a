"""Scene files: round trips and every refusal the loader promises."""

from __future__ import annotations

import copy
import json
import os

import pytest
from conftest import box, cyl, make_scene, prism
from hypothesis import given
from hypothesis import strategies as st

from laxray import Scene, SceneError, generate_scene, load_scene, save_scene


@pytest.fixture
def good() -> dict:
    s = make_scene([box(1, -0.1, 0.2, yaw=0.3), cyl(2, 0.1, 0.25),
                    prism(3, [(0.0, 0.4), (0.1, 0.4), (0.05, 0.5)]),
                    box(4, 0.0, 0.55, sx=0.07, sy=0.07, h=0.07)], target_id=4)
    return s.to_dict()


def test_round_trip_dict_and_file(good, tmp_path):
    s = Scene.from_dict(good)
    assert s.to_dict() == good
    p = save_scene(s, tmp_path / "s.json")
    assert load_scene(p).to_dict() == good
    assert [f.name for f in tmp_path.iterdir()] == ["s.json"]  # no temporary file left


@given(st.integers(0, 5000), st.sampled_from([0, 2, 8]), st.booleans())
def test_generated_scenes_round_trip(seed, n, jitter):
    s = generate_scene(n, seed, camera_jitter=jitter, max_visible=0.0 if n else 1.0)
    d = json.loads(json.dumps(s.to_dict()))
    assert Scene.from_dict(d).to_dict() == s.to_dict()


def test_extra_fields_are_fine_and_color_optional(good):
    d = copy.deepcopy(good)
    d["comment"] = "hello"
    d["bodies"][0]["label"] = "mug"
    del d["bodies"][0]["color"]
    del d["bodies"][0]["yaw"]
    s = Scene.from_dict(d)
    assert s.body(1).yaw == 0.0
    assert s.body(1).color != (40, 190, 60)


def test_clockwise_prism_is_stored_counter_clockwise(good):
    d = copy.deepcopy(good)
    d["bodies"][2]["footprint"] = d["bodies"][2]["footprint"][::-1]
    s = Scene.from_dict(d)
    assert s.to_dict()["bodies"][2]["footprint"] == good["bodies"][2]["footprint"]


def edit(d: dict, fn) -> dict:
    d = copy.deepcopy(d)
    fn(d)
    return d


CASES = [
    (lambda d: d.update(format="other"), "unknown format"),
    (lambda d: d.update(version=2), "unsupported version"),
    (lambda d: d.pop("bodies"), "missing the field 'bodies'"),
    (lambda d: d.pop("camera"), "missing the field 'camera'"),
    (lambda d: d["shelf"].pop("depth"), "shelf is missing depth"),
    (lambda d: d["shelf"].update(width=-1), "shelf width must be a positive"),
    (lambda d: d["camera"].pop("fx"), "camera is missing fx"),
    (lambda d: d["camera"].update(camera_to_world=[[1, 0], [0, 1]]), "4 x 4"),
    (lambda d: d["bodies"][0].pop("center"), "body 1: a box needs 'center'"),
    (lambda d: d["bodies"][0].pop("height"), "body 1: missing field 'height'"),
    (lambda d: d["bodies"][0].update(size=[0.0, 0.05]), "body 1: box size must be positive"),
    (lambda d: d["bodies"][1].update(radius=-0.01), "body 2: cylinder radius must be positive"),
    (lambda d: d["bodies"][1].update(height=0), "body 2: height must be positive"),
    (lambda d: d["bodies"][1].update(kind="sphere"), "body 2: unknown kind 'sphere'"),
    (lambda d: d["bodies"][2].update(footprint=[[0, .4], [.1, .4], [0, .5], [.1, .5]]),
     "body 3: footprint is not convex"),
    (lambda d: d["bodies"][2].update(footprint=[[0, .4], [.1, .4]]), "body 3: footprint needs"),
    (lambda d: d["bodies"][1].update(center=[-0.1, 0.21]), "bodies 1 and 2 overlap"),
    (lambda d: d["bodies"][1].update(center=[0.29, 0.25]), "body 2 crosses the right wall"),
    (lambda d: d["bodies"][0].update(center=[-0.1, 0.01]), "body 1 sticks out of the open front"),
    (lambda d: d["bodies"][1].update(height=0.7), "body 2 is taller"),
    (lambda d: d["bodies"][1].update(id=1), "body id 1 is used twice"),
    (lambda d: d["bodies"][1].update(id=0), "id must be an integer >= 1"),
    (lambda d: d.pop("target_id"), "no target"),
    (lambda d: d.update(target_id=7), "target_id 7 names no body"),
    (lambda d: d.update(target_id=[3, 4]), "exactly one target"),
    (lambda d: d["bodies"][0].update(target=True), "two targets"),
    (lambda d: d["bodies"][0].update(center="here"), "body 1: center must be two finite"),
    (lambda d: d["bodies"][0].update(color=[300, 0, 0]), "body 1: color must be"),
]


@pytest.mark.parametrize(("change", "message"), CASES)
def test_refusals_name_the_problem(good, change, message):
    with pytest.raises(SceneError, match=None) as exc:
        Scene.from_dict(edit(good, change))
    assert message in str(exc.value)


def test_load_errors(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SceneError, match="not valid JSON"):
        load_scene(bad)
    arr = tmp_path / "arr.json"
    arr.write_text("[]")
    with pytest.raises(SceneError, match="JSON object"):
        load_scene(arr)


def test_save_is_atomic_on_failure(tmp_path, good, monkeypatch):
    s = Scene.from_dict(good)
    p = tmp_path / "s.json"
    save_scene(s, p)
    before = p.read_text()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        save_scene(s.with_bodies(s.bodies[:-1] + s.bodies[-1:]), p)
    assert p.read_text() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == ["s.json"]


def test_target_without_color_is_green(good):
    d = copy.deepcopy(good)
    del d["bodies"][3]["color"]
    assert Scene.from_dict(d).target.color == (40, 190, 60)


def test_numbers_must_be_numbers(good):
    for change, message in [(lambda d: d["shelf"].update(width=True), "shelf width"),
                            (lambda d: d["camera"].update(fx="230"), "camera fx"),
                            (lambda d: d["camera"].update(width=True), "camera width")]:
        with pytest.raises(SceneError) as exc:
            Scene.from_dict(edit(good, change))
        assert message in str(exc.value)


def test_negative_zero_does_not_change_the_camera(good):
    d = copy.deepcopy(good)
    d["camera"]["camera_to_world"] = [[abs(v) if v == 0 else v for v in row]
                                      for row in d["camera"]["camera_to_world"]]
    assert Scene.from_dict(d).camera == Scene.from_dict(good).camera


def test_saved_files_follow_the_umask(good, tmp_path):
    old = os.umask(0o022)
    try:
        p = save_scene(Scene.from_dict(good), tmp_path / "s.json")
    finally:
        os.umask(old)
    assert p.stat().st_mode & 0o777 == 0o644
