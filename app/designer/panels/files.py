"""Files: load a preset, upload a file, download the scenario, the run's timeline.csv, timeline.parquet and
summary.json, save under a name on the server and open a saved one."""

from __future__ import annotations

import dataclasses
import io
import json
import re
import tempfile
import zipfile
from pathlib import Path

import viser

from app import resources, storage, viser_compat
from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused
from app.designer.text import md_escape
from core.errors import Problem, ScenarioError
from core.files import run_writer, scenario_file
from core.results.words import at_time

MAX_UPLOAD_BYTES = scenario_file.MAX_FILE_BYTES
MAX_LISTED = 25
UPLOAD_NOTICE_S = 12
"""Seconds a refused upload's notification stays (its problems stay listed in the Files panel)."""
"""Problems of a refused upload listed one by one; the rest are counted."""
_ITEM = {
    "graph": "graph edge",
    "formation": "robot",
    "initial_positions": "initial position of robot",
    "initial_velocities": "initial velocity of robot",
    "waypoints": "waypoint",
    "groups": "group",
}
_GROUP_PLACE = re.compile(r"^groups\[(\d+)\](?:\.(.*))?$")
_INDEXED = re.compile(r"^([A-Za-z_]\w*)\[(\d+)\]$")


def _names(content: bytes) -> list[str | None]:
    """The group names of an uploaded file as far as it parses (None where a name is missing)."""
    try:
        data = json.loads(content)
        groups = data.get("groups") if isinstance(data, dict) else None
    except (ValueError, RecursionError):
        return []
    if not isinstance(groups, list):
        return []
    return [g.get("name") if isinstance(g, dict) and isinstance(g.get("name"), str) else None for g in groups]


def describe_place(place: str, names: list[str | None]) -> str:
    """A problem's place in the designer's words: ``groups[2].graph[5]`` -> ``group 'green', graph edge 5``."""
    if not place:
        return "the file"
    parts: list[str] = []
    rest = place
    if place.startswith("params."):
        return "parameter " + place.split(".", 1)[1]
    match = _GROUP_PLACE.match(place)
    if match:
        gi = int(match.group(1))
        name = names[gi] if gi < len(names) else None
        parts.append(f"group {name!r}" if name else f"group {gi + 1} (unnamed)")
        rest = match.group(2) or ""
    for piece in filter(None, rest.split(".")):
        indexed = _INDEXED.match(piece)
        if indexed:
            parts.append(f"{_ITEM.get(indexed.group(1), indexed.group(1))} {indexed.group(2)}")
        else:
            parts.append(piece.replace("_", " "))
    return ", ".join(parts)


def describe_problems(problems: list[Problem], content: bytes) -> list[str]:
    """Every problem of a refused file as a line that names the group (not its index)."""
    names = _names(content)
    return [
        f"{describe_place(p.place, names)}: "
        + re.sub(r"groups\[(\d+)\]", lambda m: f"group {int(m.group(1)) + 1} in the file", p.message)
        for p in problems
    ]


class FilesPanel(Panel):
    def __init__(self, server, session, stage, store: storage.ScenarioStore) -> None:
        super().__init__(server, session, stage)
        self.store = store
        gui = server.gui
        presets = tuple(resources.preset_names()) or ("(none)",)
        self.preset = gui.add_dropdown(
            "Preset", presets, initial_value="simulation1" if "simulation1" in presets else presets[0]
        )
        self.load_preset = gui.add_button("Load preset", icon=viser.Icon.FOLDER_OPEN)
        self.upload = gui.add_upload_button(
            "Upload scenario", icon=viser.Icon.UPLOAD, mime_type=".json,application/json"
        )
        self.upload_problems = gui.add_markdown("", visible=False)  # why the last upload was refused
        self._transfers: dict[int, str] = {}  # client id -> its last upload's transfer id
        self._watch_uploads()
        self.download = gui.add_button("Download scenario", icon=viser.Icon.DOWNLOAD)
        self.run_files = gui.add_markdown(run_files_line("idle", 0.0))  # what the downloads below need
        self.download_timeline = gui.add_button("Download timeline.csv", icon=viser.Icon.DOWNLOAD)
        self.download_parquet = gui.add_button(
            "Download timeline.parquet", icon=viser.Icon.DOWNLOAD, hint="the run's every robot-step in one Parquet file"
        )
        self.download_summary = gui.add_button("Download summary.json", icon=viser.Icon.DOWNLOAD)
        self.download_rosbag = gui.add_button("Download ROS 2 bag (zip)", icon=viser.Icon.DOWNLOAD)
        self.download_report = gui.add_button("Download report.html", icon=viser.Icon.DOWNLOAD)
        self.save_name = gui.add_text("Save as", "my-program", hint=storage.NAME_RULE)
        self.save = gui.add_button("Save on server", icon=viser.Icon.DEVICE_FLOPPY)
        self.saved = gui.add_dropdown("Saved scenarios", tuple(store.names()) or ("(none)",))
        self.open_saved = gui.add_button("Open saved")
        self._wire()

    def _watch_uploads(self) -> None:
        """Remember each upload's transfer id: viser's client shows its own "File uploaded
        successfully." toast once the bytes arrive, whatever the server makes of them; the handler
        hides it and says what really happened instead (viser 1.1.1 has no public hook for this:
        ``app.viser_compat``)."""
        upload_uuid = viser_compat.handle_uuid(self.upload)

        def started(client_id: int, source: str, transfer: str) -> None:
            if source == upload_uuid:
                self._transfers[client_id] = transfer

        viser_compat.on_upload_start(self.server.viser_server, started)

    def _hide_upload_toast(self, client: viser.ClientHandle | None) -> None:
        if client is None:
            return
        transfer = self._transfers.pop(client.client_id, None)
        if transfer is not None:
            viser_compat.hide_upload_toast(client, transfer)

    def _wire(self) -> None:
        s = self.session

        def download(client) -> None:
            text = scenario_file.dumps(s.document.scenario)
            self.send(client, f"{_slug(s.document.scenario.name)}.json", text.encode())

        def timeline(client) -> None:
            run = s.player.run
            if run is None:
                notify(client, NOT_READY, _not_ready(s, "timeline.csv"), error=True)
                return
            self.send(client, "timeline.csv", run_writer.timeline_csv(run).encode())

        def parquet(client) -> None:
            run = s.player.run
            if run is None:
                notify(client, NOT_READY, _not_ready(s, "timeline.parquet"), error=True)
                return
            self.send(client, "timeline.parquet", b"".join(run_writer.iter_timeline_parquet(run)))

        def summary(client) -> None:
            if s.player.summary is None:
                notify(client, NOT_READY, _not_ready(s, "summary.json"), error=True)
                return
            self.send(client, "summary.json", (json.dumps(s.player.summary, indent=2) + "\n").encode())

        def exported(name: str, filename: str):
            def apply(client) -> None:
                content = self.export_current(client, name, filename)
                if content is not None:
                    self.send(client, filename, content)

            return apply

        def save(client) -> None:
            """Save under NAME: the program is then called NAME (its downloads and its report's title), as
            one undoable edit when it had another name."""
            name = self.save_name.value.strip()
            scenario = s.document.scenario
            try:
                self.store.save(name, dataclasses.replace(scenario, name=name))
            except (storage.BadName, storage.NameTaken, storage.StorageError) as err:
                notify(client, "Not saved", str(err), error=True)
                return
            if scenario.name != name:
                self.edit(client, "set_setting", "name", name)
            self.refresh("saved")
            notify(client, "Saved", f"saved as {name!r} in the data folder")

        def open_saved(client) -> None:
            if self.saved.value in self.store.names():
                self.load_path(client, self.store.path(self.saved.value))

        self.on_press(self.load_preset, lambda client: self.load_path(
            client, resources.presets_dir() / f"{self.preset.value}.json"))  # fmt: skip

        @self.upload.on_upload
        def _(ev) -> None:
            name, content = ev.target.value.name, ev.target.value.content
            self.queue(None, lambda: self.load_upload(ev.client, name, content))

        self.on_press(self.download, download)
        self.on_press(self.download_timeline, timeline)
        self.on_press(self.download_parquet, parquet)
        self.on_press(self.download_summary, summary)
        self.on_press(self.download_rosbag, exported("rosbag", "massgame-rosbag.zip"))
        self.on_press(self.download_report, exported("report", "report.html"))
        self.on_press(self.save, save)
        self.on_press(self.open_saved, open_saved)

    def export_current(self, client, name: str, filename: str = "") -> bytes | None:
        """The finished run through an exporter: a file's bytes, or a folder zipped (``filename``: its
        name for the notice when there is no finished run)."""
        from core.files.exporters import get_exporter, read_run_folder

        run = self.session.player.run
        if run is None:
            notify(client, NOT_READY, _not_ready(self.session, filename or name), error=True)
            return None
        with tempfile.TemporaryDirectory(prefix="massgame-export-") as tmp:
            folder = Path(tmp) / "run"
            run_writer.write_run(run, folder)
            exporter = get_exporter(name)
            options = {}
            if name == "report":  # its folder is deleted below: say where the run came from instead
                options = {"edited": self.edited_since_loaded(), "folder": "Exported from the designer"}
            out = exporter.write(read_run_folder(folder), Path(tmp) / f"{name}{exporter.suffix or ''}", **options)
            if out.is_dir():
                buffer = io.BytesIO()
                with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
                    for item in sorted(out.rglob("*")):
                        zf.write(item, Path("massgame-rosbag") / item.relative_to(out))
                return buffer.getvalue()
            return out.read_bytes()

    def edited_since_loaded(self) -> bool | None:
        """Whether the program differs from the preset of the same name (None: it is no preset)."""
        scenario = self.session.document.scenario
        for name in resources.preset_names():
            try:
                preset = scenario_file.load_scenario(resources.presets_dir() / f"{name}.json")
            except (OSError, ScenarioError):
                continue
            if preset.name == scenario.name:
                return scenario_file.to_document(preset) != scenario_file.to_document(scenario)
        return None

    def send(self, client: viser.ClientHandle | None, filename: str, content: bytes) -> None:
        if client is not None:
            client.send_file_download(filename, content, save_immediately=True)

    def load_path(self, client, path) -> None:
        try:
            self.session.load_file(path)
        except (OSError, ScenarioError, EditRefused) as err:
            notify(client, f"Cannot load {path.name}", str(err), error=True)
            return
        notify(client, "Loaded", f"{path.name}: {self.session.document.scenario.name}")

    def load_upload(self, client, name: str, content: bytes) -> bool:
        """Load an uploaded file; a bad one leaves the current scenario as it was, and every problem
        it has is listed (in the panel, and in a notification), each naming its group."""
        self._hide_upload_toast(client)
        if len(content) > MAX_UPLOAD_BYTES:
            return self._refused(client, name, [f"the file is {len(content)} bytes, over {MAX_UPLOAD_BYTES}"])
        try:
            self.session.load_text(content, name)
        except ScenarioError as err:
            return self._refused(client, name, describe_problems(err.problems, content))
        except EditRefused as err:
            return self._refused(client, name, [str(err)])
        self.upload_problems.visible = False
        notify(client, "Loaded", f"{name}: {self.session.document.scenario.name}")
        return True

    def _refused(self, client, name: str, problems: list[str]) -> bool:
        shown = problems[:MAX_LISTED]
        more = f"\n- and {len(problems) - len(shown)} more" if len(problems) > len(shown) else ""
        count = f"{len(problems)} problem{'s' if len(problems) != 1 else ''}"
        self.upload_problems.content = (
            f'<span style="color:#c62828">**{md_escape(name)} not loaded**</span> ({count}; '
            "the program on stage is unchanged):\n\n" + "\n".join(f"- {md_escape(p)}" for p in shown) + more
        )
        self.upload_problems.visible = True
        tail = f" \u2022 and {len(problems) - len(shown)} more" if more else ""
        body = f"{count}: " + " \u2022 ".join(shown) + tail
        if client is not None:
            client.add_notification(f"{name} not loaded", body, color="red", auto_close_seconds=UPLOAD_NOTICE_S)
        return False

    def refresh(self, kind: str) -> None:
        snap = self.session.showing
        line = run_files_line(snap.status, snap.computed)
        if self.run_files.content != line:  # with the run's end (a run's frames refresh this panel)
            self.run_files.content = line
        if kind in ("saved", "scenario"):
            names = tuple(self.store.names()) or ("(none)",)
            with self.quiet():
                self.saved.options = names


def _slug(name: str) -> str:
    slug = "".join(c if c.isalnum() or c in "-_" else "-" for c in name.lower()).strip("-")
    return slug[:60] or "scenario"


NOT_READY = "Play the program to the end first"
"""The title of the notice a run's download gives when no run of the program on stage has ended."""


def _not_ready(session, filename: str) -> str:
    player = session.player
    computed = player.frames.t_end
    return (
        f"{filename} is made from a finished run, and the program on stage has none (an edit drops the run): "
        f"press Play (speed 'max' is fastest); it is computed to {at_time(computed)} of "
        f"{session.document.scenario.duration:g} s"
    )


def run_files_line(status: str, computed: float) -> str:
    """The line over the run's downloads: where they come from, or what they need."""
    if status in ("finished", "stopped"):
        return f"**The run's files** below: from the run that ended at {at_time(computed)}."
    return (
        "**The run's files** below (timeline, summary, ROS 2 bag, report) need a finished run: "
        "**Play the program to the end first** (speed `max` is fastest)."
    )
