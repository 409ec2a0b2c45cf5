"""core/ is the simulation: it must not import app/, viser or fastapi (the style's layer rule)."""

from __future__ import annotations

import ast
from pathlib import Path

FORBIDDEN = ("app", "viser", "fastapi", "uvicorn", "starlette")


def imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


def test_core_imports_nothing_from_the_app_layer():
    core = Path(__file__).resolve().parents[1] / "core"
    files = sorted(core.rglob("*.py"))
    assert len(files) > 10
    offenders = {str(f.relative_to(core)): sorted(imported_roots(f) & set(FORBIDDEN)) for f in files}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_scanner_sees_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import viser\nfrom app.cli import main\n")
    assert imported_roots(bad) >= {"viser", "app"}
