"""The benchmark: tasks and seeds, the result store, resume after a kill, identical backends,
the table, and the ``laxray benchmark`` command's refusals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from laxray.bench import (
    Interrupted,
    ResultStore,
    benchmark,
    make_tasks,
    pending,
    run,
    run_task,
    scene_seed,
)
from laxray.bench import runner as runner_mod
from laxray.bench.report import cells, markdown
from laxray.cli import main

#: Fields of an episode record that say how long it took or where it ran, not what happened.
TIMING = {"decision_times", "wall_time", "host", "pid"}

#: A small benchmark: two policies (one of them the oracle), two counts, three scenes.
SMALL = {"policies": ["dar", "oracle"], "counts": [2, 4], "scenes": 3, "seed": 11}


def outcome(records: list[dict]) -> dict[str, dict]:
    """Records by key, without their timing fields."""
    from laxray.bench.store import episode_key

    return {episode_key(r): {k: v for k, v in r.items() if k not in TIMING} for r in records}


def table_of(folder: Path) -> str:
    """The table part of ``table.md`` (its header says how much this invocation computed)."""
    text = (folder / "table.md").read_text()
    return text[text.index("| occluders"):]


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("serial")
    benchmark(out, workers=1, progress=False, **SMALL)
    return out


def test_scene_seeds_are_fixed_and_distinct() -> None:
    assert scene_seed(0, 2, 0) == scene_seed(0, 2, 0)
    seeds = {scene_seed(r, c, i) for r in range(3) for c in (2, 4, 6, 8) for i in range(50)}
    assert len(seeds) == 3 * 4 * 50
    tasks = make_tasks(["dar", "der-1"], [2, 4], 2, 5)
    assert len(tasks) == 8 and len({t.key for t in tasks}) == 8
    # every policy sees the same scene for the same (count, index)
    by_scene = {(t.occluders, t.index): set() for t in tasks}
    for t in tasks:
        by_scene[(t.occluders, t.index)].add(t.scene_seed)
    assert all(len(s) == 1 for s in by_scene.values())


def test_serial_run_writes_every_file(serial: Path) -> None:
    recs = list(ResultStore(serial).records())
    assert len(recs) == 2 * 2 * 3
    for name in ("summary.csv", "table.md", "plot.png"):
        assert (serial / name).stat().st_size > 0
    md = table_of(serial)
    assert "oracle (sees the scene)" in md and "mean success" in md
    csv_lines = (serial / "summary.csv").read_text().splitlines()
    assert csv_lines[0].startswith("policy,occluders,episodes,successes")
    assert len(csv_lines) == 1 + 2 * 2
    r = recs[0]
    for field in ("policy", "occluders", "scene_seed", "success", "steps", "actions",
                  "decision_times", "visible"):
        assert field in r
    assert len(r["actions"]) == r["steps"] == len(r["visible"])


def test_oracle_bounds_the_policy(serial: Path) -> None:
    table = cells(list(ResultStore(serial).records()), SMALL["policies"], SMALL["counts"])
    for c in SMALL["counts"]:
        assert table[("oracle", c)].success_rate >= table[("dar", c)].success_rate
    recs = list(ResultStore(serial).records())
    by = {(r["policy"], r["scene_seed"]): r for r in recs}
    for (p, s), r in by.items():
        if p == "dar" and r["success"]:
            o = by[("oracle", s)]
            assert o["success"] and o["steps"] <= r["steps"]


def test_rerun_computes_nothing(serial: Path, tmp_path: Path) -> None:
    before = (serial / "episodes.jsonl").read_bytes()
    res = benchmark(serial, workers=1, progress=False, **SMALL)
    assert res.computed == 0
    assert (serial / "episodes.jsonl").read_bytes() == before


def test_pool_gives_the_serial_episodes(serial: Path, tmp_path: Path) -> None:
    res = benchmark(tmp_path, workers=2, progress=False, **SMALL)
    assert res.computed == 12
    assert outcome(list(ResultStore(tmp_path).records())) == \
        outcome(list(ResultStore(serial).records()))
    assert table_of(tmp_path) == table_of(serial)


def test_ray_gives_the_pool_episodes(serial: Path, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    small = {**SMALL, "policies": ["dar"], "counts": [2]}
    pool = tmp_path / "pool"
    benchmark(pool, workers=2, progress=False, **small)
    try:
        benchmark(tmp_path / "ray", backend="ray", progress=False, **small)
    finally:
        ray.shutdown()
    assert outcome(list(ResultStore(tmp_path / "ray").records())) == \
        outcome(list(ResultStore(pool).records()))


def test_a_torn_last_line_is_dropped_and_recomputed(serial: Path, tmp_path: Path) -> None:
    lines = (serial / "episodes.jsonl").read_bytes().splitlines(keepends=True)
    (tmp_path / "episodes.jsonl").write_bytes(b"".join(lines[:5]) + lines[5][:40])
    store = ResultStore(tmp_path)
    assert len(list(store.records())) == 5
    tasks = make_tasks(**SMALL)
    assert len(pending(tasks, store)) == 7
    res = benchmark(tmp_path, workers=1, progress=False, **SMALL)
    assert res.computed == 7
    assert table_of(tmp_path) == table_of(serial)


def test_ctrl_c_keeps_the_finished_episodes(serial: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    calls = {"n": 0}
    real = runner_mod.run_task

    def flaky(task):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(runner_mod, "run_task", flaky)
    store = ResultStore(tmp_path)
    with pytest.raises(Interrupted):
        run(make_tasks(**SMALL), store, workers=1)
    assert len(list(store.records())) == 3
    monkeypatch.setattr(runner_mod, "run_task", real)
    assert run(make_tasks(**SMALL), store, workers=1) == 9
    assert outcome(list(store.records())) == outcome(list(ResultStore(serial).records()))


def test_a_failing_episode_keeps_the_others(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    tasks = make_tasks(**SMALL)
    bad = tasks[2].key
    real = runner_mod.run_task

    def crash(task):
        if task.key == bad:
            raise RuntimeError("worker blew up")
        return real(task)

    monkeypatch.setattr(runner_mod, "run_task", crash)
    store = ResultStore(tmp_path)
    with pytest.raises(runner_mod.EpisodeFailed, match="worker blew up"):
        run(tasks, store, workers=1)
    assert len(list(store.records())) == 2


def test_kill_9_then_resume_gives_the_uninterrupted_table(serial: Path, tmp_path: Path) -> None:
    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "laxray", "benchmark", "--policies", *SMALL["policies"],
            "--counts", *map(str, SMALL["counts"]), "--scenes", str(SMALL["scenes"]),
            "--seed", str(SMALL["seed"]), "--out", str(out), "--workers", "2",
            "--no-progress"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    episodes = out / "episodes.jsonl"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if episodes.exists() and len(episodes.read_bytes().splitlines()) >= 3:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-run
    finally:
        proc.wait()
    kept = len(list(ResultStore(out).records()))
    assert 3 <= kept < 12
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"computed {12 - kept} episodes" in done.stdout
    keys = [json.loads(line)["policy"] + str(json.loads(line)["scene_seed"])
            for line in episodes.read_text().splitlines()]
    assert len(keys) == len(set(keys)) == 12
    assert table_of(out) == table_of(serial)
    assert outcome(list(ResultStore(out).records())) == \
        outcome(list(ResultStore(serial).records()))


def test_cli_prints_the_table(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "cli"
    argv = ["benchmark", "--policies", "uniform", "--counts", "2", "--scenes", "2", "--out",
            str(out), "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "| occluders | uniform |" in first and "computed 2 episodes" in first
    assert main(argv) == 0
    assert "computed 0 episodes" in capsys.readouterr().out
    one = ["benchmark", "--policies", "uniform", "--counts", "2", "--scenes", "3", "--out",
           str(out), "--workers", "1", "--no-progress"]
    assert main(one) == 0
    assert "computed 1 episode in" in capsys.readouterr().out


def test_an_unknown_policy_lists_every_known_one(tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    assert main(["benchmark", "--policies", "bogus", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    known = err.split("known: ", 1)[1]
    for name in ("default", "dar", "uniform", "reveal", "der-N", "oracle"):
        assert name in known


@pytest.mark.parametrize(
    ("args", "fragment"),
    [(["--policies", "bogus"], "bogus"),
     (["--counts", "0"], "between 1 and 20"),
     (["--counts", "21"], "between 1 and 20"),
     (["--counts", "two"], "integer"),
     (["--scenes", "0"], "positive integer"),
     (["--quick", "--scenes", "3"], "either --quick or --scenes"),
     (["--address", "ray://x:1"], "--address is for --backend ray")],
)
def test_cli_refuses_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str],
                               fragment: str) -> None:
    out = tmp_path / "never"
    code = main(["benchmark", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert fragment in err and "Traceback" not in err
    assert not out.exists()


def test_cli_refuses_an_unwritable_out(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    for out in (blocker, blocker / "below"):
        assert main(["benchmark", "--out", str(out), "--scenes", "1"]) == 2
        err = capsys.readouterr().err
        assert "--out" in err and "not a folder" in err
    assert blocker.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_cli_refuses_ray_when_it_is_missing(tmp_path: Path, capsys: pytest.CaptureFixture,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import laxray.bench as bench

    monkeypatch.setattr(bench, "ray_available", lambda: False)
    out = tmp_path / "never"
    assert main(["benchmark", "--backend", "ray", "--out", str(out)]) == 2
    assert "pip install 'laxray[ray]'" in capsys.readouterr().err
    assert not out.exists()


def test_run_task_is_deterministic() -> None:
    t = make_tasks(["der-1"], [4], 1, 3)[0]
    a, b = run_task(t), run_task(t)
    assert outcome([a]) == outcome([b])


def test_markdown_layout() -> None:
    recs = [{"policy": "dar", "occluders": 2, "success": True, "steps": 2, "end": "revealed",
             "decision_times": [0.01, 0.02]},
            {"policy": "dar", "occluders": 2, "success": False, "steps": 10, "end": "budget",
             "decision_times": [0.01]}]
    table = cells(recs, ["dar"], [2])
    assert table[("dar", 2)].success_rate == 0.5
    assert table[("dar", 2)].mean_steps == 2.0  # steps over successful episodes only
    md = markdown(table, ["dar"], [2])
    assert "| 2 | 50.0 % (2.00 +- 0.00) |" in md


def test_worlds_never_mix_in_one_folder(tmp_path: Path) -> None:
    from laxray.bench import check_folder
    from laxray.bench.store import episode_key
    from laxray.sim.world import parse_world_spec, world_spec

    out = tmp_path / "foss"
    res = benchmark(out, ["dar"], [2], 1, workers=1, progress=False)
    assert res.computed == 1
    check_folder(out, "")  # the same world: fine
    spec = world_spec("mujoco", friction=0.3)
    assert spec == "mujoco:friction=0.3"
    assert parse_world_spec(spec) == ("mujoco", {"friction": 0.3})
    assert parse_world_spec(world_spec("mujoco", friction_range=(0.15, 0.6))) == \
        ("mujoco", {"friction_range": (0.15, 0.6)})
    with pytest.raises(ValueError, match="another world .*foss.*give another --out"):
        check_folder(out, spec)
    with pytest.raises(ValueError, match="another world"):
        benchmark(out, ["dar"], [2], 1, workers=1, progress=False, world=spec)
    rec = next(iter(ResultStore(out).records()))
    assert "world" not in rec  # FOSS records keep their old form and key
    assert episode_key({**rec, "world": spec}) != episode_key(rec)
    assert "- world: foss" in (out / "table.md").read_text()


@pytest.mark.parametrize(("args", "fragment"), [
    (["--friction", "0.3"], "are for --world mujoco"),
    (["--friction-range", "0.2", "0.6"], "are for --world mujoco"),
    (["--world", "mujoco", "--friction", "0.3", "--friction-range", "0.2", "0.6"],
     "either --friction or --friction-range"),
    (["--world", "mujoco", "--friction-range", "0.6", "0.2"], "LO must not exceed HI"),
    (["--world", "mujoco", "--friction", "-1"], "positive"),
    (["--world", "bullet"], "invalid choice"),
])
def test_bad_world_options_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture, args,
                                  fragment) -> None:
    out = tmp_path / "never"
    assert main(["benchmark", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
    assert len([s for s in err.splitlines() if s.startswith("laxray: error")]) == 1
    assert not out.exists()


def test_a_mujoco_benchmark_runs_in_a_worker_pool(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    import subprocess
    import sys

    out = tmp_path / "mj"
    cmd = [sys.executable, "-m", "laxray", "benchmark", "--world", "mujoco", "--friction",
           "0.3", "--counts", "2", "--scenes", "1", "--policies", "dar", "oracle",
           "--workers", "2", "--no-progress", "--out", str(out)]
    # the workers are fresh processes: a forked one would inherit the parent's GL context
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    recs = list(ResultStore(out).records())
    assert sorted(r["policy"] for r in recs) == ["dar", "oracle"]
    for r in recs:
        assert r["world"] == "mujoco:friction=0.3"
        assert r["world_params"]["name"] == "mujoco" and r["world_params"]["friction"] == 0.3
        assert len(r["physics"]) == r["steps"]
    assert "- world: mujoco (friction 0.3)" in (out / "table.md").read_text()


def test_mujoco_releases_never_mix_in_one_folder(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import laxray.bench as bench
    from laxray.bench import check_folder

    spec = "mujoco:friction=0.3"
    rec = {"policy": "dar", "perception": "exact", "fusion": "min", "occluders": 2,
           "index": 0, "scene_seed": 1, "max_steps": 10, "success_at": 0.9, "world": spec,
           "success": True, "steps": 1, "world_params": {"name": "mujoco", "mujoco": "4.0.1"}}
    ResultStore(tmp_path).append(rec)
    monkeypatch.setattr(bench, "installed_mujoco", lambda: "4.0.1")
    check_folder(tmp_path, spec)  # the same release: fine
    monkeypatch.setattr(bench, "installed_mujoco", lambda: "4.2.0")
    with pytest.raises(ValueError, match=r"mujoco 4\.0\.1, and this environment has mujoco "
                                         r"4\.2\.0.*give another --out"):
        check_folder(tmp_path, spec)
    check_folder(tmp_path / "new", spec)  # an empty folder: fine
