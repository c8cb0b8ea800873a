"""The package's layering (docs/architecture.md), read from the source: no import cycles, the
CLI imported by nothing and importing no private names, perception and policy blind to worlds."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "laxray"


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (f, is_pkg)
    return out


MODULES = _modules()


def _imports(name: str) -> list[tuple[str, str | None]]:
    """``(module, imported name or None)`` for every import of a laxray module in ``name``."""
    f, is_pkg = MODULES[name]
    pkg = name if is_pkg else name.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(f.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for alias in node.names:
                full = f"{mod}.{alias.name}"
                if full in MODULES:
                    found.append((full, None))
                elif mod in MODULES:
                    found.append((mod, alias.name))
        elif isinstance(node, ast.Import):
            found += [(a.name, None) for a in node.names if a.name in MODULES]
    return [(m, n) for m, n in found if m != name]


GRAPH = {name: {m for m, _ in _imports(name)} for name in MODULES}


def _cycles() -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    assert "laxray.policy.reveal" in GRAPH["laxray.policy"]
    assert "laxray.cli.common" in GRAPH["laxray.cli.bench"]
    assert len(MODULES) > 40


def test_no_import_cycle():
    assert _cycles() == []


def test_nothing_imports_the_cli():
    for name, deps in GRAPH.items():
        if name == "laxray.__main__" or name.startswith("laxray.cli"):
            continue
        assert not [d for d in deps if d.startswith("laxray.cli")], name


def test_cli_modules_import_no_private_name():
    for name in MODULES:
        if not name.startswith("laxray.cli"):
            continue
        private = [f"{m}.{n}" for m, n in _imports(name) if n is not None and n.startswith("_")
                   and not n.startswith("__")]
        assert private == [], name


def test_command_modules_import_only_common_from_the_cli():
    for name in MODULES:
        if not name.startswith("laxray.cli.") or name == "laxray.cli.main":
            continue
        cli = {d for d in GRAPH[name] if d.startswith("laxray.cli")}
        assert cli <= {"laxray.cli.common"}, name


#: FOSS as the planner's model: its push and its breadth-first planner, which a policy may
#: run on scenes it imagined (never a world, never the true scene).
MODEL = {"laxray.sim.physics", "laxray.sim.planner"}


@pytest.mark.parametrize("layer", ["laxray.perception", "laxray.policy"])
def test_perception_and_policy_never_import_a_world_or_a_door(layer):
    above = ("laxray.sim", "laxray.search", "laxray.oracle", "laxray.bench", "laxray.robot",
             "laxray.envs", "laxray.viz", "laxray.cli")
    for name, deps in GRAPH.items():
        if name == layer or name.startswith(layer + "."):
            bad = [d for d in deps if d.startswith(above) and d not in MODEL]
            assert bad == [], f"{name} imports {bad}"


def test_the_planners_model_is_no_world():
    for name in MODEL:
        assert GRAPH[name] <= MODEL | {"laxray.geometry", "laxray.scene", "laxray.render",
                                       "laxray.camera", "laxray.target_view"}, \
            f"{name} imports {GRAPH[name]}"


def test_the_ground_floor_imports_nothing_above_it():
    floor = ("laxray.geometry", "laxray.scene", "laxray.camera", "laxray.render",
             "laxray.target_view", "laxray.observation", "laxray.motion")
    for name in floor:
        assert GRAPH[name] <= set(floor), f"{name} imports {GRAPH[name] - set(floor)}"


def test_a_world_never_imports_a_policy_or_perception():
    for name, deps in GRAPH.items():
        if name.startswith("laxray.sim"):
            bad = [d for d in deps if d.startswith(("laxray.policy", "laxray.perception"))]
            assert bad == [], f"{name} imports {bad}"


def test_any_policy_module_import_fills_the_registry():
    # a fresh interpreter: importing one module of the package registers every policy
    code = ("from laxray.policy.base import available, make_policy; "
            "print(make_policy('der-2').name, 'reveal' in available())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["der-2", "True"]
