"""The designer's state model: commands on revisions, one selection and one undo per person,
per-run player tokens, autosave off the lock, and a stress test of two people editing at once."""

from __future__ import annotations

import json
import logging
import random
import threading
import time
from pathlib import Path

import pytest

import core
from app.designer.document import Document, EditRefused
from app.designer.session import Session

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
EXPERIMENT = core.files.scenario_file.to_document(core.load_scenario(PRESETS / "experiment.json"))


def session_of(tmp_path: Path) -> Session:
    return Session(Document.new(EXPERIMENT), tmp_path / "autosave.json")


# -- undo and redo, per person ------------------------------------------------------------------


def test_each_person_undoes_their_own_last_command(tmp_path):
    s = session_of(tmp_path)
    red, blue = s.document.ids
    s.edit("append_waypoint", red, (1.0, 1.0), client=1)
    s.edit("append_waypoint", blue, (5.0, 5.0), client=2)
    s.undo(client=1)  # 1's edit goes; 2's, made later, stays
    assert len(s.document.group(red)["path"]["waypoints"]) == len(EXPERIMENT["groups"][0]["path"]["waypoints"])
    assert s.document.group(blue)["path"]["waypoints"][-1]["at"] == [5.0, 5.0]
    with pytest.raises(EditRefused, match="nothing of yours to undo"):
        s.undo(client=1)
    s.redo(client=1)
    assert s.document.group(red)["path"]["waypoints"][-1]["at"] == [1.0, 1.0]
    assert s.replay().same_content(s.document)
    s.close()


def test_undo_is_refused_when_a_later_edit_by_the_other_depends_on_it(tmp_path):
    s = session_of(tmp_path)
    red, _ = s.document.ids
    s.edit("set_start", red, (0.5, 0.5), client=1)
    s.edit("rename_group", red, "crimson", client=2)
    before = s.document
    with pytest.raises(EditRefused, match=r"another designer's later edit \(renamed red to 'crimson', revision 2\)"):
        s.undo(client=1)
    assert s.document is before  # nothing changed
    s.undo(client=2)
    s.undo(client=1)  # now nothing of 2's depends on it
    assert s.document.group(red)["start"] == EXPERIMENT["groups"][0]["start"]
    s.close()


def test_undo_of_a_delete_brings_the_group_back_with_its_id_and_a_load_is_undone_whole(tmp_path):
    s = session_of(tmp_path)
    red, blue = s.document.ids
    s.edit("delete_group", red, client=1)
    assert s.document.ids == (blue,)
    s.undo(client=1)
    assert s.document.ids == (red, blue) and s.document.group(red)["name"] == "red"
    s.new_program(client=2)
    assert s.document.ids == ()
    s.undo(client=2)
    assert s.document.ids == (red, blue) and s.document.doc == Document.new(EXPERIMENT).doc
    s.close()


def test_an_edit_against_a_stale_view_or_a_removed_group_is_refused(tmp_path):
    s = session_of(tmp_path)
    red, blue = s.document.ids
    seen = s.revision  # person 1 looks at the stage
    s.edit("set_waypoint_time", red, 0, 1.0, client=2)  # person 2 changes red
    with pytest.raises(EditRefused, match="changed by another designer since you saw it"):
        s.edit("move_waypoint", red, 0, (9.0, 9.0), client=1, base=seen)
    s.edit("move_waypoint", blue, 0, (9.0, 9.0), client=1, base=seen)  # blue was not touched: fine
    s.edit("delete_group", blue, client=2)
    with pytest.raises(EditRefused, match="no longer exists"):
        s.edit("rename_group", blue, "ghost", client=1)
    assert s.document.group_names == ["red"]
    s.close()


# -- the player: one token per run ---------------------------------------------------------------


def test_a_new_run_never_receives_frames_of_the_old_one_and_no_call_waits_for_a_worker(tmp_path):
    s = session_of(tmp_path)
    player = s.player
    player.set_speed(float("inf"))
    slowest = 0.0
    for _ in range(15):  # restarts and edits while the worker computes
        player.play()
        time.sleep(0.02)
        start = time.monotonic()
        player.restart()
        s.edit("set_param", "c1z", 0.002 + random.random() * 1e-3)
        slowest = max(slowest, time.monotonic() - start)
    player.play()
    assert player.wait(60)
    ks = [f.k for f in player.frames]
    assert ks == list(range(len(ks))) and player.status == "finished"  # one run's frames, in order
    assert slowest < 2.0, slowest  # (the old code joined the worker under the lock, up to 10 s)
    s.close()


def test_autosave_is_written_by_its_own_thread_with_the_newest_revision(tmp_path):
    s = session_of(tmp_path)
    red, _ = s.document.ids
    for k in range(20):
        s.edit("set_start", red, (k * 0.1, 0.0))
    assert s.wait_autosaved()
    saved = json.loads((tmp_path / "autosave.json").read_text())
    assert saved["groups"][0]["start"] == pytest.approx([1.9, 0.0])
    s.close()


# -- the stress test -----------------------------------------------------------------------------


class Errors(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_two_people_editing_different_groups_200_commands_each(make_designer, browser):
    designer = make_designer(EXPERIMENT, live=True)  # the render thread draws throughout
    session = designer.session
    errors = Errors()
    logging.getLogger().addHandler(errors)
    thread_errors: list = []
    old_hook = threading.excepthook
    threading.excepthook = lambda args: thread_errors.append(args)
    browser(designer, drain=True)  # one page whose panels are refreshed during the test
    landed: dict[int, list] = {1: [], 2: []}  # (revision made, selected id) of each accepted group edit
    counts: dict[int, dict[str, int]] = {1: {}, 2: {}}

    def person(cid: int, home: str, seed: int) -> None:
        rng = random.Random(seed)
        me = designer.person(cid)
        for _ in range(200):
            doc = session.document
            gid = doc.id_named(home)
            mine = [g for g, n in zip(doc.ids, doc.group_names, strict=True) if n.startswith(f"{home}-")]
            op = rng.choice(["waypoint", "move", "start", "robot", "add", "delete", "undo", "redo", "play", "load"])
            if op == "load" and rng.random() > 0.15 or op == "delete" and not mine:
                op = "move"  # loads are rare (each replaces the other's groups); delete only groups of one's own
            target = rng.choice(mine) if op == "delete" else gid
            me.select(group=target)
            try:
                if op == "undo":
                    me.undo()
                elif op == "redo":
                    me.redo()
                elif op == "play":
                    rng.choice([session.player.play, session.player.pause, session.player.restart])()
                elif op == "load":
                    me.load_document(EXPERIMENT)
                elif op == "add":
                    taken = set(session.document.group_names)
                    name = next(f"{home}-{k}" for k in range(1000) if f"{home}-{k}" not in taken)
                    me.edit("add_group", "line", count=2, spacing=1.0, name=name)
                elif target is None:
                    continue
                else:
                    selected = me.selected_group
                    point = (rng.uniform(-3, 3), rng.uniform(-3, 3))
                    if op == "waypoint":
                        me.edit("append_waypoint", selected, point, base=None)
                    elif op == "move":
                        me.edit("move_waypoint", selected, 0, point, base=None)
                    elif op == "start":
                        me.edit("set_start", selected, point, base=None)
                    elif op == "robot":
                        me.edit("add_robot", selected, point, base=None)
                    else:
                        me.edit("delete_group", selected, base=None)
                    landed[cid].append((session.revision, selected))
            except EditRefused:
                counts[cid]["refused"] = counts[cid].get("refused", 0) + 1
                continue
            counts[cid][op] = counts[cid].get(op, 0) + 1

    workers = [threading.Thread(target=person, args=(cid, home, cid)) for cid, home in ((1, "red"), (2, "blue"))]
    try:
        for w in workers:
            w.start()
        for w in workers:
            w.join(240)
        assert not any(w.is_alive() for w in workers)
        # The render thread draws the final state (a render_now here would be a second thread drawing
        # the same layers at once: a draw that raises is logged, and the log is checked below).
        deadline = time.monotonic() + 30
        while designer.stage.revision != session.revision and time.monotonic() < deadline:
            time.sleep(0.05)
        assert designer.stage.revision == session.revision
        time.sleep(0.3)  # and refreshes the page's view of it
    finally:
        threading.excepthook = old_hook
        logging.getLogger().removeHandler(errors)
    assert not errors.records, [r.getMessage() for r in errors.records][:5]
    assert not thread_errors, thread_errors[:3]
    # Each accepted group edit changed exactly the group its person had selected, and no other.
    entries = {e.revision: e for e in session.history}
    for cid, edits in landed.items():
        for revision, selected in edits:
            entry = entries.get(revision)
            if entry is None or entry.client != cid:
                continue  # the other person's edit landed between (the revision read is theirs)
            assert entry.command.group == selected
            before = dict(zip(entry.before.ids, entry.before.doc["groups"], strict=True))
            after = dict(zip(entry.after.ids, entry.after.doc["groups"], strict=True))
            changed = {g for g in set(before) | set(after) if before.get(g) != after.get(g)}
            assert changed == {selected}, (cid, entry.command)
    # The final document is the accepted commands replayed from the first revision.
    assert session.replay().same_content(session.document)
    for cid in (1, 2):  # every kind of command was tried and accepted at least once
        assert {"waypoint", "move", "add", "delete", "undo", "play"} <= set(counts[cid]), counts[cid]
