"""Scenarios saved by name in the data folder: safe names, atomic writes, nothing outside the folder."""

from __future__ import annotations

import re
from pathlib import Path

from core import scenario_file
from core.model import Scenario

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
NAME_RULE = "1-64 characters: letters, digits, '_', '-', '.', starting with a letter or digit, no '..'"


class BadName(ValueError):
    """A scenario name that does not match the safe pattern."""


def check_name(name: str) -> str:
    if not NAME_PATTERN.match(name) or ".." in name:
        raise BadName(f"invalid scenario name {name!r}: {NAME_RULE}")
    return name


class ScenarioStore:
    """``<data>/scenarios/<name>.json``, written atomically (temporary file, then rename).

    Args:
        data_dir: the data folder (created if missing).
    """

    def __init__(self, data_dir: Path) -> None:
        self.root = Path(data_dir) / "scenarios"
        self.root.mkdir(parents=True, exist_ok=True)

    def path(self, name: str) -> Path:
        path = (self.root / f"{check_name(name)}.json").resolve()
        if path.parent != self.root.resolve():  # belt and braces: the pattern already forbids it
            raise BadName(f"invalid scenario name {name!r}")
        return path

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.root.glob("*.json") if NAME_PATTERN.match(p.stem))

    def load(self, name: str) -> Scenario:
        return scenario_file.load_scenario(self.path(name))

    def text(self, name: str) -> str:
        return self.path(name).read_text(encoding="utf-8")

    def save(self, name: str, scenario: Scenario) -> None:
        scenario_file.save_scenario(scenario, self.path(name))

    def delete(self, name: str) -> bool:
        path = self.path(name)
        if not path.exists():
            return False
        path.unlink()
        return True

