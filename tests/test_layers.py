"""The house's plan, kept by a test: layers that import only downwards, no import circle, small files, one law.

- ``core/`` is the simulation: it imports nothing of ``app``, viser or fastapi (the style's layer rule).
- ``core``'s sub-packages are layers, ``CORE_LAYERS`` from the bottom up; a module imports only from its
  own layer or the ones below. ``app`` has the same rule (``APP_LAYERS``), and so does ``app.designer``.
- No import circle between modules (imports under ``if TYPE_CHECKING:`` are for annotations only and
  do not count; imports inside functions do).
- At most ``MAX_TOP_MODULES`` modules directly in ``core/``, at least ``MIN_SUBPACKAGES`` sub-packages.
- No file in ``core/`` or ``app/`` over ``MAX_LINES`` lines.
- Only the law (``LAW``) imports all four term modules of eq. (57): the terms are summed in one place.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("app", "viser", "fastapi", "uvicorn", "starlette")

CORE_LAYERS = (
    ("core.errors",),
    ("core.model",),
    ("core.geometry",),
    ("core.control",),
    ("core.results",),
    ("core.checks",),
    ("core.sim",),
    ("core.files",),
    ("core.studies",),
    ("core",),  # the package's face (core/__init__.py): the public API, imported lazily
)
APP_LAYERS = (
    ("app.settings", "app.resources", "app.storage", "app.runs", "app.jobs", "app.errors", "app.guard", "app.auth",
     "app.proxy", "app.viser_compat", "app.workers", "app.parsing", "app.stopping", "app.studies"),
    ("app.designer", "app.routers"),
    ("app.main",),
    ("app.server",),
    ("app.cli", "app"),
)  # fmt: skip
DESIGNER_LAYERS = (
    ("app.designer.text", "app.designer.templates", "app.designer.scene", "app.designer.history",
     "app.designer.framing", "app.designer.lighting", "app.designer.inbox", "app.designer.keys",
     "app.designer.labels", "app.designer.placing"),
    ("app.designer.document", "app.designer.player", "app.designer.layer"),
    ("app.designer.session",),
    ("app.designer.panels",),
    ("app.designer.view",),
    ("app.designer.app", "app.designer"),
)  # fmt: skip
MAX_TOP_MODULES = 6
MIN_SUBPACKAGES = 4
MAX_LINES = 600
TERMS = ("formation", "collision_position", "collision_velocity", "tracking")
TERM_PACKAGE = "core.control.terms"
LAW = "core.control.law"

# Where the house stood when the rules came in (issue 20), to be emptied by that work: each entry is a
# known offender that the rule tolerates until it is mended. An entry that is no longer needed fails the test.
STILL_LONG: set[str] = set()
STILL_UPWARD: set[str] = set()
STILL_CIRCLES: list[list[str]] = []
STILL_TERM_CALLERS: list[str] = []


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:`` (annotations only)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else ""
            if name == "TYPE_CHECKING":
                skip |= {id(n) for child in node.body for n in ast.walk(child)}
    return skip


def imports_of(path: Path, *, typing_too: bool = False) -> set[str]:
    """Every module a file imports (``from a import b`` counts as a.b when b is a module, else a)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    skip = set() if typing_too else _type_checking_nodes(tree)
    here = module_name(path) if path.is_relative_to(ROOT) else path.stem
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:
                candidate = f"{module}.{alias.name}"
                found.add(candidate if _is_module(candidate) else module)
    return found


def _is_module(name: str) -> bool:
    path = ROOT / Path(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imported_roots(path: Path) -> set[str]:
    return {m.split(".")[0] for m in imports_of(path, typing_too=True)}


def source_files(*tops: str) -> list[Path]:
    return sorted(p for top in tops for p in (ROOT / top).rglob("*.py"))


def layer_of(module: str, layers: tuple[tuple[str, ...], ...]) -> int | None:
    """The index of the most specific prefix of ``module`` among the layers (None: not in them)."""
    best, best_len = None, -1
    for rank, prefixes in enumerate(layers):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = rank, len(prefix)
    return best


def upward_imports(layers: tuple[tuple[str, ...], ...], files: list[Path]) -> list[str]:
    found = []
    for f in files:
        here = module_name(f)
        rank = layer_of(here, layers)
        if rank is None:
            continue
        for target in sorted(imports_of(f)):
            other = layer_of(target, layers)
            if other is not None and other > rank and not here.startswith(target + "."):
                found.append(f"{here} (layer {rank}) imports {target} (layer {other})")
    return found


def circles(files: list[Path]) -> list[list[str]]:
    """Strongly connected components of more than one module in the import graph (Tarjan)."""
    graph = {module_name(f): set() for f in files}
    for f in files:
        here = module_name(f)
        for target in imports_of(f):
            if target in graph and target != here and not here.startswith(target + "."):
                graph[here].add(target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def term_callers(files: list[Path]) -> list[str]:
    """Modules outside the term package that import all four term modules."""
    wanted = {f"{TERM_PACKAGE}.{t}" for t in TERMS}
    return sorted(
        module_name(f)
        for f in files
        if not module_name(f).startswith(TERM_PACKAGE) and wanted <= imports_of(f, typing_too=True)
    )


def long_files(files: list[Path], limit: int = MAX_LINES) -> list[str]:
    return [f"{f.relative_to(ROOT)}: {n} lines" for f in files if (n := len(f.read_text().splitlines())) > limit]


# -- the rules, on the house ---------------------------------------------------------------------


def test_core_imports_nothing_from_the_app_layer():
    files = source_files("core")
    assert len(files) > 10
    offenders = {module_name(f): sorted(imported_roots(f) & set(FORBIDDEN)) for f in files}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_core_tests_need_nothing_of_the_app_layer():
    """tests/ mirrors the code: a test of core/ (tests/core/) runs without app/, viser or fastapi, as core/ does."""
    files = source_files("tests/core")
    assert len(files) > 10
    offenders = {str(f.relative_to(ROOT)): sorted(imported_roots(f) & set(FORBIDDEN)) for f in files}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_core_is_layered():
    top = [p.name for p in (ROOT / "core").glob("*.py") if p.name != "__init__.py"]
    packages = [p.name for p in (ROOT / "core").iterdir() if (p / "__init__.py").is_file()]
    assert len(top) <= MAX_TOP_MODULES, f"{len(top)} modules directly in core/: {sorted(top)}"
    assert len(packages) >= MIN_SUBPACKAGES, f"core/ has {len(packages)} sub-packages: {sorted(packages)}"
    unplaced = [module_name(f) for f in source_files("core") if layer_of(module_name(f), CORE_LAYERS) is None]
    assert not unplaced, f"modules of core/ in no layer of CORE_LAYERS: {unplaced}"


def test_core_imports_only_downwards():
    found = upward_imports(CORE_LAYERS, source_files("core"))
    assert {line.split(" ")[0] for line in found} == STILL_UPWARD, found


def test_app_imports_only_downwards():
    files = source_files("app")
    assert upward_imports(APP_LAYERS, files) == []
    assert upward_imports(DESIGNER_LAYERS, [f for f in files if module_name(f).startswith("app.designer")]) == []


def test_no_import_circle():
    assert circles(source_files("core", "app")) == STILL_CIRCLES


def test_no_long_file():
    found = long_files(source_files("core", "app"))
    assert {line.split(":")[0] for line in found} == STILL_LONG, found


def test_only_the_law_calls_all_four_terms():
    callers = term_callers(source_files("core", "app"))
    assert [c for c in callers if c != LAW] == STILL_TERM_CALLERS, callers


# -- the scanners can fail -----------------------------------------------------------------------


@pytest.fixture
def fake_house(tmp_path, monkeypatch):
    """A small tree of modules under a temporary root, scanned as the house is."""
    monkeypatch.setitem(globals(), "ROOT", tmp_path)

    def write(name: str, text: str) -> Path:
        path = tmp_path / (name.replace(".", "/") + ".py")
        path.parent.mkdir(parents=True, exist_ok=True)
        for parent in path.relative_to(tmp_path).parents:
            if str(parent) != ".":
                (tmp_path / parent / "__init__.py").touch()
        path.write_text(text)
        return path

    return write


def test_scanner_sees_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import viser\nfrom app.cli import main\n")
    assert imported_roots(bad) >= {"viser", "app"}


def test_scanner_sees_an_upward_import_and_a_circle(fake_house):
    fake_house("core.model.a", "from core.sim import loop\n")
    fake_house("core.sim.loop", "def f():\n    from core.model import a\n")
    files = source_files("core")
    assert upward_imports(CORE_LAYERS, files) == ["core.model.a (layer 1) imports core.sim.loop (layer 6)"]
    assert circles(files) == [["core.model.a", "core.sim.loop"]]


def test_scanner_ignores_annotation_only_imports(fake_house):
    fake_house("core.model.a", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from core.sim import loop\n")
    fake_house("core.sim.loop", "from core.model import a\n")
    files = source_files("core")
    assert upward_imports(CORE_LAYERS, files) == [] and circles(files) == []


def test_scanner_sees_a_second_law_and_a_long_file(fake_house):
    terms = "".join(f"from core.control.terms import {t}\n" for t in TERMS)
    fake_house("core.control.law", terms)
    fake_house("core.control.perceived", terms)
    for t in TERMS:
        fake_house(f"core.control.terms.{t}", "x = 1\n")
    long = fake_house("core.model.big", "x = 1\n" * (MAX_LINES + 1))
    files = source_files("core")
    assert term_callers(files) == ["core.control.law", "core.control.perceived"]
    assert long_files(files) == [f"{long.relative_to(ROOT)}: {MAX_LINES + 1} lines"]
