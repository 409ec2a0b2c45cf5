"""Undo, redo (buttons, and Ctrl+Z / Ctrl+Shift+Z through viser's command hotkeys), a new empty
program, and "Frame all" / "Frame group" (the selected group's robots, as they stand) for the camera.
Undo and redo are this person's own: each undoes their own last command, refused with a message when a
later edit by someone else depends on it."""

from __future__ import annotations

import contextlib

import viser

from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused


class EditPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.buttons = gui.add_button_group("Edit", ("Undo", "Redo", "New program", "Frame all", "Frame group"))
        self.on_press(self.buttons, self.press, which=True)
        self.commands = []
        self._notice: viser.NotificationHandle | None = None  # the last notice of what Undo or Redo did
        for label, modifier in (("Undo", "cmd/ctrl"), ("Redo", "cmd/ctrl+shift")):
            command = gui.add_command(label, hotkey="Z", modifier=modifier, description=f"{label} your last edit")
            command.on_trigger(lambda ev, label=label: self.queue(None, lambda: self.press(ev.client, label)))
            self.commands.append(command)

    def press(self, client: viser.ClientHandle | None, button: str) -> str:
        """Undo, Redo, New program or Frame all; returns what happened."""
        person = self.session
        try:
            if button == "Undo":
                what = "Undid: " + person.undo()
            elif button == "Redo":
                what = "Redid: " + person.redo()
            elif button == "New program":
                person.new_program()
                what = "new empty program (Undo brings the old one back)"
            elif button == "Frame group":  # the selected group's robots as they stand: its picture, big
                person.frame_all(group=True)
                return "framed the group"
            else:
                person.frame_all()
                return "framed"
        except EditRefused as err:
            notify(client, f"{button} refused", str(err), error=True)
            return str(err)
        self.say(client, button, what)
        return what

    def say(self, client: viser.ClientHandle | None, title: str, body: str) -> None:
        """This person's one notice of what Undo, Redo or New program did: the next replaces it (five
        undos in a row leave one notice, the last, not five stacked)."""
        if client is None:
            return
        old, self._notice = self._notice, None
        if old is not None:
            with contextlib.suppress(Exception):  # closed by the person or by itself already
                old.remove()
        self._notice = client.add_notification(title, body, auto_close_seconds=6.0)
