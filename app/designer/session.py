"""The designer's shared state: the document under edit, the player, the selection, autosave.

One lock guards it: viser runs sync callbacks on a thread pool, and the REST API may touch the
same state. Views subscribe with ``on_change`` and redraw from the state; they hold none of it.
"""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from app import storage
from app.designer.document import Document, EditRefused
from app.designer.player import Player
from core import scenario_file
from core.errors import ScenarioError

CLICK_MODES: tuple[str, ...] = ("add waypoint", "add robot", "select")


class Session:
    """What every browser tab of the designer sees and edits.

    Args:
        document: the scenario to start from.
        autosave_path: where unsaved work is kept across server restarts (None: not kept).
    """

    def __init__(self, document: Document, autosave_path: Path | None = None) -> None:
        self.lock = threading.RLock()
        self.document = document
        self.autosave_path = autosave_path
        self.autosave_failure: storage.StorageError | None = None  # why the last autosave failed
        self.selected_group = 0
        self.selected_waypoint = 0
        self.click_mode = CLICK_MODES[0]
        self.view_frame: int | None = None  # None: follow the newest frame
        self.highlight: tuple[str, ...] = ()
        self.revision = 0  # increases with every accepted edit
        self._listeners: list[Callable[[str], None]] = []
        self.player = Player(on_change=lambda: self._notify("frame"))
        self.player.load(document.scenario)
        self.compare_orca = False
        self.baseline = Player(on_change=lambda: self._notify("frame"))  # the ORCA ghosts

    # -- listeners ---------------------------------------------------------------------------

    def on_change(self, listener: Callable[[str], None]) -> None:
        """Call listener(kind) after changes: ``scenario`` (an edit), ``frame`` (the run), ``view``."""
        self._listeners.append(listener)

    def _notify(self, kind: str) -> None:
        for listener in list(self._listeners):
            listener(kind)

    # -- edits -------------------------------------------------------------------------------

    def edit(self, method: str, *args: Any, **kwargs: Any) -> Any:
        """Apply one Document edit; the run is invalidated and the next play starts from t = 0.

        Raises:
            EditRefused: the edit would make the scenario invalid; nothing changed.
        """
        with self.lock:
            result = getattr(self.document, method)(*args, **kwargs)
            self._accepted()
        self._notify("scenario")
        return result

    def load_document(self, doc: dict[str, Any]) -> None:
        """Replace the scenario (a preset, an upload, a saved file); refused if invalid."""
        with self.lock:
            self.document.replace(doc)
            self.selected_group, self.selected_waypoint = 0, 0
            self._accepted()
        self._notify("scenario")

    def load_text(self, text: str | bytes, source: str) -> None:
        """Load scenario text (an upload); raises ScenarioError with the places, changes nothing."""
        scenario = scenario_file.parse_scenario(text, source)
        self.load_document(scenario_file.to_document(scenario))

    def load_file(self, path: Path) -> None:
        """Load a scenario file (a saved one) through the bounded loader; raises ScenarioError or
        OSError, changes nothing then."""
        self.load_document(scenario_file.to_document(scenario_file.load_scenario(path)))

    def _accepted(self) -> None:
        self.revision += 1
        self.highlight = ()
        self.view_frame = None
        n = len(self.document.doc["groups"])
        self.selected_group = min(self.selected_group, max(n - 1, 0))
        if n:
            w = len(self.document.doc["groups"][self.selected_group]["path"]["waypoints"])
            self.selected_waypoint = min(self.selected_waypoint, w - 1)
        self.player.load(self.document.scenario)
        self._load_baseline()
        self.autosave()

    def _load_baseline(self) -> None:
        if self.compare_orca:
            self.baseline.load(dataclasses.replace(self.document.scenario, controller="orca"))
            self.baseline.set_speed(float("inf"))
            self.baseline.play()
        else:
            self.baseline.invalidate()

    def set_compare_orca(self, on: bool) -> None:
        """Run the ORCA baseline on the same scenario (at full speed) and show it beside the real run."""
        with self.lock:
            self.compare_orca = bool(on)
            self._load_baseline()
        self._notify("scenario")

    def autosave(self) -> None:
        """Keep the document at autosave_path; a failure (full or read-only folder) is kept in
        ``autosave_error`` for the designer to show, and the edit stands."""
        if self.autosave_path is None:
            return
        try:
            scenario_file.atomic_write_text(self.autosave_path, scenario_file.dumps(self.document.scenario))
        except OSError as err:
            kept = "the last autosave is kept; the edits since are only in memory: free space or download the scenario"
            self.autosave_failure = storage.write_failure(err, "autosave", self.autosave_path.parent, kept)
        else:
            self.autosave_failure = None

    @property
    def autosave_error(self) -> str | None:
        """Why the last autosave failed, as a sentence; None when it worked."""
        return None if self.autosave_failure is None else str(self.autosave_failure)

    @classmethod
    def restore(cls, autosave_path: Path) -> Session | None:
        """The session autosaved at this path, if there is a valid one."""
        try:
            scenario = scenario_file.load_scenario(autosave_path)
        except (OSError, ScenarioError, json.JSONDecodeError):
            return None
        return cls(Document.from_scenario(scenario), autosave_path)

    # -- selection and view --------------------------------------------------------------------

    def select(self, group: int | None = None, waypoint: int | None = None, mode: str | None = None) -> None:
        with self.lock:
            if group is not None:
                self.selected_group = group
                self.selected_waypoint = 0
            if waypoint is not None:
                self.selected_waypoint = waypoint
            if mode is not None:
                self.click_mode = mode
        self._notify("view")

    def show_frame(self, k: int | None, highlight: tuple[str, ...] | None = None) -> None:
        """Show frame k (None: follow the newest), optionally highlighting robots by id."""
        with self.lock:
            self.view_frame = k
            if highlight is not None:
                self.highlight = highlight
        self._notify("view")

    def ground_click(self, at: tuple[float, float]) -> str:
        """A click on the ground, by click mode. Returns what happened (for a notification)."""
        with self.lock:
            groups = self.document.doc["groups"]
            if self.click_mode == "select" or not groups:
                return "add a group first" if not groups else ""
            g = self.selected_group
            name = groups[g]["name"]
            if self.click_mode == "add waypoint":
                w = self.edit("append_waypoint", g, at)
                self.selected_waypoint = w
                return f"waypoint {w} added to {name}"
            self.edit("add_robot", g, at)
            return f"robot added to {name}"

    def close(self) -> None:
        self.player.close()
        self.baseline.close()


__all__ = ["CLICK_MODES", "EditRefused", "Session"]
