"""Where the web assets and the preset scenarios are, installed or in a source checkout.

The repository keeps them at its top (``static/``, ``scenarios/``); a wheel ships them inside the app
package as ``app.static`` and ``app.scenarios`` (pyproject.toml maps the folders). An installed package
is found through ``importlib.resources``. Run from a checkout (``python -m app.cli``, pytest), the
checkout's ``app`` folder shadows the mapping, so the folders beside it are used.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[1]


def _folder(package: str, checkout_name: str) -> Path:
    try:
        found = importlib.resources.files(package)
    except ModuleNotFoundError:
        return CHECKOUT / checkout_name
    return Path(str(found))  # a wheel installs unpacked: the package is a real folder


def static_dir() -> Path:
    """The folder of the landing page and its stylesheet."""
    return _folder("app.static", "static")


def presets_dir() -> Path:
    """The folder of the preset scenarios (``*.json``)."""
    return _folder("app.scenarios", "scenarios")


def preset_names() -> list[str]:
    return sorted(p.stem for p in presets_dir().glob("*.json"))


def preset_path(name: str) -> Path | None:
    """The preset called ``name`` (``simulation1`` or ``simulation1.json``), or None."""
    stem = name[:-5] if name.endswith(".json") else name
    return presets_dir() / f"{stem}.json" if stem in preset_names() else None
