"""Ctrl-C, as a terminal sends it (SIGINT to the whole process group): one line on stderr, exit
status 130, no traceback, and a benchmark that resumes where it was."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.name != "posix", reason="process groups and SIGINT")


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "laxray", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _interrupt(proc: subprocess.Popen, ready, timeout: float = 120.0) -> tuple[int, str]:
    """Wait until ``ready()`` (or the timeout), then Ctrl-C the process group."""
    t0 = time.monotonic()
    while not ready() and proc.poll() is None and time.monotonic() - t0 < timeout:
        time.sleep(0.2)
    assert proc.poll() is None, f"finished before the interrupt: {proc.communicate()}"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _lines(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(s) for s in path.read_text().splitlines() if s.strip()]


def _check_one_line(rc: int, err: str) -> str:
    assert rc == 130, err
    assert "Traceback" not in err, err
    lines = [s for s in err.splitlines() if s.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("laxray: interrupted"), err
    return lines[0]


@pytest.mark.parametrize("workers", ["2", "1"])
def test_benchmark_interrupted_and_resumed(tmp_path: Path, workers: str) -> None:
    out = tmp_path / "bench"
    args = ["benchmark", "--counts", "2", "4", "--scenes", "6", "--policies", "dar", "der-1",
            "--out", str(out), "--workers", workers, "--no-progress"]
    episodes = out / "episodes.jsonl"
    rc, err = _interrupt(_start(args, tmp_path), lambda: len(_lines(episodes)) >= 2)
    line = _check_one_line(rc, err)
    assert "run the same command to resume" in line
    kept = _lines(episodes)
    assert 2 <= len(kept) < 24
    done = subprocess.run([sys.executable, "-m", "laxray", *args], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    recs = _lines(episodes)
    keys = {(r["policy"], r["occluders"], r["index"]) for r in recs}
    assert len(recs) == len(keys) == 24  # every episode once: the kept ones were not redone
    assert recs[:len(kept)] == kept


def test_search_interrupted(tmp_path: Path) -> None:
    scene = tmp_path / "s.json"
    subprocess.run([sys.executable, "-m", "laxray", "scene", "--occluders", "8", "--seed", "3",
                    "-o", str(scene)], check=True, capture_output=True)
    # a short search first compiles the numba kernels the search needs (a clean checkout has
    # none on disk, and on a loaded machine their compiling can outlast the 4 s below: a
    # Ctrl-C inside llvmlite's compiler is not the search's to catch)
    subprocess.run([sys.executable, "-m", "laxray", "search", str(scene), "--policy", "der-1",
                    "--max-steps", "1"], cwd=tmp_path, check=True, capture_output=True,
                   timeout=600)
    # der-5 takes far longer than the interrupt's 4 s over its first decision (its lookahead
    # grows with the power of 5), so the interrupt lands inside the search's own work
    proc = _start(["search", str(scene), "--policy", "der-5", "--success", "1"], tmp_path)
    t0 = time.monotonic()
    rc, err = _interrupt(proc, lambda: time.monotonic() - t0 > 4.0)
    _check_one_line(rc, err)
