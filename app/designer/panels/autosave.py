"""Autosave: a red line at the top of the panel while the autosave fails (a full or read-only data
folder), and a notification in every open tab when it starts failing and when it works again."""

from __future__ import annotations

from app.designer.panels.base import Panel
from app.designer.text import md_escape


class AutosavePanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        self.status = server.gui.add_markdown("", visible=False)
        self._shown: str | None = None
        self.refresh("scenario")

    def refresh(self, kind: str) -> None:
        error = self.session.autosave_error
        if error == self._shown:
            return
        was_failing, self._shown = self._shown is not None, error
        if error is not None:
            self.status.content = f'<span style="color:#c62828">**Not autosaved:** {md_escape(error)}</span>'
            self.status.visible = True
        else:
            self.status.visible = False
        for client in self.server.get_clients().values():
            if error is not None:
                client.add_notification("Autosave failed", error, color="red", auto_close_seconds=None)
            elif was_failing:
                client.add_notification("Autosave works again", "the edits are kept", auto_close_seconds=6.0)
