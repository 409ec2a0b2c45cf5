"""The designer's shared state: the document's revisions, who made each, the player, autosave.

One lock guards it (viser runs sync callbacks on a thread pool, and the REST API reads the same
state), and it is held only to read or swap values: the document is an immutable
:class:`Document`, and every accepted :class:`Command` makes a new revision recorded in the
history. What belongs to one person (selection, click mode, their undo and redo) is a
:class:`ClientState` keyed by viser's client id. Loading the player, writing the autosave and
telling the views happen after the lock is released; the autosave is written by a thread of its
own, which writes the newest revision and skips the ones that were overtaken.
"""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from app import storage
from app.designer.document import KEY_OPS, Command, Document, EditRefused, load_command
from app.designer.history import Frame, FrameHistory
from app.designer.labels import command_words
from app.designer.player import Player
from app.studies import default_pool
from core.checks.static import Flag
from core.errors import ScenarioError
from core.files import scenario_file
from core.files.atomic import atomic_write_text

CLICK_MODES: tuple[str, ...] = ("select", "add waypoint", "add robot")
"""What a click on the ground does; the first is the default: nothing (a casual click adds no waypoint)."""
HISTORY_LIMIT = 1000
"""Accepted commands kept for undo; older ones can no longer be undone."""
GROUP_OPS = frozenset({
    "set_template", "rename_group", "recolor_group", "delete_group", "set_graph", "toggle_edge", "add_robot",
    "move_robot", "delete_robot", "set_start", "append_waypoint", "move_waypoint", "set_waypoint_time",
    "delete_waypoint", "set_interpolation",
}) | KEY_OPS  # fmt: skip
"""The commands that edit one group (their first argument is the group's id)."""
LOCAL = None
"""The client id of edits made from Python (tests, scripts): a person of its own."""


@dataclasses.dataclass(frozen=True)
class Entry:
    """One accepted command in the history."""

    revision: int  # the revision it made
    client: int | None
    command: Command
    scope: frozenset
    kind: str  # "edit", "undo" or "redo"
    before: Document
    after: Document
    since: int | None = None  # the first revision of the key presses this edit ends (``before`` is from then)


@dataclasses.dataclass
class ClientState:
    """What belongs to one person: their selection, click mode, undo and redo, camera requests."""

    client_id: int | None
    group: int | None = None  # the selected group's stable id
    waypoint: int = 0  # the selected waypoint of the selected group
    waypoints: dict[int, int] = dataclasses.field(default_factory=dict)  # each other group's, by id (kept on a switch)
    click_mode: str = CLICK_MODES[0]
    undo: list[int] = dataclasses.field(default_factory=list)  # revisions of their undoable entries
    redo: list[tuple[int, Command]] = dataclasses.field(default_factory=list)  # (undo revision, command)
    robot: int = 0  # the selected robot, within the selected group
    frame_asked: int = 0  # increases when their camera should frame the program
    frame_group: bool = False  # that framing shows only the selected group's robots (Frame group)
    view_frame: int | None = None  # the frame their time slider shows (None: follow the newest)
    highlight: tuple[str, ...] = ()  # the robots of the flag they clicked, by id


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """Everything one drawn frame needs, read under the lock in one go.

    The run's frames are the histories themselves (each a run's own, and thread-safe): each person
    reads the frame their slider shows from them after the lock is let go (an old frame may be
    read back from disk), through ``frame`` and ``ghost``.
    """

    revision: int
    document: Document
    frames: FrameHistory
    ghosts: FrameHistory | None  # the ORCA baseline's, when comparing
    flags: tuple[Flag, ...]
    status: str
    message: str
    computed: float
    compare_orca: bool
    load_revision: int
    n_robots: int
    pictures: tuple[dict, ...] = ()  # the storyboard's pictures so far (Player.pictures)
    checking: bool = False  # the static checks of this revision are not in yet (Player.checking)

    def frame(self, k: int | None) -> Frame | None:
        """Frame k of the run (None: the newest), or None if nothing is computed for this program."""
        frame = self.frames.at(k)
        return frame if frame is not None and frame.z.shape[0] == self.n_robots else None

    def ghost(self, k: int) -> Frame | None:
        """The ORCA baseline's frame k, when comparing and computed for this program."""
        frame = self.ghosts.at(k) if self.ghosts is not None else None
        return frame if frame is not None and frame.z.shape[0] == self.n_robots else None


class AutosaveWriter:
    """A thread that writes the newest document to ``path``; callers never wait for the disk."""

    def __init__(self, path: Path, on_done: Callable[[], None]) -> None:
        self.path = path
        self._on_done = on_done
        self._cond = threading.Condition()
        self._pending: tuple[int, Document] | None = None
        self._written = -1
        self._busy = False
        self._closed = False
        self.failure: storage.StorageError | None = None
        self._thread = threading.Thread(target=self._loop, name="massgame-autosave", daemon=True)
        self._thread.start()

    def request(self, revision: int, document: Document) -> None:
        with self._cond:
            if self._pending is None or self._pending[0] < revision:
                self._pending = (revision, document)
            self._cond.notify_all()

    def write_now(self, document: Document) -> None:
        """Write at once in the calling thread (startup; it holds no session lock)."""
        self._write(document)

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until everything requested is written (tests)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._pending is None and not self._busy, timeout)

    def close(self) -> None:
        self.flush(5.0)
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(5.0)

    def _loop(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None or self._closed)
                if self._pending is None:
                    return
                (revision, document), self._pending = self._pending, None
                if revision <= self._written:
                    continue
                self._busy = True
            try:
                self._write(document)
            finally:
                with self._cond:
                    self._written = max(self._written, revision)
                    self._busy = False
                    self._cond.notify_all()
            self._on_done()

    def _write(self, document: Document) -> None:
        try:
            atomic_write_text(self.path, scenario_file.dumps(document.scenario))
        except OSError as err:
            kept = "the last autosave is kept; the edits since are only in memory: free space or download the scenario"
            self.failure = storage.write_failure(err, "autosave", self.path.parent, kept)
        else:
            self.failure = None


class Session:
    """What every browser tab of the designer sees and edits.

    Args:
        document: the scenario to start from.
        autosave_path: where unsaved work is kept across server restarts (None: not kept).
    """

    def __init__(self, document: Document, autosave_path: Path | None = None) -> None:
        self.lock = threading.RLock()
        self.initial = document
        self._document = document
        self.revision = 0  # increases with every accepted command
        self.load_revision = 0  # the revision of the last load (the cameras frame it)
        self.history: list[Entry] = []
        self._cancelled: set[int] = set()  # revisions of undone entries and of the undos that undid them
        self._words: dict[int, str] = {}  # revision -> the words of the edit (given by its caller), or of the edit
        # an undo or redo at that revision undid or redid
        self._undone: dict[int, int] = {}  # revision of an undo -> the revision of the edit it undid
        self.clients: dict[int | None, ClientState] = {}
        self._departed: ClientState | None = None  # the last page that closed with something to undo or redo
        self.autosave_path = autosave_path
        self.compare_orca = False
        self._listeners: list[Callable[[str], None]] = []
        self.player = Player(on_change=lambda: self._notify("frame"))
        self.player.load(document.scenario, 0)
        self.baseline = Player(on_change=lambda: self._notify("frame"))  # the ORCA ghosts
        self.studies = default_pool()  # the studies' one pool (the server's settings replace it: app.main)
        self._writer = (
            AutosaveWriter(autosave_path, lambda: self._notify("autosave")) if autosave_path is not None else None
        )

    @property
    def document(self) -> Document:
        """The current revision (an immutable value: read it once, use that)."""
        return self._document

    # -- listeners ---------------------------------------------------------------------------

    def on_change(self, listener: Callable[[str], None]) -> None:
        """Call listener(kind) after changes: ``scenario`` (an edit), ``frame`` (the run), ``view``,
        ``autosave``. Listeners only mark what is stale; they never draw."""
        self._listeners.append(listener)

    def _notify(self, kind: str) -> None:
        for listener in list(self._listeners):
            listener(kind)

    # -- per person ----------------------------------------------------------------------------

    def client(self, client_id: int | None) -> ClientState:
        with self.lock:
            state = self.clients.get(client_id)
            if state is None:
                state = self.clients[client_id] = ClientState(client_id)
                ids = self._document.ids
                state.group = ids[0] if ids else None
                if client_id is not LOCAL and self._departed is not None:
                    self._inherit(state, self._departed)
                    self._departed = None
            return state

    def forget(self, client_id: int | None) -> None:
        """A page has closed. Its undo and redo pass to the next page that opens: a reload is a new client
        of viser's, and its first Ctrl+Z should undo what the person did before the reload."""
        with self.lock:
            state = self.clients.pop(client_id, None)
            if state is not None and client_id is not LOCAL and (state.undo or state.redo):
                self._departed = state

    def _inherit(self, state: ClientState, departed: ClientState) -> None:
        """Give ``state`` the undo and redo of a page that closed, its history entries relabelled as theirs
        (so the checks of undo and redo count them as this person's own, not another designer's)."""
        state.undo, state.redo = list(departed.undo), list(departed.redo)
        self.history = [dataclasses.replace(e, client=state.client_id) if e.client == departed.client_id else e
                        for e in self.history]  # fmt: skip

    # -- commands --------------------------------------------------------------------------------

    def submit(self, command: Command, *, client: int | None = LOCAL, base: int | None = None,
               coalesce: bool = False, words: str | None = None) -> Any:  # fmt: skip
        """Apply one command as ``client``'s edit.

        Args:
            command: the edit.
            client: who asks (their undo stack gets it).
            base: the revision the asker saw; the command is refused if another person changed its
                group since then (None: no such check).
            coalesce: the next key press of a value being typed: when the entry before is this person's
                edit of the same thing (op, group and all but the value), the two are one edit to undo
                (its ``before`` the first's); typing "rouge" over "red" is one Undo, not five.
            words: what the person did, in the designer's words ("New program", "applied fix 2 (...)"),
                for undo's and redo's notices (None: ``describe`` says it from the command).

        Raises:
            EditRefused: the command is invalid, its group is gone, or it was made against a stale
                view of its group; nothing changed.
        """
        with self.lock:
            if base is not None:
                self._check_fresh(command, client, base)
            result = self._accept(command, client, "edit")
            state = self.client(client)
            state.redo.clear()
            if coalesce:
                self._coalesce(state)
            if words:
                self._words[self.revision] = words
        self._after_accept()
        return result

    def _coalesce(self, state: ClientState) -> None:
        """Make the newest entry and this person's entry just before it one edit to undo, when both edit the
        same thing (same op, group, scope and arguments but the last, the value)."""
        if len(self.history) < 2 or len(state.undo) < 2:
            return
        prev, last = self.history[-2], self.history[-1]
        if not (prev.revision == last.revision - 1 == state.undo[-2] and state.undo[-1] == last.revision
                and prev.kind == "edit" and prev.client == last.client and prev.scope == last.scope
                and prev.command.op == last.command.op and prev.command.group == last.command.group
                and prev.command.args[:-1] == last.command.args[:-1]):  # fmt: skip
            return
        self.history[-1] = dataclasses.replace(last, before=prev.before, since=prev.since or prev.revision)
        del state.undo[-2]

    def edit(self, op: str, *args: Any, client: int | None = LOCAL, base: int | None = None, coalesce: bool = False,
             words: str | None = None, **kwargs: Any) -> Any:  # fmt: skip
        """Shorthand: ``edit("move_waypoint", group_id, w, at)``; ``edit("set_param", name, value)``."""
        if op in GROUP_OPS:
            if not args:
                raise EditRefused(f"{op} needs a group")
            command = Command.make(op, args[0], *args[1:], **kwargs)
        else:
            command = Command.make(op, None, *args, **kwargs)
        return self.submit(command, client=client, base=base, coalesce=coalesce, words=words)

    def _check_fresh(self, command: Command, client: int | None, base: int) -> None:
        if command.group is None:
            return
        if self.history and base < self.history[0].revision - 1:
            raise EditRefused("this view is too old to edit from: look again and repeat the edit")
        for entry in self.history:
            if entry.revision > base and entry.client != client and _overlaps(entry.scope, command.scope):
                name = _group_name(entry.after, command.group) or _group_name(entry.before, command.group)
                raise EditRefused(
                    f"group {name or command.group!r} was changed by another designer since you saw it "
                    f"(revision {entry.revision}): look again and repeat the edit"
                )

    def _accept(self, command: Command, client: int | None, kind: str) -> Any:
        before = self._document
        after, result = before.apply(command)
        self.revision += 1
        self._document = after
        scope = frozenset({result}) if command.op == "add_group" else command.scope
        self.history.append(Entry(self.revision, client, command, scope, kind, before, after))
        del self.history[:-HISTORY_LIMIT]
        if command.op == "load":
            self.load_revision = self.revision
            for state in self.clients.values():
                state.frame_asked += 1
                state.frame_group = False
        if kind == "edit":
            self.client(client).undo.append(self.revision)
        for state in self.clients.values():  # a selection whose group is gone follows its name, else the first
            state.view_frame, state.highlight = None, ()  # the run is gone: follow the new one
            if state.group not in after.ids:
                # a load (an applied fix or pass-through, its undo) gives every group a new id: the group of
                # the same name is the one the person had selected
                same = after.id_named(before.group(state.group)["name"]) if state.group in before.ids else None
                state.group = same if same is not None else after.ids[0] if after.ids else None
                if same is None:
                    state.waypoint = 0
                state.waypoints = {}
            if state.group is not None:
                state.waypoint = min(state.waypoint, len(after.group(state.group)["path"]["waypoints"]) - 1)
        return result

    def _after_accept(self) -> None:
        """Outside the lock: load the player, ask for an autosave, tell the views."""
        with self.lock:
            revision, document = self.revision, self._document
        self.player.load(document.scenario, revision)
        self._load_baseline(document, revision)
        if self._writer is not None:
            self._writer.request(revision, document)
        self._notify("scenario")

    # -- undo and redo, per person ---------------------------------------------------------------

    def undo(self, client: int | None = LOCAL) -> str:
        """Undo ``client``'s last command. Returns what was undone.

        Raises:
            EditRefused: nothing to undo, or a later command by someone else depends on it.
        """
        with self.lock:
            state = self.client(client)
            entry = self._undoable(state)
            if entry is None:
                raise EditRefused("nothing of yours to undo")
            self._no_later_by_others(entry, client, "undo")
            self._accept(entry.before.restore_command(entry.scope), client, "undo")
            self._cancelled |= {entry.revision, self.revision}  # the pair no longer weighs on others
            if entry.since is not None:  # and the key presses it ended
                self._cancelled |= set(range(entry.since, entry.revision))
            state.undo.pop()
            state.redo.append((self.revision, entry.after.restore_command(entry.scope)))
            what = self._words.get(entry.revision) or describe(entry.command, entry.before)  # a redo's: its edit's
            self._words[self.revision] = what
            self._undone[self.revision] = self._undone.get(entry.revision, entry.revision)
            del_old(self._words, self.history)
            del_old(self._undone, self.history)
        self._after_accept()
        return what

    def redo(self, client: int | None = LOCAL) -> str:
        """Redo ``client``'s last undone command. Raises EditRefused as ``undo`` does."""
        with self.lock:
            state = self.client(client)
            if not state.redo:
                raise EditRefused("nothing of yours to redo")
            undone_at, command = state.redo[-1]
            entry = next((e for e in self.history if e.revision == undone_at), None)
            if entry is None:
                raise EditRefused("that undo is too old to redo")
            self._no_later_by_others(entry, client, "redo")
            self._accept(command, client, "redo")
            state.redo.pop()
            state.undo.append(self.revision)
            what = self._words.get(undone_at) or describe(command, entry.before)  # the edit undone, not "restore"
            self._words[self.revision] = what
            del_old(self._words, self.history)
        self._after_accept()
        return what

    def replaced_since(self, revision: int) -> bool:
        """Whether the program was replaced after ``revision``: a load (New program, an applied fix), the undo
        or redo of one, or an undo of an edit made at or before ``revision`` (an undo past it)."""
        with self.lock:
            return any(
                e.revision > revision and ("all" in e.scope or self._undone.get(e.revision, revision + 1) <= revision)
                for e in self.history
            )

    def _undoable(self, state: ClientState) -> Entry | None:
        while state.undo:
            entry = next((e for e in self.history if e.revision == state.undo[-1]), None)
            if entry is not None:
                return entry
            state.undo.clear()  # older than the history keeps
        return None

    def _no_later_by_others(self, entry: Entry, client: int | None, what: str) -> None:
        for later in self.history:
            if (
                later.revision > entry.revision
                and later.client != client
                and later.revision not in self._cancelled
                and _overlaps(later.scope, entry.scope)
            ):
                raise EditRefused(
                    f"cannot {what}: another designer's later edit ({describe(later.command, later.before)}, "
                    f"revision {later.revision}) depends on it"
                )

    def replay(self) -> Document:
        """The initial document with every accepted command applied in order (a check of the history)."""
        document = self.initial
        for entry in self.history:
            document, _ = document.apply(entry.command)
        return document

    # -- loading -------------------------------------------------------------------------------

    def load_document(self, doc: dict[str, Any], *, client: int | None = LOCAL, words: str | None = None) -> None:
        """Replace the scenario (a preset, an upload, a saved file); refused if invalid. ``words``: what the
        person did (undo's notice; default "loaded 'NAME'")."""
        self.submit(load_command(doc), client=client, words=words)

    def new_program(self, *, client: int | None = LOCAL) -> None:
        """An empty stage (undoable like any edit)."""
        from app.designer.document import empty_document

        self.load_document(empty_document(), client=client, words="New program")

    def load_text(self, text: str | bytes, source: str, *, client: int | None = LOCAL) -> None:
        """Load scenario text (an upload); raises ScenarioError with the places, changes nothing."""
        scenario = scenario_file.parse_scenario(text, source)
        self.load_document(scenario_file.to_document(scenario), client=client)

    def load_file(self, path: Path, *, client: int | None = LOCAL, words: str | None = None) -> None:
        """Load a scenario file (a saved one) through the bounded loader; raises ScenarioError or
        OSError, changes nothing then."""
        self.load_document(scenario_file.to_document(scenario_file.load_scenario(path)), client=client, words=words)

    # -- the run ---------------------------------------------------------------------------------

    def _load_baseline(self, document: Document, revision: int) -> None:
        import dataclasses as dc

        if self.compare_orca:
            if self.baseline.load(dc.replace(document.scenario, controller="orca"), revision):
                self.baseline.set_speed(float("inf"))
                self.baseline.play()
        else:
            self.baseline.invalidate()

    def set_compare_orca(self, on: bool) -> None:
        """Run the ORCA baseline on the same scenario (at full speed) and show it beside the real run."""
        with self.lock:
            self.compare_orca = bool(on)
            revision, document = self.revision, self._document
        self._load_baseline(document, revision + 1 if on else revision)
        self._notify("scenario")

    def show_frame(self, k: int | None, highlight: tuple[str, ...] | None = None, *,
                   client: int | None = LOCAL) -> None:  # fmt: skip
        """Show ``client`` frame k (None: follow the newest), optionally highlighting robots by id.
        Only that person's slider and stage move; the caller marks their view stale."""
        with self.lock:
            state = self.client(client)
            state.view_frame = k
            if highlight is not None:
                state.highlight = tuple(highlight)

    def snapshot(self) -> Snapshot:
        """One consistent view of everything drawn, taken under the lock."""
        with self.lock:
            player = self.player
            n = sum(g.size for g in self._document.scenario.groups)
            frames = player.frames
            ghosts = self.baseline.frames if self.compare_orca else None
            return Snapshot(
                self.revision, self._document, frames, ghosts, tuple(player.flags_now), player.status, player.message,
                frames.t_end, self.compare_orca, self.load_revision, n, player.pictures(), player.checking,
            )  # fmt: skip

    # -- autosave --------------------------------------------------------------------------------

    def autosave(self) -> None:
        """Write the current document now (startup and tests; no lock is held while writing)."""
        if self._writer is not None:
            self._writer.write_now(self._document)

    def wait_autosaved(self, timeout: float = 10.0) -> bool:
        return True if self._writer is None else self._writer.flush(timeout)

    @property
    def autosave_failure(self) -> storage.StorageError | None:
        """Why the last autosave failed (full or read-only folder); None when it worked."""
        return None if self._writer is None else self._writer.failure

    @property
    def autosave_error(self) -> str | None:
        """Why the last autosave failed, as a sentence; None when it worked."""
        failure = self.autosave_failure
        return None if failure is None else str(failure)

    @classmethod
    def restore(cls, autosave_path: Path) -> Session | None:
        """The session autosaved at this path, if there is a valid one."""
        try:
            scenario = scenario_file.load_scenario(autosave_path)
        except (OSError, ScenarioError, json.JSONDecodeError):
            return None
        return cls(Document.from_scenario(scenario), autosave_path)

    def close(self) -> None:
        self.studies.close()
        self.player.close()
        self.baseline.close()
        if self._writer is not None:
            self._writer.close()


def _overlaps(a: frozenset, b: frozenset) -> bool:
    return "all" in a or "all" in b or bool(a & b)


def _group_name(document: Document, gid: int | None) -> str | None:
    return document.group(gid)["name"] if gid in document.ids else None


def del_old(words: dict[int, str], history: list) -> None:
    """Forget the words of undos and redos older than the history keeps."""
    oldest = history[0].revision if history else 0
    for revision in [r for r in words if r < oldest]:
        del words[revision]


def describe(command: Command, before: Document) -> str:
    """A few words for a command in the designer's words ("moved a waypoint of red", "control period 0.1 ->
    0.05 s", "loaded 'simulation1'"), for undo's messages."""
    if command.op == "load":
        try:
            name = json.loads(command.args[0]).get("name")
        except (ValueError, AttributeError, IndexError):
            name = None
        return f"loaded {name!r}" if name else "loaded a program"
    if command.op == "restore":
        return "put back the program as it was"
    return command_words(command, before, _group_name(before, command.group))


__all__ = ["CLICK_MODES", "ClientState", "EditRefused", "Session", "Snapshot"]
