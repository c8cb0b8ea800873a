"""The JSON files the policies' learned models are kept in (the risk model, the pose weights):
written whole or not at all, and read with a message that names the file and the problem."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def write_json(path: str | os.PathLike, d: dict[str, Any]) -> Path:
    """Write ``d`` as JSON to ``path`` through a ``.part`` file and a rename, so that a
    failure leaves the old file or none, never half a file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(d, indent=1) + "\n")
    os.replace(tmp, path)
    return path


def read_json(path: str | os.PathLike, kind: str) -> dict[str, Any]:
    """The JSON object in ``path``, a ``kind`` (e.g. ``"risk model"``) file.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not JSON.
    """
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{kind} {path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{kind} {path} is not JSON: {exc}") from None


def check_features(found: Sequence[str], needed: Sequence[str], kind: str,
                   path: str | os.PathLike) -> None:
    """Raise a ValueError naming both lists unless a model's features are this version's."""
    if tuple(found) != tuple(needed):
        raise ValueError(f"{kind} {path} has features {list(found)}, "
                         f"this version needs {list(needed)}")
