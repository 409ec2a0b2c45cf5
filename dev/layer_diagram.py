"""The layer diagrams of docs/architecture.md, drawn from the imports of the code itself.

    python dev/layer_diagram.py            # print the three mermaid blocks
    python dev/layer_diagram.py --write    # put them into docs/architecture.md (between the markers)

Each diagram has one node per layer of ``tests/test_layers.py`` (``CORE_LAYERS``, ``APP_LAYERS``,
``DESIGNER_LAYERS``; a layer of several modules is one node) and one arrow per pair of nodes where a
module of the first imports a module of the second at run time (imports under ``if TYPE_CHECKING:``
do not count, imports inside functions do). An arrow that points up the layers (the test's
``STILL_UPWARD``) is dashed. ``tests/test_docs.py`` fails when the page's diagrams differ from these.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.test_layers import (  # noqa: E402  (the scanner the layer test uses: one reading of the imports)
    APP_LAYERS,
    CORE_LAYERS,
    DESIGNER_LAYERS,
    imports_of,
    layer_of,
    module_name,
    source_files,
)

PAGE = ROOT / "docs" / "architecture.md"
BEGIN = "<!-- layer diagrams: begin (python dev/layer_diagram.py --write) -->"
END = "<!-- layer diagrams: end -->"


def _node_id(name: str) -> str:
    return name.replace(".", "_").replace(" ", "_")


def _label(prefixes: tuple[str, ...], strip: str) -> str:
    names = [p[len(strip) + 1 :] if p.startswith(strip + ".") else p for p in prefixes]
    return ", ".join(names)


def layer_edges(layers: tuple[tuple[str, ...], ...], files: list[Path]) -> set[tuple[int, int]]:
    """(importer's layer, imported layer) for every run-time import between two layers."""
    found = set()
    for f in files:
        here = module_name(f)
        rank = layer_of(here, layers)
        if rank is None:
            continue
        for target in imports_of(f):
            other = layer_of(target, layers)
            if other is not None and other != rank and not here.startswith(target + "."):
                found.add((rank, other))
    return found


def _core_nodes() -> list[tuple[str, str]]:
    """(id, label) of each core layer: its folder (``core/model/``), ``core/errors.py``, ``core/__init__.py``."""
    nodes = []
    for name, *_ in CORE_LAYERS:
        path = ROOT / Path(*name.split("."))
        label = f"{name.replace('.', '/')}/" if path.is_dir() and name != "core" else f"{name.replace('.', '/')}.py"
        nodes.append((_node_id(name), "core/__init__.py" if name == "core" else label))
    return nodes


def reduced(edges: set[tuple[int, int]]) -> set[tuple[int, int]]:
    """The downward edges that no longer path of downward edges implies (the transitive reduction)."""
    down = {(a, b) for a, b in edges if b < a}
    below: dict[int, set[int]] = {}
    for a, b in down:
        below.setdefault(a, set()).add(b)

    def reach(a: int, skip: tuple[int, int]) -> set[int]:
        seen, todo = set(), [b for b in below.get(a, ()) if (a, b) != skip]
        while todo:
            c = todo.pop()
            if c not in seen:
                seen.add(c)
                todo += below.get(c, ())
        return seen

    return {(a, b) for a, b in down if b not in reach(a, (a, b))}


def mermaid(title: str, nodes: list[tuple[str, str]], edges: set[tuple[int, int]]) -> str:
    """One ``flowchart TD`` block, the highest layer on top.

    The layers are stacked in their order (invisible links), an arrow is an import that no chain of
    other imports implies, and a dotted line without a head joins a layer to a lower one that imports
    it (an upward import).
    """
    lines = ["```mermaid", f"%% {title}", "flowchart TD"]
    top_down = list(range(len(nodes)))[::-1]
    for k in top_down:
        node, label = nodes[k]
        lines.append(f'    {node}["{label}"]')
    lines += [f"    {nodes[a][0]} ~~~ {nodes[b][0]}" for a, b in zip(top_down, top_down[1:], strict=False)]
    for a, b in sorted(reduced(edges), key=lambda e: (-e[0], -e[1])):
        lines.append(f"    {nodes[a][0]} --> {nodes[b][0]}")
    for a, b in sorted((e for e in edges if e[1] > e[0]), key=lambda e: (-e[1], -e[0])):
        lines.append(f"    {nodes[b][0]} -. upward import .- {nodes[a][0]}")
    lines.append("```")
    return "\n".join(lines)


def table(nodes: list[tuple[str, str]], edges: set[tuple[int, int]]) -> str:
    """Every layer and every layer it imports directly (upward ones marked)."""
    rows = ["| layer | imports, directly |", "|---|---|"]
    for a in list(range(len(nodes)))[::-1]:
        targets = sorted((b for x, b in edges if x == a), reverse=True)
        shown = ", ".join(f"`{nodes[b][1]}`" + (" (upward)" if b > a else "") for b in targets) or "nothing"
        rows.append(f"| `{nodes[a][1]}` | {shown} |")
    return "\n".join(rows)


def diagrams() -> str:
    core_files = source_files("core")
    core_nodes, core_edges = _core_nodes(), layer_edges(CORE_LAYERS, core_files)
    core = mermaid("core/: the layers, bottom to top, and which imports which", core_nodes, core_edges)
    core += "\n\n" + table(core_nodes, core_edges)

    app_layers = (("core",), *APP_LAYERS)
    app_nodes = [("app_core", "core (all of it)")] + [
        (_node_id(p[0]) + ("_etc" if len(p) > 1 else ""), _label(p, "app") if len(p) > 1 else p[0]) for p in APP_LAYERS
    ]
    # app.designer and app.routers share a layer but are drawn apart: one node each.
    app_layers_split, app_nodes_split = [], []
    for layer, node in zip(app_layers, app_nodes, strict=True):
        if layer == ("app.designer", "app.routers"):
            for name in layer:
                app_layers_split.append((name,))
                app_nodes_split.append((_node_id(name), name))
        elif layer == ("app.cli", "app"):
            app_layers_split.append(layer)
            app_nodes_split.append(("app_cli", "app.cli"))
        else:
            app_layers_split.append(layer)
            app_nodes_split.append(node)
    app_files = source_files("app")
    app_edges = layer_edges(tuple(app_layers_split), app_files)
    app = mermaid("app/: the layers over core (app.designer and app.routers share a layer)", app_nodes_split,
                  app_edges)  # fmt: skip
    app += "\n\n" + table(app_nodes_split, app_edges)

    designer_nodes = [
        (_node_id(p[0]) + ("_etc" if len(p) > 1 and p[-1] != "app.designer" else ""),
         _label(p, "app.designer") if p[-1] != "app.designer" else p[0])
        for p in DESIGNER_LAYERS
    ]  # fmt: skip
    designer_files = [f for f in app_files if module_name(f).startswith("app.designer")]
    designer_edges = layer_edges(DESIGNER_LAYERS, designer_files)
    designer = mermaid("app/designer/: the layers of the viser UI", designer_nodes, designer_edges)
    designer += "\n\n" + table(designer_nodes, designer_edges)
    return "\n\n".join([core, app, designer])


def written(page: str, blocks: str) -> str:
    """The page with the text between the markers replaced by ``blocks``."""
    head, _, rest = page.partition(BEGIN)
    _, _, tail = rest.partition(END)
    if not rest:
        raise SystemExit(f"{PAGE}: the marker {BEGIN!r} is missing")
    return f"{head}{BEGIN}\n\n{blocks}\n\n{END}{tail}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help=f"write the diagrams into {PAGE.relative_to(ROOT)}")
    args = parser.parse_args()
    blocks = diagrams()
    if args.write:
        PAGE.write_text(written(PAGE.read_text(), blocks))
        print(f"wrote the layer diagrams into {PAGE.relative_to(ROOT)}")
    else:
        print(blocks)
    return 0


if __name__ == "__main__":
    sys.exit(main())
