"""Files: load a preset, upload a file, download the scenario, the run's timeline.csv and
summary.json, save under a name on the server and open a saved one."""

from __future__ import annotations

import io
import json
import tempfile
import zipfile
from pathlib import Path

import viser

from app import resources, storage
from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused
from core import export, scenario_file
from core.errors import ScenarioError

MAX_UPLOAD_BYTES = scenario_file.MAX_FILE_BYTES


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
        self.download = gui.add_button("Download scenario", icon=viser.Icon.DOWNLOAD)
        self.download_timeline = gui.add_button("Download timeline.csv", icon=viser.Icon.DOWNLOAD)
        self.download_summary = gui.add_button("Download summary.json", icon=viser.Icon.DOWNLOAD)
        self.download_rosbag = gui.add_button("Download ROS 2 bag (zip)", icon=viser.Icon.DOWNLOAD)
        self.download_report = gui.add_button("Download report.html", icon=viser.Icon.DOWNLOAD)
        self.save_name = gui.add_text("Save as", "my-program", hint=storage.NAME_RULE)
        self.save = gui.add_button("Save on server", icon=viser.Icon.DEVICE_FLOPPY)
        self.saved = gui.add_dropdown("Saved scenarios", tuple(store.names()) or ("(none)",))
        self.open_saved = gui.add_button("Open saved")
        self._wire()

    def _wire(self) -> None:
        s = self.session

        @self.load_preset.on_click
        def _(ev) -> None:
            self.load_path(ev.client, resources.presets_dir() / f"{self.preset.value}.json")

        @self.upload.on_upload
        def _(ev) -> None:
            self.load_upload(ev.client, ev.target.value.name, ev.target.value.content)

        @self.download.on_click
        def _(ev) -> None:
            text = scenario_file.dumps(s.document.scenario)
            self.send(ev.client, f"{_slug(s.document.scenario.name)}.json", text.encode())

        @self.download_timeline.on_click
        def _(ev) -> None:
            run = s.player.run
            if run is None:
                notify(ev.client, "No finished run yet", _not_ready(s), error=True)
                return
            self.send(ev.client, "timeline.csv", export.timeline_csv(run).encode())

        @self.download_summary.on_click
        def _(ev) -> None:
            if s.player.summary is None:
                notify(ev.client, "No finished run yet", _not_ready(s), error=True)
                return
            self.send(ev.client, "summary.json", (json.dumps(s.player.summary, indent=2) + "\n").encode())

        @self.download_rosbag.on_click
        def _(ev) -> None:
            content = self.export_current(ev.client, "rosbag")
            if content is not None:
                self.send(ev.client, "massgame-rosbag.zip", content)

        @self.download_report.on_click
        def _(ev) -> None:
            content = self.export_current(ev.client, "report")
            if content is not None:
                self.send(ev.client, "report.html", content)

        @self.save.on_click
        def _(ev) -> None:
            name = self.save_name.value.strip()
            try:
                self.store.save(name, s.document.scenario)
            except (storage.BadName, storage.NameTaken, storage.StorageError) as err:
                notify(ev.client, "Not saved", str(err), error=True)
                return
            self.refresh("saved")
            notify(ev.client, "Saved", f"saved as {name!r} in the data folder")

        @self.open_saved.on_click
        def _(ev) -> None:
            if self.saved.value in self.store.names():
                self.load_path(ev.client, self.store.path(self.saved.value))

    def export_current(self, client, name: str) -> bytes | None:
        """The finished run through an exporter: a file's bytes, or a folder zipped."""
        from core.exporters import get_exporter, read_run_folder

        run = self.session.player.run
        if run is None:
            notify(client, "No finished run yet", _not_ready(self.session), error=True)
            return None
        with tempfile.TemporaryDirectory(prefix="massgame-export-") as tmp:
            folder = Path(tmp) / "run"
            export.write_run(run, folder)
            exporter = get_exporter(name)
            out = exporter.write(read_run_folder(folder), Path(tmp) / f"{name}{exporter.suffix or ''}")
            if out.is_dir():
                buffer = io.BytesIO()
                with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
                    for item in sorted(out.rglob("*")):
                        zf.write(item, Path("massgame-rosbag") / item.relative_to(out))
                return buffer.getvalue()
            return out.read_bytes()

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
        """Load an uploaded file; a bad one leaves the current scenario as it was."""
        if len(content) > MAX_UPLOAD_BYTES:
            notify(
                client, f"{name} not loaded", f"the file is {len(content)} bytes, over {MAX_UPLOAD_BYTES}", error=True
            )
            return False
        try:
            self.session.load_text(content, name)
        except (ScenarioError, EditRefused) as err:
            notify(client, f"{name} not loaded", str(err), error=True)
            return False
        notify(client, "Loaded", f"{name}: {self.session.document.scenario.name}")
        return True

    def refresh(self, kind: str) -> None:
        if kind in ("saved", "scenario"):
            names = tuple(self.store.names()) or ("(none)",)
            with self.quiet():
                self.saved.options = names


def _slug(name: str) -> str:
    slug = "".join(c if c.isalnum() or c in "-_" else "-" for c in name.lower()).strip("-")
    return slug[:60] or "scenario"


def _not_ready(session) -> str:
    player = session.player
    computed = player.frames[-1].t if player.frames else 0.0
    return (
        f"the run is computed to t = {computed:g} s of {session.document.scenario.duration:g} s; "
        "play it to the end (speed 'max' is fastest) to download its timeline"
    )
