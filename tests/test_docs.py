"""The documentation stays true to the code: a short README with its two commands, a site whose pages,
links and names exist, the scenario file's every field described, the layer diagrams drawn from the imports.

``mkdocs build --strict`` (``.ci/run``) checks the site's own links and the API pages; these tests need
no MkDocs, read the README too, and look at what a link checker cannot: that a function a page names
is still in the code.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
MAX_README_LINES = 300

# The two set-up commands, exactly as a new user types them: they must stay at the top of the README.
SETUP = (
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/massgame serve scenarios/simulation1.json"
)
TESTS = ".venv/bin/python -m pytest"

# Top-level folders whose paths a page may name in backticks (``core/control/controller.py``).
REPO_DIRS = ("core", "app", "tests", "bench", "dev", "scenarios", "docs", "static", ".ci")
NAME = re.compile(r"^((?:core|app)(?:\.\w+)+?)(?:\(.*\))?$(?<!\.py)(?<!\.json)")
CODE = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~)")


def pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


def prose(path: Path) -> str:
    """The text of a page without its fenced code blocks (commands and output, not references)."""
    keep, fenced = [], False
    for line in path.read_text().splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            keep.append(line)
    return "\n".join(keep)


def code_blocks(text: str) -> list[str]:
    return re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.S | re.M)


def nav_pages(text: str) -> list[str]:
    """The pages of mkdocs.yml's nav (``- Title: page.md`` or ``- page.md``), read without a YAML library."""
    nav = text.split("\nnav:", 1)[1]
    return re.findall(r"^\s*-\s+(?:[^:\n]+:\s+)?([\w./-]+\.md)\s*$", nav, flags=re.M)


def slug(heading: str) -> str:
    """The anchor MkDocs' toc makes of a heading (Python-Markdown's default slugify)."""
    text = re.sub(r"[`*]", "", heading).strip().lower()  # (an underscore in code, `gain_schedule`, stays)
    text = re.sub(r"[^\w\s-]", "", text)
    return re.sub(r"[-\s]+", "-", text).strip("-")


def anchors(path: Path) -> set[str]:
    return {slug(m) for m in re.findall(r"^#{1,6}\s+(.*?)\s*$", prose(path), flags=re.M)}


# -- the README ------------------------------------------------------------------------------------


def test_the_readme_is_short():
    lines = README.read_text().splitlines()
    assert len(lines) <= MAX_README_LINES, (
        f"README.md has {len(lines)} lines, at most {MAX_README_LINES}: move the detail into a page of docs/"
    )


def test_the_readme_opens_with_the_two_setup_commands():
    blocks = [b.strip() for b in code_blocks(README.read_text())]
    assert blocks[:2] == [SETUP, TESTS], (
        "README.md's first two code blocks must be the set-up command and the test command, exactly:\n"
        f"{SETUP}\n{TESTS}\nfound: {blocks[:2]}"
    )


def test_the_readme_shows_a_picture_and_links_the_site():
    text = README.read_text()
    pictures = [t for t in LINK.findall(text) if t.startswith("docs/") and t.endswith(".png")]
    assert pictures, "README.md shows no picture from docs/"
    linked = {t.split("#")[0] for t in LINK.findall(text) if t.startswith("docs/") and t.split("#")[0].endswith(".md")}
    assert {"docs/getting-started.md", "docs/theory.md", "docs/architecture.md"} <= linked


# -- the site's pages and links ---------------------------------------------------------------------


def test_every_nav_page_exists_and_every_page_is_in_the_nav():
    listed = nav_pages((ROOT / "mkdocs.yml").read_text())
    assert listed, "mkdocs.yml has no nav"
    missing = [p for p in listed if not (DOCS / p).is_file()]
    assert not missing, f"pages in mkdocs.yml's nav that docs/ does not have: {missing}"
    unlisted = sorted(str(p.relative_to(DOCS)) for p in pages() if str(p.relative_to(DOCS)) not in listed)
    assert not unlisted, f"pages of docs/ that mkdocs.yml's nav does not list: {unlisted}"
    assert len(listed) == len(set(listed)), "a page is listed twice in the nav"


def broken_links(path: Path) -> list[str]:
    found = []
    for target in LINK.findall(prose(path)):
        if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        where = path if not file else (path.parent / file).resolve()
        if not where.exists():
            found.append(f"{path.relative_to(ROOT)}: {target} (no such file)")
        elif anchor and where.suffix == ".md" and anchor not in anchors(where):
            found.append(f"{path.relative_to(ROOT)}: {target} (no heading #{anchor})")
    return found


def test_every_link_of_the_readme_and_the_pages_resolves():
    found = [line for path in [README, *pages()] for line in broken_links(path)]
    assert not found, "broken links:\n" + "\n".join(found)


# -- names and paths the pages mention ---------------------------------------------------------------


@cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _module_file(parts: list[str]) -> Path | None:
    base = ROOT.joinpath(*parts)
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _members(body: list[ast.stmt]) -> dict[str, ast.AST]:
    found: dict[str, ast.AST] = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            found[node.name] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    found[target.id] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            found[node.target.id] = node
        elif isinstance(node, (ast.If, ast.Try)):  # names defined under a guard still exist
            found.update(_members(node.body))
    return found


def _exported(tree: ast.Module) -> set[str]:
    """``__all__`` of a module (a package's face may load its names lazily)."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return {elt.value for elt in getattr(node.value, "elts", []) if isinstance(elt, ast.Constant)}
    return set()


@cache
def _mapped_packages() -> dict[str, str]:
    """Packages the wheel maps onto other folders (``app.static`` is ``static/``)."""
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return dict(setup.get("package-dir", {}))


def name_exists(name: str) -> bool:
    """Whether a dotted name is a module of the repository, or a name defined in one (AST, no import)."""
    if name in _mapped_packages():
        return (ROOT / _mapped_packages()[name]).is_dir()
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        path = _module_file(parts[:cut])
        if path is None:
            continue
        rest = parts[cut:]
        if not rest:
            return True
        tree = _tree(path)
        scope: list[ast.stmt] = tree.body
        if len(rest) == 1 and rest[0] in _exported(tree):
            return True
        for k, part in enumerate(rest):
            member = _members(scope).get(part)
            if member is None:
                return False
            if k < len(rest) - 1:
                if not isinstance(member, ast.ClassDef):
                    return False
                scope = member.body
        return True
    return False


def mentions(path: Path) -> tuple[list[str], list[str]]:
    """(dotted names, repository paths) written in backticks in a page's prose."""
    names, paths = [], []
    for code in CODE.findall(prose(path)):
        code = code.strip()
        if match := NAME.match(code):
            names.append(match.group(1))
        elif code.split("/")[0] in REPO_DIRS and "/" in code and not re.search(r"[<>*{}\s]", code):
            paths.append(code)
    return names, paths


def test_every_code_name_and_path_a_page_mentions_exists():
    missing = []
    for path in [README, *pages()]:
        names, repo_paths = mentions(path)
        missing += [f"{path.relative_to(ROOT)}: `{n}`" for n in names if not name_exists(n)]
        missing += [f"{path.relative_to(ROOT)}: `{p}`" for p in repo_paths if not (ROOT / p).exists()]
    assert not missing, "names or paths the documentation mentions that the code does not have:\n" + "\n".join(missing)


def test_the_theory_page_names_functions_of_every_layer_it_maps():
    names, _ = mentions(DOCS / "theory.md")
    for package in ("core.control.terms", "core.checks", "core.geometry.storyboard", "core.sim", "core.model"):
        assert any(n.startswith(package + ".") for n in names), f"docs/theory.md names nothing of {package}"


def test_the_name_checker_can_fail():
    assert name_exists("core.control.terms.formation.grad_z")
    assert name_exists("core.checks.dynamic.RunChecker.add_state")
    assert name_exists("core.model.params.Params.collision_distance")
    assert name_exists("core.simulate")  # core's lazy face: __all__
    assert name_exists("app.static")  # the wheel's mapping of static/
    assert not name_exists("core.control.terms.formation.no_such_function")
    assert not name_exists("core.checks.dynamic.RunChecker.no_such_method")
    assert not name_exists("core.perturb")  # a module that moved (now core.control.perception)
    assert not name_exists("core.checks.static.check_a1.inner")  # a function has no members here


def test_the_link_checker_can_fail(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text("# Other page\n\n## A part\n")
    page.write_text(
        "[fine](other.md#a-part) [gone](missing.md) [no anchor](other.md#nowhere)\n\n```\n[in code](nowhere.md)\n```\n"
    )
    assert broken_links(page) == [
        "page.md: missing.md (no such file)",
        "page.md: other.md#nowhere (no heading #nowhere)",
    ]


# -- the scenario file, field by field --------------------------------------------------------------


def schema_properties(schema: object) -> set[str]:
    found: set[str] = set()
    if isinstance(schema, dict):
        for key, value in schema.items():
            if key == "properties" and isinstance(value, dict):
                found |= set(value)
            found |= schema_properties(value)
    elif isinstance(schema, list):
        for value in schema:
            found |= schema_properties(value)
    return found


def test_every_field_of_the_scenario_file_is_described():
    from core.files.scenario_file import json_schema

    fields = schema_properties(json_schema())
    assert {"safe_radius", "shapes", "waypoints", "max_jerk"} <= fields  # the reader sees the real schema
    page = (DOCS / "scenario-file.md").read_text()
    missing = sorted(f for f in fields if f"`{f}`" not in page and f'"{f}"' not in page)
    assert not missing, (
        f"fields of the scenario file's JSON Schema that docs/scenario-file.md does not describe: {missing}"
    )


# -- the architecture page's diagrams ----------------------------------------------------------------


def test_the_layer_diagrams_are_drawn_from_the_imports():
    sys.path.insert(0, str(ROOT / "dev"))
    try:
        import layer_diagram
    finally:
        sys.path.remove(str(ROOT / "dev"))
    page = (DOCS / "architecture.md").read_text()
    assert layer_diagram.BEGIN in page and layer_diagram.END in page, "docs/architecture.md lost its markers"
    shown = page.split(layer_diagram.BEGIN, 1)[1].split(layer_diagram.END, 1)[0].strip()
    assert shown == layer_diagram.diagrams(), (
        "docs/architecture.md's layer diagrams differ from the imports: run `python dev/layer_diagram.py --write`"
    )


@pytest.mark.parametrize(
    "edges, expected",
    [
        ({(2, 1), (1, 0), (2, 0)}, {(2, 1), (1, 0)}),  # 2 -> 0 is implied by 2 -> 1 -> 0
        ({(2, 0), (1, 0)}, {(2, 0), (1, 0)}),
        ({(1, 2), (2, 0)}, {(2, 0)}),  # an upward edge is never part of the reduction
    ],
)
def test_the_diagram_keeps_only_the_imports_no_chain_implies(edges, expected):
    sys.path.insert(0, str(ROOT / "dev"))
    try:
        import layer_diagram
    finally:
        sys.path.remove(str(ROOT / "dev"))
    assert layer_diagram.reduced(edges) == expected
