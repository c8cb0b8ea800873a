"""The result store: one JSON line per finished episode, appended, never rewritten.

A run that is killed (Ctrl-C, ``kill -9``, a crashed worker) keeps every line written before;
a line cut short by the kill is dropped when the store is opened again, and the same command
then computes only what is missing. Each line is written with a single ``write`` on a file
opened for appending, then flushed to disk.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

EPISODES = "episodes.jsonl"


def episode_key(rec: dict[str, Any]) -> str:
    """The identity of an episode: what was run on which scene, not how long it took.

    A sensor-noise model (``rec["noise"]``, e.g. ``"primesense"``) and a world other than FOSS
    (``rec["world"]``, e.g. ``"mujoco:friction=0.3"``) and a condition other than the paper's
    (``rec["condition"]``, e.g. ``"held-out-shapes"``) are part of it when set; records
    without them (noiseless FOSS episodes of the paper's scenes, and every record written
    before the options) keep their key.
    """
    key = "|".join(str(rec[k]) for k in ("policy", "perception", "fusion", "occluders",
                                          "index", "scene_seed", "max_steps", "success_at"))
    for extra in ("noise", "world", "condition"):
        if rec.get(extra):
            key += f"|{extra}={rec[extra]}"
    return key


def run_key(rec: dict[str, Any]) -> tuple[str, str]:
    """What a result folder holds one kind of: ``(world, condition)`` of an episode, the world
    it ran in (``""``: FOSS) and its condition (``""``: the paper's scenes)."""
    return str(rec.get("world") or ""), str(rec.get("condition") or "")


class ResultStore:
    """Append-only JSONL of episode records in ``folder/episodes.jsonl``.

    Parameters
    ----------
    folder : str or os.PathLike
        Created if missing.
    """

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self.path = self.folder / EPISODES
        self.folder.mkdir(parents=True, exist_ok=True)
        self._repair()

    def _repair(self) -> None:
        """Cut a last line left unfinished by a kill, so appends start on a fresh line."""
        if not self.path.exists():
            return
        with open(self.path, "rb+") as fh:
            data = fh.read()
            if data and not data.endswith(b"\n"):
                cut = data.rfind(b"\n") + 1
                fh.truncate(cut)

    def records(self) -> Iterator[dict[str, Any]]:
        """Every complete record, in the order written (unreadable lines are skipped)."""
        if not self.path.exists():
            return
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                line = line.strip()
                if not line:
                    continue
                try:
                    yield json.loads(line)
                except json.JSONDecodeError:
                    continue

    def done(self) -> set[str]:
        """Keys of the episodes already stored."""
        return {episode_key(r) for r in self.records()}

    def append(self, rec: dict[str, Any]) -> None:
        """Write one record as one line, durably."""
        line = (json.dumps(rec, separators=(",", ":")) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
            os.fsync(fd)
        finally:
            os.close(fd)

    def extend(self, recs: Iterable[dict[str, Any]]) -> None:
        """Append several records."""
        for r in recs:
            self.append(r)
