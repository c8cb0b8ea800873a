"""Named benchmark conditions and the robustness suite: every condition builds its scenes,
conditions compose with --noise and --world as documented, an unknown one exits 2 naming the
known ones, two conditions' episodes never mix in one folder, and the suite's table is built
from its records."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from laxray.bench import ResultStore, benchmark, check_folder, make_tasks, run_task
from laxray.bench.conditions import CONDITIONS, SUITE_CONDITIONS, get_condition
from laxray.bench.report import Cell
from laxray.bench.suite import condition_folder, markdown, robustness_table, suite
from laxray.camera import Camera
from laxray.cli import main
from laxray.cli.bench import default_out
from laxray.render import visible_fraction
from laxray.sim.generate import HELD_OUT_OCCLUDERS, generate_scene, target_size_from_aspect

SEED = 1234


def _target(scene):
    return next(b for b in scene.bodies if b.id == scene.target_id)


def _same_bodies(a, b) -> bool:
    return [(x.kind, x.shape.bounds, x.height) for x in a.bodies] == \
        [(x.kind, x.shape.bounds, x.height) for x in b.bodies]


def _default_camera(scene) -> Camera:
    s = scene.shelf
    return Camera.default(s.width, s.depth, s.height)


@pytest.mark.parametrize("name", list(CONDITIONS))
def test_every_condition_builds_its_scenes(name: str) -> None:
    cond = get_condition(name)
    scene = cond.scene(6, SEED)
    paper = generate_scene(6, SEED)
    assert len(scene.bodies) == 7
    assert visible_fraction(scene) == 0.0  # the target starts hidden, as in the paper's
    target = _target(scene)
    moved = not np.allclose(scene.camera.position, _default_camera(scene).position)
    if cond.target_aspect:
        sx, sy, h = target_size_from_aspect(cond.target_aspect)
        assert target.size == pytest.approx((sx, sy)) and target.height == pytest.approx(h)
        w, h_ratio = (float(v) for v in cond.target_aspect.split(":"))
        assert target.size[0] / target.height == pytest.approx(w / h_ratio)
        assert target.size != pytest.approx(_target(paper).size)
    else:
        assert target.size == pytest.approx((0.07, 0.07)) and target.height == 0.07
    if cond.occluder_set == "held-out":
        assert cond.generator_options()["occluders"] is HELD_OUT_OCCLUDERS
        # held-out kinds are drawn: prisms, and bodies taller than any of the paper's 0.20 m
        kinds = [(b.kind, b.height) for s in range(4) for b in cond.scene(8, s).bodies]
        assert any(k == "prism" for k, _ in kinds) and max(h for _, h in kinds) > 0.20
    else:
        assert all(b.kind != "prism" for b in scene.bodies)
    assert moved == cond.camera_jitter
    if not (cond.target_aspect or cond.occluder_set != "paper" or cond.camera_jitter):
        assert _same_bodies(scene, paper)  # only the sensor or the world differs
    tasks = make_tasks(["dar", "oracle"], [6], 1, 0, condition=name)
    dar, oracle = tasks
    assert dar.noise == cond.noise and oracle.noise == ""  # the oracle sees the true scene
    assert dar.world == oracle.world == cond.world
    assert dar.condition == oracle.condition == ("" if name == "paper" else name)


def test_the_conditions_are_the_issues() -> None:
    assert list(CONDITIONS) == ["paper", "aspect-1:2", "aspect-2:1", "aspect-3:1",
                                "aspect-4:1", "held-out-shapes", "camera-jitter", "primesense",
                                "mujoco", "hard", "deep-boxes"]
    assert list(SUITE_CONDITIONS) == [n for n in CONDITIONS if n not in ("mujoco", "deep-boxes")]
    assert get_condition("deep-boxes").training
    assert get_condition("primesense").noise == "primesense"
    assert get_condition("mujoco").world == "mujoco:friction=0.3"
    hard = get_condition("hard")
    assert (hard.occluder_set, hard.camera_jitter, hard.noise) == ("held-out", True,
                                                                   "primesense")


def test_the_paper_condition_keeps_old_keys_and_conditions_share_seeds() -> None:
    old = make_tasks(["dar", "oracle"], [2, 4], 2, 3)
    assert make_tasks(["dar", "oracle"], [2, 4], 2, 3, condition="paper") == old
    keys = {t.key for t in old}
    for name in CONDITIONS:
        if name == "paper":
            continue
        tasks = make_tasks(["dar", "oracle"], [2, 4], 2, 3, condition=name)
        assert [t.scene_seed for t in tasks] == [t.scene_seed for t in old]
        assert not keys & {t.key for t in tasks}
        assert all(f"condition={name}" in t.key for t in tasks)


def test_conditions_compose_with_noise_and_world() -> None:
    # --noise on a condition that has it already: the same tasks
    assert make_tasks(["dar"], [2], 1, 0, noise="primesense", condition="primesense") == \
        make_tasks(["dar"], [2], 1, 0, condition="primesense")
    # --noise on a noiseless condition adds it, stored apart
    noisy = make_tasks(["dar"], [2], 1, 0, noise="primesense", condition="aspect-2:1")[0]
    assert noisy.noise == "primesense" and noisy.condition == "aspect-2:1"
    assert noisy.key != make_tasks(["dar"], [2], 1, 0, condition="aspect-2:1")[0].key
    # a world on a condition without one: the condition's scenes in that world
    t = make_tasks(["dar"], [2], 1, 0, world="mujoco:friction=0.5", condition="hard")[0]
    assert (t.world, t.condition) == ("mujoco:friction=0.5", "hard")
    # a condition with a world of its own refuses another
    with pytest.raises(ValueError, match="runs in its own world"):
        make_tasks(["dar"], [2], 1, 0, world="mujoco:friction=0.5", condition="mujoco")
    with pytest.raises(ValueError, match="unknown condition 'bogus' .known: paper, "):
        make_tasks(["dar"], [2], 1, 0, condition="bogus")


def test_default_folders() -> None:
    assert default_out("") == "laxray-bench"
    assert default_out("", "aspect-1:2") == "laxray-bench-aspect-1-2"
    assert default_out("", "held-out-shapes") == "laxray-bench-held-out-shapes"
    # laxray-bench-mujoco is --world mujoco's folder: the condition's is another
    assert default_out("mujoco:friction=0.3", "mujoco") == "laxray-bench-condition-mujoco"
    assert default_out("mujoco", "") == "laxray-bench-mujoco"
    assert default_out("mujoco:friction=0.3", "hard") == \
        "laxray-bench-hard-mujoco-friction-0.3"


@pytest.mark.parametrize("args", [["benchmark", "--condition", "bogus"],
                                  ["suite", "--conditions", "paper", "bogus"]])
def test_an_unknown_condition_exits_2_naming_the_known_ones(
        tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str]) -> None:
    out = tmp_path / "never"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("laxray: error")]
    assert len(errors) == 1 and "unknown condition 'bogus'" in errors[0]
    assert "Traceback" not in err
    known = errors[0].split("known: ", 1)[1]
    for name in CONDITIONS:
        assert name in known
    assert not out.exists()


@pytest.mark.parametrize("args", [["--world", "foss"], ["--world", "mujoco"],
                                  ["--friction", "0.5"]])
def test_the_mujoco_condition_refuses_another_world(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture,
                                                    args: list[str]) -> None:
    out = tmp_path / "never"
    assert main(["benchmark", "--condition", "mujoco", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--condition mujoco runs in its own world (mujoco:friction=0.3)" in err
    assert "Traceback" not in err and not out.exists()


def test_two_conditions_never_mix_in_one_folder(tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "jitter"
    res = benchmark(out, ["dar"], [2], 1, workers=1, progress=False, condition="camera-jitter")
    assert res.computed == 1
    rec = next(iter(ResultStore(out).records()))
    assert rec["condition"] == "camera-jitter" and "noise" not in rec
    assert "- condition: camera-jitter (" in (out / "table.md").read_text()
    check_folder(out, "", "camera-jitter")  # the same kind: fine
    with pytest.raises(ValueError, match="another condition .*camera-jitter.*give another"):
        check_folder(out, "", "")
    with pytest.raises(ValueError, match="another condition"):
        benchmark(out, ["dar"], [2], 1, workers=1, progress=False, condition="primesense")
    with pytest.raises(ValueError, match="another condition"):
        benchmark(out, ["dar"], [2], 1, workers=1, progress=False)  # the paper's
    argv = ["benchmark", "--condition", "hard", "--policies", "dar", "--counts", "2",
            "--scenes", "1", "--workers", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "holds episodes of another condition" in err and "Traceback" not in err
    assert len(list(ResultStore(out).records())) == 1  # nothing was added
    # a paper folder refuses a condition too, and keeps its records in their old form
    paper = tmp_path / "paper"
    benchmark(paper, ["dar"], [2], 1, workers=1, progress=False)
    assert "condition" not in next(iter(ResultStore(paper).records()))
    with pytest.raises(ValueError, match="another condition .*foss.*give another --out"):
        check_folder(paper, "", "aspect-3:1")


def test_run_task_draws_the_conditions_scene(monkeypatch: pytest.MonkeyPatch) -> None:
    import laxray.search as search_mod

    seen = []
    real = search_mod.search

    def spy(scene, *args, **kwargs):
        seen.append(scene)
        return real(scene, *args, **kwargs)

    monkeypatch.setattr(search_mod, "search", spy)
    task = make_tasks(["dar"], [4], 1, 7, condition="aspect-4:1")[0]
    rec = run_task(task)
    assert rec["condition"] == "aspect-4:1"
    want = get_condition("aspect-4:1").scene(4, task.scene_seed)
    assert len(seen) == 1 and _same_bodies(seen[0], want)
    assert _target(seen[0]).size[0] == pytest.approx(0.14)


def test_a_mujoco_condition_episode(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    import subprocess
    import sys

    out = tmp_path / "mj"
    # in a fresh interpreter, as MuJoCo's renderer wants a GL context of its own
    cmd = [sys.executable, "-m", "laxray", "benchmark", "--condition", "mujoco", "--counts",
           "2", "--scenes", "1", "--policies", "dar", "--workers", "1", "--no-progress",
           "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rec = next(iter(ResultStore(out).records()))
    assert rec["condition"] == "mujoco" and rec["world"] == "mujoco:friction=0.3"
    assert rec["world_params"]["friction"] == 0.3 and len(rec["physics"]) == rec["steps"]
    table = (out / "table.md").read_text()
    assert "- world: mujoco (friction 0.3)" in table and "- condition: mujoco (" in table


def _rec(policy: str, occluders: int, success: bool) -> dict:
    return {"policy": policy, "occluders": occluders, "success": success,
            "steps": 2 if success else 10, "end": "revealed" if success else "budget",
            "decision_times": [0.01]}


def test_robustness_table_layout() -> None:
    records = {"paper": [_rec("dar", 2, True), _rec("dar", 8, True), _rec("dar", 8, False),
                         _rec("oracle", 2, True), _rec("oracle", 8, True)],
               "hard": [_rec("dar", 2, False), _rec("dar", 8, False),
                        _rec("oracle", 2, True), _rec("oracle", 8, False)]}
    table = robustness_table(records, ["dar", "oracle"], [2, 8])
    assert table[("dar", "paper")].mean_success == pytest.approx(0.75)  # (100 % + 50 %) / 2
    assert table[("dar", "paper")].success_at(8) == 0.5
    assert table[("oracle", "hard")].mean_success == 0.5
    assert isinstance(table[("dar", "hard")].per_count[2], Cell)
    md = markdown(table, ["dar", "oracle"], ["paper", "hard"], [2, 8])
    assert "Mean success over 2, 8 occluders:" in md and "Success with 8 occluders:" in md
    assert "| dar | 75.0 % | 0.0 % |" in md and "| dar | 50.0 % | 0.0 % |" in md
    assert "| oracle (sees the scene) | 100.0 % | 50.0 % |" in md
    assert "- `hard`: held-out shapes + camera jitter + PrimeSense noise" in md


def test_the_suite_table_is_built_from_its_records(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "suite"
    small = {"policies": ["dar", "oracle"], "conditions": ["paper", "held-out-shapes"],
             "counts": [4], "scenes": 2, "seed": 5}
    res = suite(out, workers=1, progress=False, **small)
    assert res.computed == 2 * 2 * 2
    for name in ("table.md", "summary.csv", "plot.png"):
        assert (out / name).stat().st_size > 0
    for cond in small["conditions"]:
        folder = condition_folder(out, cond)
        recs = list(ResultStore(folder).records())
        assert len(recs) == 4 and (folder / "table.md").exists()
        assert {r.get("condition", "") for r in recs} == {"" if cond == "paper" else cond}
        for p in small["policies"]:
            wins = [r["success"] for r in recs if r["policy"] == p]
            assert res.table[(p, cond)].mean_success == pytest.approx(np.mean(wins))
    assert condition_folder(out, "held-out-shapes").name == "held-out-shapes"
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert {(r["policy"], r["condition"], r["occluders"]) for r in rows} == {
        (p, c, o) for p in small["policies"] for c in small["conditions"] for o in ("4", "mean")}
    for r in rows:
        cell = res.table[(r["policy"], r["condition"])]
        assert float(r["success_rate"]) == pytest.approx(cell.mean_success, abs=1e-4)
    md = (out / "table.md").read_text()
    assert "| policy | paper | held-out-shapes |" in md and res.markdown in md
    # resumed: nothing to compute, the same table
    again = suite(out, workers=1, progress=False, **small)
    assert again.computed == 0 and again.markdown == res.markdown
    # the command prints it
    argv = ["suite", "--policies", "dar", "oracle", "--conditions", "paper",
            "held-out-shapes", "--counts", "4", "--scenes", "2", "--seed", "5", "--workers",
            "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert res.markdown in printed and "computed 0 episodes" in printed


def test_the_suite_refuses_a_mixed_folder_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "suite"
    benchmark(condition_folder(out, "camera-jitter"), ["dar"], [2], 1, workers=1,
              progress=False)  # the paper's episodes where camera-jitter's go
    with pytest.raises(ValueError, match="another condition"):
        suite(out, ["dar"], ["paper", "camera-jitter"], [2], 1, workers=1, progress=False)
    assert not condition_folder(out, "paper").exists()


def test_an_interrupted_suite_keeps_its_episodes_and_resumes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from laxray.bench import Interrupted
    from laxray.bench import runner as runner_mod

    real = runner_mod.run_task
    calls = {"n": 0}

    def flaky(task):
        calls["n"] += 1
        if calls["n"] == 4:  # the second condition's second episode
            raise KeyboardInterrupt
        return real(task)

    out = tmp_path / "suite"
    small = {"policies": ["dar"], "conditions": ["paper", "aspect-2:1"], "counts": [2],
             "scenes": 2}
    monkeypatch.setattr(runner_mod, "run_task", flaky)
    with pytest.raises(Interrupted) as exc:
        suite(out, workers=1, progress=False, **small)
    assert exc.value.args[0] == 3  # every episode this invocation stored, over both conditions
    assert len(list(ResultStore(condition_folder(out, "paper")).records())) == 2
    assert len(list(ResultStore(condition_folder(out, "aspect-2:1")).records())) == 1
    monkeypatch.setattr(runner_mod, "run_task", real)
    assert suite(out, workers=1, progress=False, **small).computed == 1
