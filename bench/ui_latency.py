"""How long the designer takes from a person's input to the new value on their screen (issue 24 item 3).

    python bench/ui_latency.py                       # this tree, mass-game, 20 tries per action
    python bench/ui_latency.py --base /path/to/tree  # the same against another checkout first (the baseline)
    python bench/ui_latency.py --tries 5 --actions select,undo
    python bench/ui_latency.py --browsers gpu-process,software-compositing  # each tree in both set-ups
    python bench/ui_latency.py --software-compositing                       # the old --disable-gpu launch

A real ``massgame serve`` on the preset (160 robots for mass-game) and a real headless Chromium at
1400 x 900, launched as ``BROWSERS`` says: by default ``gpu-process`` (WebGL and the page's compositing
in Chromium's GPU process, on SwiftShader since this machine has no GPU: the page's main thread hands a
frame over and goes on, as in a user's browser with a GPU); ``software-compositing`` is ``--disable-gpu``
(the tests' launch), where every 3D frame ends with the canvas read back on the page's main thread, which
holds every field and click behind it. Each tree and set-up gets a server and a browser of its own.
Each try is timed inside the page: from the input event (the click on an option or a
button, the typing of a value) until the page shows what the server made of it (the DOM field or
dropdown that shows the new value, the stage node that moved, the file handed to the browser). The
clock is the page's own (``performance.now()``), stamped by a capture listener and by a 4 ms poll.

The actions:
    select      pick another group in the Groups tab's "Group"; done when "Name" shows it.
    waypoint    type a new x of the selected group's waypoint (Path tab); done when the stage's
                waypoint marker stands there (the client's scene state).
    add         press "Add group"; done when "Group" shows the new group.
    undo, redo  press Undo / Redo after a waypoint time edit; done when the Path tab's "Waypoint"
                shows the old / new time.
    preview     toggle "Preview fix" on (done when the fix's ghost paths are on the stage) and off
                (done when they are gone); needs a fix list: a Repair search is run first (untimed),
                on --repair-program (mass-game holds: there is nothing to repair); by default a
                two-swarm crossing that a 5 s stagger fixes, whose search ends in about 10 s.
    apply       press "Apply fix"; done when its notification ("Applied") is on the page (then Undo,
                untimed, brings the searched program back; a fix is applied only to the revision it
                was found for, so each later try searches again, untimed: --apply-tries bounds the tries).
    download    press "Download summary.json" after a finished run; done when the file is handed over
                (the page's click on the file's link, stamped in the page). "download (poll)" is when
                the 25 ms poll saw that click: later by whatever held the page's main thread then
                (with software WebGL, the read-back of the 3D frame that handed the file over).

Prints one table per tree: action, tries, median and p95 in ms, then the machine. A try that sees
nothing within 30 s counts as 30 s and is said. Benchmarks print figures; nothing here asserts.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import machine_line  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
_COMMON_ARGS = ["--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync"]  # fmt: skip
BROWSERS: dict[str, list[str]] = {
    # WebGL and the page's compositing in Chromium's GPU process, on SwiftShader (this machine has no GPU):
    # the page's main thread hands its frames over and goes on, as in a user's browser with a GPU.
    "gpu-process": [*_COMMON_ARGS, "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
    # --disable-gpu: software compositing; every 3D frame ends with the canvas read back on the page's
    # main thread (GLES2::ReadPixels, 100-450 ms here), which holds every field and click behind it.
    "software-compositing": [*_COMMON_ARGS, "--disable-gpu", "--enable-unsafe-swiftshader"],
}
"""Chromium's launch arguments per browser set-up (``--browsers``): the first is the default."""
CHROMIUM_ARGS = BROWSERS["gpu-process"]
ACTIONS = ("select", "waypoint", "add", "undo", "redo", "preview", "apply", "download")
TIMEOUT_MS = 30_000

# In the page: the time of the first input event after a reset, and of the first poll that sees
# the expected value (both performance.now(), ms).
PAGE_HOOKS = r"""
window.__lat = {t0: null, t1: null, pred: null, download: null};
for (const kind of ['pointerdown', 'keydown', 'input', 'change']) {
  document.addEventListener(kind, () => { if (window.__lat.t0 === null) window.__lat.t0 = performance.now(); }, true);
}
const click = HTMLAnchorElement.prototype.click;
HTMLAnchorElement.prototype.click = function () {
  if (this.download) window.__lat.download = {name: this.download, t: performance.now()};
  return click.call(this);
};
window.__field = (label) => {
  const l = [...document.querySelectorAll('label')].find((e) => e.textContent.trim() === label);
  if (!l) return null;
  let box = l;
  while (box && !(box.className && String(box.className).includes('Flex-root'))) box = box.parentElement;
  return box ? box.querySelector('input:not([type=hidden])') : null;
};
window.__node = (name) => {
  const node = window.__viserSceneTree && window.__viserSceneTree.getState()[name];
  return node ? node.message.props : null;
};
window.__markerAt = (x) => {
  const p = window.__node('/paths/waypoints');
  if (!p) return false;
  const a = p.batched_positions;
  for (let i = 0; i < a.length; i += 3) if (Math.abs(a[i] - x) < 1e-3) return true;
  return false;
};
window.__markers = () => Array.from(window.__node('/paths/waypoints').batched_positions);
window.__markersDiffer = (r) => {
  const p = window.__node('/paths/waypoints');
  if (!p) return false;
  const a = p.batched_positions;
  if (a.length !== r.length) return true;
  for (let i = 0; i < a.length; i++) if (Math.abs(a[i] - r[i]) > 1e-4) return true;
  return false;
};
window.__notes = (title) => [...document.querySelectorAll('.mantine-Notification-title')]
  .filter((e) => e.textContent === title).length;
window.__newGroup = (before) => {
  const v = window.__field('Group').value;
  return v !== before && /^group\d+$/.test(v);
};
setInterval(() => {
  const lat = window.__lat;
  if (lat.pred !== null && lat.t0 !== null && lat.t1 === null) {
    try { if (lat.pred()) lat.t1 = performance.now(); } catch (e) {}
  }
}, 25);
"""


class Output:
    """What a server printed, read as it comes (a full pipe would block the server)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def problems(self) -> list[str]:
        """The lines that a person should never see while editing: tracebacks and ERROR lines."""
        return [line for line in self.lines if "Traceback" in line or re.search(r"\bERROR\b", line)]


@contextlib.contextmanager
def serving(tree: Path, program: Path, data: Path, output: Output):
    """``python -m app.cli serve PROGRAM`` of ``tree`` (its own code on the path) on a free port; yields the URL.
    Everything it prints goes to ``output``, up to its exit on Ctrl-C (SIGINT)."""
    env = {**{k: v for k, v in os.environ.items() if k != "MASSGAME_TOKEN"}, "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": str(tree)}  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", str(program), "--port", "0",
         "--data", str(data)], cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        url = None
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and url is None:
            line = proc.stdout.readline()
            if not line:
                break
            match = re.search(r"open (http://\S+/designer/\S*)", line)
            url = match.group(1) if match else None
        if url is None:
            raise RuntimeError(f"massgame serve in {tree} printed no URL")
        reader = threading.Thread(target=lambda: output.lines.extend(iter(proc.stdout.readline, "")), daemon=True)
        reader.start()
        yield url
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
        if "reader" in locals():
            reader.join(5)


class Page:
    """The designer in Chromium, with the latency hooks."""

    def __init__(self, page) -> None:
        self.page = page

    def field(self, label: str):
        return self.page.locator(f'label:text-is("{label}")').locator(
            "xpath=ancestor::div[contains(@class,'Flex-root')][1]"
        )

    def input(self, label: str):
        return self.field(label).locator("input:not([type=hidden])").first

    def tab(self, name: str) -> None:
        self.page.get_by_role("tab", name=name).click()
        self.page.wait_for_timeout(300)

    def value(self, label: str) -> str:
        return self.page.evaluate("(l) => { const i = window.__field(l); return i ? i.value : null; }", label)

    def timed(self, act, predicate: str, stamp: str | None = None) -> float:
        """ms from the first input event of ``act()`` until ``predicate`` (JS, no arguments) holds (seen
        by the poll), or until the time ``stamp`` (JS, a performance.now() the page recorded) once it does."""
        self.page.evaluate(
            f"() => {{ window.__lat.t0 = null; window.__lat.t1 = null; window.__lat.pred = {predicate}; }}"
        )
        act()
        try:
            self.page.wait_for_function("() => window.__lat.t1 !== null", timeout=TIMEOUT_MS, polling=20)
        except Exception:  # noqa: BLE001 - a try that never shows the value counts as the timeout
            self.page.evaluate("() => { window.__lat.pred = null; }")
            print("    (a try saw nothing within 30 s)", file=sys.stderr)
            return float(TIMEOUT_MS)
        lat = self.page.evaluate(
            f"() => {{ const l = window.__lat; l.pred = null; return [l.t0, {stamp or 'l.t1'}]; }}"
        )
        return lat[1] - lat[0]

    def choose(self, label: str, option: str, predicate: str) -> float:
        self.input(label).click()
        opt = self.page.get_by_role("option", name=option, exact=True)
        opt.wait_for(timeout=10_000)
        return self.timed(opt.click, predicate)

    def type_into(self, box, text: str, predicate: str) -> float:
        def act() -> None:
            box.fill(text)
            box.press("Enter")

        ms = self.timed(act, predicate)
        box.blur()
        return ms

    def button(self, name: str):
        return self.page.get_by_role("button", name=name, exact=True).first


def js(value) -> str:
    return json.dumps(value)


class Action:
    """One kind of try: ``setup`` (untimed), then ``one(k)`` per try (a dict action -> ms), then ``teardown``."""

    names: tuple[str, ...] = ()

    def __init__(self, p: Page, groups: list[str], budget: float) -> None:
        self.p, self.groups, self.budget = p, groups, budget
        self.ok = True

    def setup(self) -> None:
        pass

    def one(self, k: int) -> dict[str, float]:
        raise NotImplementedError

    def teardown(self) -> None:
        pass


class Select(Action):
    names = ("select",)

    def setup(self) -> None:
        self.p.tab("Groups")

    def one(self, k: int) -> dict[str, float]:
        name = self.groups[(k + 1) % len(self.groups)]
        return {"select": self.p.choose("Group", name, f"() => window.__field('Name').value === {js(name)}")}

    def teardown(self) -> None:
        name = self.groups[0]
        self.p.choose("Group", name, f"() => window.__field('Name').value === {js(name)}")


def _marker_at(x: float) -> str:
    """JS: some waypoint marker of the stage stands at x (float32 as the client holds it)."""
    return f"() => window.__markerAt({x})"


class Waypoint(Action):
    names = ("waypoint",)

    def setup(self) -> None:
        self.p.tab("Path")
        self.box = self.p.input("Waypoint x, y (m)")
        self.start = float(self.box.input_value())

    def one(self, k: int) -> dict[str, float]:
        x = round(self.start + 0.25 * (1 + k % 2), 2)
        return {"waypoint": self.p.type_into(self.box, f"{x:g}", _marker_at(x))}

    def teardown(self) -> None:
        self.p.type_into(self.box, f"{self.start:g}", _marker_at(self.start))


class AddGroup(Action):
    names = ("add",)

    def setup(self) -> None:
        self.p.tab("Groups")
        if not self.p.button("Add group").is_visible():
            self.p.page.get_by_text("New formation", exact=True).first.click()
            self.p.page.wait_for_timeout(300)
        self.added = 0

    def one(self, k: int) -> dict[str, float]:
        before = self.p.value("Group")
        ms = self.p.timed(lambda: self.p.button("Add group").click(), f"() => window.__newGroup({js(before)})")
        self.added += 1
        return {"add": ms}

    def teardown(self) -> None:
        for _ in range(self.added):  # back to the preset (untimed)
            self.p.button("Undo").click()
            self.p.page.wait_for_timeout(200)
        self.p.page.wait_for_timeout(1500)


def _waypoint_label_has(t: float) -> str:
    """The Path tab's "Waypoint" shows time ``t``: "2: t = 8.0 s" (or "2: t = 8 s", the format before 1a0fac4)."""
    number = re.escape(f"{t:g}")
    return f"() => /t = {number}(\\.0)? s/.test(window.__field('Waypoint').value || '')"


class UndoRedo(Action):
    """A waypoint time edit (untimed), then Undo and Redo in turn."""

    names = ("undo", "redo")

    def setup(self) -> None:
        self.p.tab("Path")
        box = self.p.input("Waypoint time (s)")
        self.old = float(box.input_value())
        self.new = self.old + 5.0
        self.p.type_into(box, f"{self.new:g}", _waypoint_label_has(self.new))

    def one(self, k: int) -> dict[str, float]:
        undo = self.p.timed(lambda: self.p.button("Undo").click(), _waypoint_label_has(self.old))
        redo = self.p.timed(lambda: self.p.button("Redo").click(), _waypoint_label_has(self.new))
        return {"undo": undo, "redo": redo}

    def teardown(self) -> None:
        self.p.timed(lambda: self.p.button("Undo").click(), _waypoint_label_has(self.old))


def find_fix(p: Page, budget: float) -> bool:
    """Run a Repair search on the program on stage (untimed); True when it listed a fix."""
    p.tab("Repair")
    box = p.input("Budget (s)")
    box.fill(f"{budget:g}")
    box.press("Enter")
    box.blur()
    p.page.wait_for_timeout(500)
    p.button("Find a fix").click()
    started = time.monotonic() + 15
    while p.button("Find a fix").is_enabled() and time.monotonic() < started:
        p.page.wait_for_timeout(100)  # the search has begun (the list of an earlier one may still show)
    deadline = time.monotonic() + budget + 300
    while time.monotonic() < deadline:
        p.page.wait_for_timeout(1000)
        if p.button("Find a fix").is_enabled():  # the search is over
            return (p.value("Fix") or "").startswith("1. ") and p.button("Apply fix").is_enabled()
    return False


# The fix's words under the program, drawn with every preview (viser's page keeps the parent frames of removed
# nodes, such as /repair-preview/0, so "any node under /repair-preview/" stays true once a path was previewed).
PREVIEW = "'/repair-preview/other' in window.__viserSceneTree.getState()"


class Preview(Action):
    names = ("preview",)

    def setup(self) -> None:
        self.ok = find_fix(self.p, self.budget)
        if not self.ok:
            print("    no fix found: preview not measured", file=sys.stderr)
        self.box = self.p.field("Preview fix").locator("input[type=checkbox]").first

    def one(self, k: int) -> dict[str, float]:
        on = self.p.timed(lambda: self.box.click(), f"() => {PREVIEW}")
        off = self.p.timed(lambda: self.box.click(), f"() => !({PREVIEW})")
        return {"preview": (on + off) / 2}


class Apply(Action):
    """Apply the first fix, then Undo (untimed); each later try searches again (the Undo made the fix stale)."""

    names = ("apply",)

    def setup(self) -> None:
        self.ok = find_fix(self.p, self.budget)

    def one(self, k: int) -> dict[str, float]:
        p = self.p
        if k > 0 and not find_fix(p, self.budget):  # the Undo made the found fix stale ("Not applied")
            return {}
        p.tab("Repair")
        before = p.page.evaluate("() => window.__notes('Applied')")
        ms = p.timed(lambda: p.button("Apply fix").click(), f"() => window.__notes('Applied') > {before}")
        p.page.wait_for_timeout(500)
        p.button("Undo").click()  # the searched program again (untimed)
        p.page.wait_for_timeout(1500)
        return {"apply": ms}


class Download(Action):
    names = ("download", "download (poll)")

    def setup(self) -> None:
        p = self.p
        p.choose("Speed", "max", "() => window.__field('Speed').value === 'max'")
        p.button("Play").click()
        deadline = time.monotonic() + 1200
        status = ""
        while time.monotonic() < deadline:
            p.page.wait_for_timeout(3000)
            status = p.page.evaluate(
                "() => { const e = [...document.querySelectorAll('p, div')].find((x) => "
                "x.childElementCount <= 3 && /computed to/.test(x.textContent)); return e ? e.textContent : ''; }"
            )
            if "finished" in status:
                break
        else:
            print(f"    the run did not finish: {status!r}", file=sys.stderr)
            self.ok = False
        p.tab("Files")

    def one(self, k: int) -> dict[str, float]:
        p = self.p
        p.page.evaluate("() => { window.__lat.download = null; }")
        with p.page.expect_download(timeout=TIMEOUT_MS * 2):
            ms = p.timed(
                lambda: p.button("Download summary.json").click(),
                "() => window.__lat.download !== null && window.__lat.download.name === 'summary.json'",
            )
        handed = p.page.evaluate("() => window.__lat.download.t - window.__lat.t0")
        return {"download": handed if ms < TIMEOUT_MS else ms, "download (poll)": ms}


KINDS: dict[str, type[Action]] = {
    "select": Select, "waypoint": Waypoint, "add": AddGroup, "undo": UndoRedo, "redo": UndoRedo,
    "preview": Preview, "apply": Apply, "download": Download,
}  # fmt: skip


def open_page(pw, url: str, browser_setup: str) -> Page:
    browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=BROWSERS[browser_setup])
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    context.set_default_timeout(120_000)
    context.add_init_script(PAGE_HOOKS)
    raw = context.new_page()
    raw.goto(url)
    raw.wait_for_selector("canvas", timeout=120_000)
    raw.get_by_role("button", name="Play").first.wait_for(timeout=120_000)
    raw.wait_for_timeout(3000)
    return Page(raw)


def measure(targets: list[tuple[Path, str]], program: Path, actions: list[str], tries: int, budget: float,
            outputs: list[Output], apply_tries: int | None = None) -> list[dict]:  # fmt: skip
    """Per target (a tree and a browser set-up), ms per action: every target served (a server each) and
    open at once, the tries taken in turn (target A's try k, target B's try k, ...), so a busy moment of
    the machine weighs on all alike."""
    from playwright.sync_api import sync_playwright

    rows = [n for a in actions for n in KINDS[a].names if n.startswith(a)]  # "download" has its poll's row too
    times: list[dict[str, list[float]]] = [{n: [] for n in rows} for _ in targets]
    groups = [g["name"] for g in json.loads(program.read_text())["groups"]]
    kinds = list(dict.fromkeys(KINDS[a] for a in actions))
    with contextlib.ExitStack() as stack:
        urls = []
        for (tree, _), output in zip(targets, outputs, strict=True):
            data = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="massgame-latency-")))
            urls.append(stack.enter_context(serving(tree, program, data, output)))
        pw = stack.enter_context(sync_playwright())
        pages = [open_page(pw, url, setup) for url, (_, setup) in zip(urls, targets, strict=True)]
        for kind in kinds:
            print(f"  {', '.join(kind.names)} ...", file=sys.stderr, flush=True)
            runs = [kind(p, groups, budget) for p in pages]
            for run in runs:
                run.setup()
            for k in range(apply_tries if kind is Apply and apply_tries is not None else tries):
                for run, out in zip(runs, times, strict=True):
                    if run.ok:
                        for name, ms in run.one(k).items():
                            if name in out:
                                out[name].append(ms)
            for run in runs:
                run.teardown()
            for (tree, setup), out in zip(targets, times, strict=True):
                got = {n: f"{statistics.median(out[n]):.0f} ms" for n in kind.names if out.get(n)}
                print(f"    {tree} [{setup}]: median {got}", file=sys.stderr, flush=True)
    return times


def p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(0.95 * (len(ordered) - 1))))]


def table(label: str, times: dict[str, list[float]]) -> str:
    lines = [f"{label}", f"  {'action':<30} {'tries':>5} {'median ms':>10} {'p95 ms':>8}"]
    for action, values in times.items():
        if values:
            lines.append(f"  {action:<30} {len(values):>5} {statistics.median(values):>10.0f} {p95(values):>8.0f}")
        else:
            lines.append(f"  {action:<30} {0:>5} {'-':>10} {'-':>8}")
    return "\n".join(lines)


def commit_of(tree: Path) -> str:
    out = subprocess.run(["git", "-C", str(tree), "log", "-1", "--format=%h %s"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()  # fmt: skip
    return (out.stdout.strip()[:60] or str(tree)) + (" + uncommitted changes" if dirty else "")


def crossing_program() -> dict:
    """Two 2 x 2 swarms (0.5 m) crossing at the centre at the same time (``crossing_document`` of
    tests/core/studies/test_repair.py): at 10 Hz the collision barrier is stepped past at about t = 24 s;
    a 5 s stagger of either gets them through. Its Find a fix ends in about 10 s (every lever tried)."""

    def group(name: str, start: list[float], goal: list[float]) -> dict:
        square = [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
        return {"name": name, "formation": square, "graph": "complete", "start": start,
                "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": goal}]}}  # fmt: skip

    groups = [group("red", [-4.0, 0.0], [4.0, 0.0]), group("blue", [0.0, -4.0], [0.0, 4.0])]
    return {"format": "massgame.scenario/1", "name": "two-swarm-crossing", "duration": 250.0, "groups": groups}


BUILT_IN = {"two-swarm-crossing": crossing_program}
"""Programs the bench writes itself (the same file for every tree served)."""


def program_file(name: str, folder: Path) -> Path:
    """The program to serve: a file, a built-in program (``BUILT_IN``, written into ``folder``) or a preset
    of this tree's scenarios/ (the same file for every tree measured)."""
    if name in BUILT_IN:
        path = folder / f"{name}.json"
        path.write_text(json.dumps(BUILT_IN[name]()))
        return path
    path = Path(name) if name.endswith(".json") else ROOT / "scenarios" / f"{name}.json"
    if not path.is_file():
        raise SystemExit(f"ui_latency: no program {name!r} ({path} does not exist)")
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    parser.add_argument("--preset", default="mass-game", help="the program: a preset name or a .json file")
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--actions", default=",".join(ACTIONS), help=f"comma-separated, of {', '.join(ACTIONS)}")
    parser.add_argument("--base", type=Path, help="another checkout, measured alongside as the baseline")
    parser.add_argument("--browsers", default=next(iter(BROWSERS)),
                        help=f"comma-separated Chromium set-ups, each tree measured in each, of {', '.join(BROWSERS)}"
                        f" (default: {next(iter(BROWSERS))})")  # fmt: skip
    parser.add_argument("--software-compositing", action="store_true",
                        help="short for --browsers software-compositing (Chromium's --disable-gpu)")  # fmt: skip
    parser.add_argument("--repair-program", default="two-swarm-crossing",
                        help="a failing program for preview and apply (mass-game holds): built in "
                        f"({', '.join(BUILT_IN)}), a preset name or a .json file")  # fmt: skip
    parser.add_argument("--repair-budget", type=float, default=120.0, help="s: the Repair search's budget")
    parser.add_argument("--apply-tries", type=int, default=5,
                        help="tries of apply (each may need a new search)")  # fmt: skip
    args = parser.parse_args(argv)
    actions = [a for a in args.actions.split(",") if a]
    unknown = [a for a in actions if a not in ACTIONS]
    if unknown:
        parser.error(f"unknown action {unknown[0]!r}: choose from {', '.join(ACTIONS)}")
    setups = ["software-compositing"] if args.software_compositing else [b for b in args.browsers.split(",") if b]
    unknown = [b for b in setups if b not in BROWSERS]
    if unknown or not setups:
        parser.error(f"unknown browser set-up {(unknown or [''])[0]!r}: choose from {', '.join(BROWSERS)}")
    trees = ([args.base.resolve()] if args.base else []) + [ROOT]
    targets = [(tree, setup) for setup in setups for tree in trees]
    for tree in trees:
        print(f"serving {tree} ({commit_of(tree)})", file=sys.stderr, flush=True)
    plain = [a for a in actions if a not in ("preview", "apply")]
    fixing = [a for a in actions if a in ("preview", "apply")]
    outputs = [Output() for _ in targets]
    results = [{} for _ in targets]
    with tempfile.TemporaryDirectory(prefix="massgame-latency-programs-") as folder:
        if plain:
            program = program_file(args.preset, Path(folder))
            results = measure(targets, program, plain, args.tries, args.repair_budget, outputs)
        if fixing:
            program = program_file(args.repair_program, Path(folder))
            more = measure(targets, program, fixing, args.tries, args.repair_budget, outputs, args.apply_tries)
            for times, extra in zip(results, more, strict=True):
                times.update({f"{a} ({args.repair_program})": v for a, v in extra.items()})
    for (tree, setup), times, output in zip(targets, results, outputs, strict=True):
        print(table(f"{commit_of(tree)} ({args.preset}, Chromium 1400x900, {setup})", times), flush=True)
        problems = output.problems()
        print(f"  server output: {len(output.lines)} lines, {len(problems)} traceback or ERROR lines"
              + "".join(f"\n    {line.rstrip()}" for line in problems[:5]), flush=True)  # fmt: skip
    print("browser set-ups: " + "; ".join(f"{b}: {' '.join(BROWSERS[b])}" for b in setups))
    print(machine_line())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
