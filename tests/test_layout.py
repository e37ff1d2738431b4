"""The package's rooms and the direction of their doors: dependencies point down.

``pbrmodels/`` groups its modules by concept (docs/topics/architecture.md):
``base`` (the failure handling every command rests on), ``scenes``,
``rendering``, ``images`` and, at the top, ``shell`` (the command line). A
module may import its own room and the rooms below it, never one above;
nothing outside the shell imports the shell; and no two modules import each
other at import time, directly or round a loop. Imports inside functions
count for the direction (a lazy import is still a dependency) but not for
cycles (deferring an import is how a module breaks one at import time).

The rooms are listed by module, so that the test holds before and after the
modules move into their packages: a module inside ``pbrmodels/<room>/`` is
in that room whatever its name.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: source folder → import name (pyproject's package-dir)
SOURCES = {"pbrmodels": "pbrmodels", "plugins": "pbrmodels.plugins", "fits": "pbrmodels.fits"}
#: the rooms, lowest first, and the modules in each
ROOMS = [
    ("base", ["pbrmodels.base.errors", "pbrmodels.base.atomic", "pbrmodels.base.limits", "pbrmodels.base.jsonarg", "pbrmodels.base.progress",
              "pbrmodels.base.lazy"]),
    ("scenes", ["pbrmodels.scenes.builtin", "pbrmodels.scenes.library", "pbrmodels.scenes.files", "pbrmodels.scenes.film",
                "pbrmodels.scenes.media", "pbrmodels.scenes.lowpoly", "pbrmodels.scenes.normals"]),
    ("rendering", ["pbrmodels.rendering.render", "pbrmodels.rendering.convergence", "pbrmodels.rendering.distributed"]),
    ("images", ["pbrmodels.images.exr", "pbrmodels.images.imaging", "pbrmodels.images.compare"]),
    ("shell", ["pbrmodels.shell.cli", "pbrmodels.shell.commands"]),
]
RANK = {room: rank for rank, (room, _) in enumerate(ROOMS)}


def modules() -> dict[str, Path]:
    found = {}
    for folder, prefix in SOURCES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join((prefix, *parts))] = path
    return found


MODULES = modules()


def room(module: str) -> str | None:
    """The room of a module: its package folder under pbrmodels/, else the list above."""
    for name, members in ROOMS:
        if module == f"pbrmodels.{name}" and (ROOT / "pbrmodels" / name).is_dir() or \
                module.startswith(f"pbrmodels.{name}.") and (ROOT / "pbrmodels" / name).is_dir():
            return name
        if any(module == m or module.startswith(m + ".") for m in members):
            return name
    return None


def imports(module: str) -> list[tuple[str, bool, int]]:
    """(imported pbrmodels module, whether at import time, line) for every import in ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    top = {id(node) for node in tree.body}
    for node in tree.body:  # `if TYPE_CHECKING:` and `try:` blocks at module level run at import time too
        if isinstance(node, (ast.If, ast.Try)):
            top |= {id(n) for n in ast.walk(node)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for target in targets:
            while target not in MODULES and "." in target:
                target = target.rpartition(".")[0]  # `import pbrmodels.x.y` of an attribute: its module
            if target in MODULES and target != module:
                found.append((target, id(node) in top, node.lineno))
    return found


def test01_every_room_exists():
    for name, members in ROOMS:
        assert any(room(m) == name for m in MODULES), name
    # and the modules listed are real (a stale list would check nothing)
    for name, members in ROOMS:
        if not (ROOT / "pbrmodels" / name).is_dir():
            assert all(m in MODULES for m in members), [m for m in members if m not in MODULES]


def upward_imports() -> list[str]:
    wrong = []
    for module in MODULES:
        mine = room(module)
        for target, _, line in imports(module):
            theirs = room(target)
            if theirs is None or theirs == mine:
                continue
            if mine is None:
                if theirs == "shell":  # nothing below the shell imports it
                    wrong.append(f"{module}:{line} imports the shell's {target}")
            elif RANK[theirs] > RANK[mine]:
                wrong.append(f"{module}:{line} ({mine}) imports {target} ({theirs}), a room above it")
    return wrong


def test02_rooms_import_only_downward():
    wrong = upward_imports()
    assert not wrong, "\n".join(wrong)


def test03_no_import_cycle():
    graph = {m: sorted({t for t, at_import, _ in imports(m) if at_import}) for m in MODULES}
    # importing pbrmodels.a.b imports its packages first: they are edges too
    for module in MODULES:
        parent = module.rpartition(".")[0]
        if parent in MODULES and parent != module:
            graph[module].append(parent)
    state, stack, cycles = {}, [], []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in graph[node]:
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                # a package importing its own submodule, which imports the package back, is Python's
                # normal way of filling a package's namespace: not a cycle between rooms
                if not all(c.startswith(cycle[0] + ".") or cycle[0].startswith(c + ".") or c == cycle[0]
                           for c in cycle):
                    cycles.append(" -> ".join(cycle))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module)
    assert not cycles, "\n".join(cycles)


def test04_the_check_can_fail(tmp_path, monkeypatch):
    """An upward import (a scene module importing the renderer, even lazily) and an import of the
    shell from below are both reported."""
    render = next(m for m in sorted(MODULES) if room(m) == "rendering" and m.endswith("render"))
    cli = next(m for m in sorted(MODULES) if room(m) == "shell" and m.endswith("cli"))
    fake = tmp_path / "fake.py"
    fake.write_text(f"def f():\n    import {render}\n", encoding="utf-8")
    below = tmp_path / "below.py"
    below.write_text(f"from {cli} import main\n", encoding="utf-8")
    monkeypatch.setitem(MODULES, "pbrmodels.scenes.builtin.fake_room_test", fake)
    monkeypatch.setitem(MODULES, "pbrmodels.fake_below_test", below)
    wrong = upward_imports()
    assert any(w.startswith("pbrmodels.scenes.builtin.fake_room_test:2 (scenes)") for w in wrong), wrong
    assert any(w.startswith("pbrmodels.fake_below_test:1 imports the shell") for w in wrong), wrong


def test05_every_package_is_in_the_wheel():
    """pyproject lists its packages one by one: a new folder of modules left out of the list
    imports here (the editable install) and is missing from the wheel (CI found
    ``pbrmodels.models`` so: the wheel's every command failed)."""
    import tomllib

    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = {name: ROOT / folder for name, folder in setuptools["package-dir"].items()}
    packages = set()
    for name, folder in folders.items():
        for init in folder.rglob("__init__.py"):
            relative = init.parent.relative_to(folder).parts
            if "__pycache__" not in relative:
                packages.add(".".join([name, *relative]))
    assert packages <= set(setuptools["packages"]), sorted(packages - set(setuptools["packages"]))


#: Lines a merge leaves when it stops on a conflict (two were committed in the guide once).
CONFLICT = ("<<<<<<< ", ">>>>>>> ")


def conflict_lines(root: Path) -> list[str]:
    """``path:line`` of every line of the project's sources, docs and data that a stopped
    merge left: the files git tracks in ``root`` (every file where it is no checkout)."""
    import subprocess

    listed = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True)
    paths = ([root / name for name in listed.stdout.splitlines()] if listed.returncode == 0 and listed.stdout
             else [p for p in root.rglob("*") if p.is_file()])
    found = []
    for path in sorted(paths):
        if path.suffix not in (".py", ".md", ".rst", ".toml", ".json", ".xml", ".txt", ".cfg", ".html") \
                or not path.is_file():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if line.startswith(CONFLICT) or line == "=======":
                found.append(f"{path.relative_to(root)}:{number}")
    return found


def test06_no_merge_conflict_is_left(tmp_path):
    assert conflict_lines(ROOT) == []
    (tmp_path / "page.md").write_text("a\n<<<<<<< HEAD\nb\n=======\nc\n>>>>>>> other\n")
    assert conflict_lines(tmp_path) == ["page.md:2", "page.md:4", "page.md:6"]
