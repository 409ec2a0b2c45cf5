"""Issue 11, finding 6 (the smaller ones): saved-scenario names, a full or read-only data folder, and
user text in the designer's markdown.

A full disk is a 64 KiB tmpfs and a read-only folder a read-only bind mount (chmod does not stop
root): both need mount(2), so these tests run as root (CI does) and skip, saying why, elsewhere.
"""

from __future__ import annotations

import contextlib
import gc
import html
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import viser
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st
from markdown_it import MarkdownIt

import core
from app import storage, viser_compat
from app.main import build_app
from app.settings import Settings
from tests.helpers import TRIANGLE, document, group

ROOT = Path(__file__).resolve().parents[2]
HEADERS = {"Host": "127.0.0.1", "Content-Type": "application/json"}


def doc(name: str = "test", duration: float = 10.0) -> dict:
    return document(
        [group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=duration, name=name
    )


def put(client: TestClient, name: str, body: dict):
    return client.put(f"/api/scenarios/{name}", content=json.dumps(body), headers=HEADERS)


def files(folder: Path) -> list[str]:
    """Every entry of the folder, hidden temporary files included."""
    return sorted(p.name for p in folder.iterdir())


@contextlib.contextmanager
def mount(target: Path, *args: str):
    """``mount ARGS... target`` for the block, then unmounted; skip when mounting is not permitted."""
    target.mkdir(parents=True, exist_ok=True)
    result = subprocess.run(["mount", *args, str(target)], capture_output=True, text=True)
    if result.returncode != 0:
        pytest.skip(f"mount {' '.join(args)} is not permitted here (needs root): {result.stderr.strip()}")
    try:
        yield target
    finally:
        subprocess.run(["umount", "-l", str(target)], check=True)


@contextlib.contextmanager
def read_only(folder: Path):
    """The folder made read-only for root too: a read-only bind mount of itself."""
    with mount(folder, "--bind", str(folder)):
        result = subprocess.run(["mount", "-o", "remount,ro,bind", str(folder)], capture_output=True, text=True)
        if result.returncode != 0:
            pytest.skip(f"cannot remount read-only: {result.stderr.strip()}")
        yield folder


def fill(folder: Path) -> None:
    """Write a filler file until the file system is full."""
    with open(folder / "filler", "wb", buffering=0) as f:
        with contextlib.suppress(OSError):
            while True:
                f.write(b"\0" * 4096)


# -- (a) a name is matched in full ---------------------------------------------------------------


def test_a_name_with_a_trailing_newline_is_refused(tmp_path):
    with TestClient(build_app(Settings(data_dir=tmp_path))) as client:
        response = put(client, "evil%0A", doc())
        assert response.status_code == 422, response.text
        assert "invalid scenario name" in response.json()["error"]
        assert client.get("/api/scenarios/evil%0A", headers=HEADERS).status_code == 422
    assert files(tmp_path / "scenarios") == []
    with pytest.raises(storage.BadName):
        storage.check_name("evil\n")


# -- (b) names that differ only in case are one name -------------------------------------------


def test_names_that_differ_only_in_case_are_one_scenario(tmp_path):
    with TestClient(build_app(Settings(data_dir=tmp_path))) as client:
        assert put(client, "Crossing", doc("first")).status_code == 200
        second = put(client, "crossing", doc("second"))
        assert second.status_code == 409, second.text
        assert second.json()["existing"] == "Crossing" and "'Crossing'" in second.json()["error"]
        assert files(tmp_path / "scenarios") == ["Crossing.json"]
        assert put(client, "Crossing", doc("replaced")).status_code == 200  # the saved spelling replaces it
        assert client.get("/api/scenarios", headers=HEADERS).json() == {"scenarios": ["Crossing"]}
        assert client.get("/api/scenarios/CROSSING", headers=HEADERS).json()["name"] == "replaced"
        assert client.delete("/api/scenarios/crossing", headers=HEADERS).status_code == 204
        assert files(tmp_path / "scenarios") == []


def test_saves_racing_on_case_make_one_file(tmp_path):
    stores = [storage.ScenarioStore(tmp_path), storage.ScenarioStore(tmp_path)]  # the REST API's and the designer's
    scenario = core.load_scenario(ROOT / "scenarios" / "experiment.json")

    def save(store: storage.ScenarioStore, name: str, start: threading.Barrier, outcomes: list[str]) -> None:
        start.wait()
        try:
            store.save(name, scenario)
            outcomes.append("saved")
        except storage.NameTaken:
            outcomes.append("taken")

    for round_ in range(5):
        start, outcomes = threading.Barrier(4), []
        names = (f"Race{round_}", f"race{round_}", f"RACE{round_}", f"rAcE{round_}")
        threads = [threading.Thread(target=save, args=(stores[i % 2], n, start, outcomes)) for i, n in enumerate(names)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(10)
        assert len([n for n in files(tmp_path / "scenarios") if n.lower() == f"race{round_}.json"]) == 1
        assert outcomes.count("saved") >= 1 and len(outcomes) == 4


# -- (c) a full or read-only data folder: JSON errors, nothing changed -------------------------


def test_a_full_data_folder_answers_507_json_and_keeps_the_saved_file(tmp_path):
    data = tmp_path / "data"
    with mount(data, "-t", "tmpfs", "-o", "size=64k", "tmpfs"):
        with TestClient(build_app(Settings(data_dir=data)), raise_server_exceptions=False) as client:
            assert put(client, "keep", doc("kept")).status_code == 200
            saved = (data / "scenarios" / "keep.json").read_bytes()
            fill(data)
            for name in ("keep", "new"):
                response = put(client, name, doc("changed", duration=12.0))
                assert response.status_code == 507, response.text
                body = response.json()
                assert body["reason"] == "full" and "is full" in body["error"] and str(data) in body["error"]
            assert (data / "scenarios" / "keep.json").read_bytes() == saved
            assert files(data / "scenarios") == ["keep.json"]  # no temporary file left, no new.json


def test_a_read_only_data_folder_answers_503_json_on_put_and_delete(tmp_path):
    data = tmp_path / "data"
    with TestClient(build_app(Settings(data_dir=data)), raise_server_exceptions=False) as client:
        assert put(client, "keep", doc("kept")).status_code == 200
        saved = (data / "scenarios" / "keep.json").read_bytes()
        with read_only(data):
            refused = (put(client, "keep", doc("changed")), client.delete("/api/scenarios/keep", headers=HEADERS))
            for response in refused:
                assert response.status_code == 503, response.text
                body = response.json()
                assert body["reason"] == "not writable" and "not writable" in body["error"], body
            assert client.get("/api/scenarios/keep", headers=HEADERS).json()["name"] == "kept"
            assert (data / "scenarios" / "keep.json").read_bytes() == saved
            assert files(data / "scenarios") == ["keep.json"]


def test_the_designer_shows_a_failed_autosave_in_the_panel(tmp_path, make_designer):
    folder = tmp_path / "data"
    folder.mkdir()
    designer = make_designer(autosave=folder / "autosave.json")
    session = designer.session
    session.autosave()
    before = (folder / "autosave.json").read_bytes()
    assert not designer.autosave.status.visible
    with read_only(folder):
        designer.groups.name.value = "renamed"  # an edit, as a browser makes it
        assert session.document.doc["groups"][0]["name"] == "renamed"  # the edit stands
        designer.render_now()
        status = designer.autosave.status
        assert status.visible and "Not autosaved" in status.content and "not writable" in status.content
        assert (folder / "autosave.json").read_bytes() == before
    designer.groups.name.value = "renamed again"  # writable again: the line goes away
    designer.render_now()
    assert not designer.autosave.status.visible
    assert json.loads((folder / "autosave.json").read_text())["groups"][0]["name"] == "renamed again"


def test_the_designer_refuses_a_save_that_differs_only_in_case(tmp_path, make_designer):
    designer = make_designer()
    files_panel = designer.files
    for name in ("Mine", "mine"):
        files_panel.save_name.value = name
        files_panel.save.value = True  # a click
    assert files(tmp_path / "scenarios") == ["Mine.json"]


# -- (d) serve with a read-only data folder -----------------------------------------------------


def test_serve_with_a_read_only_data_folder_exits_2_with_a_sentence(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    with read_only(data):
        result = subprocess.run(
            [sys.executable, "-m", "app.cli", "serve", "scenarios/experiment.json", "--port", "0", "--data", str(data)],
            capture_output=True, text=True, timeout=60, cwd=ROOT,
        )  # fmt: skip
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot use the data folder"), result.stderr
    assert str(data) in lines[0] and "--data" in lines[0]


# -- (e) user text in the designer's markdown ---------------------------------------------------

HOSTILE = "<img src=x onerror=alert(1)>"


def markdown_handles(server: viser.ViserServer) -> list[viser.GuiMarkdownHandle]:
    """Every markdown handle of this server still shown (found from the garbage collector's view of
    live objects, so a panel added later is covered without naming it here)."""
    return [
        o
        for o in gc.get_objects()
        if isinstance(o, viser.GuiMarkdownHandle) and viser_compat.shown_on(o, server.gui)
    ]


def raw_html(markdown: str) -> list[str]:
    """The raw HTML a CommonMark parser finds in the markdown (viser's client renders it unsanitised)."""
    found = []
    for token in MarkdownIt("commonmark").enable("table").parse(markdown):
        if token.type == "html_block":
            found.append(token.content)
        for child in token.children or ():
            if child.type == "html_inline":
                found.append(child.content)
    return found


def head_on_document() -> dict:
    """Two robots head on, fast: the run stops at the collision barrier and the status names them."""
    return document(
        [
            group(HOSTILE, [[0.0, 0.0]], [0.0, 0.0], initial_velocities=[[6.0, 0.0]]),
            group("b|*x*", [[0.0, 0.0]], [1.0, 0.0], initial_velocities=[[-6.0, 0.0]]),
        ],
        duration=5.0,
        name=HOSTILE,
    )


def test_a_group_name_in_the_playback_status_is_text_not_html(make_designer):
    designer = make_designer()
    designer.session.load_document(head_on_document())
    designer.playback.press("Play")
    deadline = time.monotonic() + 30
    while designer.session.player.status == "playing" and time.monotonic() < deadline:
        time.sleep(0.05)
    designer.render_now()
    status = designer.playback.status.content
    assert designer.session.player.status == "stopped", status
    rendered = MarkdownIt("commonmark").render(status)
    assert html.escape(f"{HOSTILE}/0", quote=False) in rendered  # shown as the characters typed
    handles = markdown_handles(designer.server)
    assert designer.playback.status in handles and len(handles) >= 4
    for handle in handles:
        assert not [h for h in raw_html(handle.content) if "img" in h], handle.content


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40))
def test_md_escape_renders_any_text_as_itself(text):
    from app.designer.text import md_escape

    shown = "".join(" " if c < " " or c == "\x7f" else c for c in text)
    rendered = MarkdownIt("commonmark").enable("table").enable("strikethrough").render(f"x {md_escape(text)} x")
    expected = html.escape(shown, quote=True).replace("&#x27;", "'")  # markdown-it leaves ' as it is
    assert rendered == f"<p>x {expected} x</p>\n"


@pytest.mark.browser
def test_in_chromium_a_group_name_shows_as_text_and_makes_no_element(tmp_path):
    """The same, through viser's own markdown renderer (react-markdown with raw HTML) in a real browser."""
    from tests.app.browser import CHROMIUM, CHROMIUM_ARGS, api_url, get_json, need_chromium, serving, wait_for

    need_chromium()
    from playwright.sync_api import sync_playwright

    scenario = tmp_path / "hostile.json"
    scenario.write_text(json.dumps(head_on_document()))
    with serving(str(scenario), data=tmp_path / "data") as (proc, url):
        api = api_url(url)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1000, "height": 700})
                dialogs: list[str] = []
                page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
                page.goto(url)
                wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
                page.get_by_role("button", name="Play").click()
                wait_for(lambda: get_json(f"{api}/designer/state")["player"]["status"] == "stopped", timeout=30)
                wait_for(lambda: "stopped at t" in page.inner_text("body"), timeout=20)
                assert f"{HOSTILE}/0" in page.inner_text("body")  # the characters typed, on screen
                assert page.locator("img[src='x']").count() == 0 and not dialogs
            finally:
                browser.close()
