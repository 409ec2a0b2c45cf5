"""What the designer's 3D frames cost the page's main thread, per Chromium set-up (issue 24 item 3).

    python bench/browser_frames.py                  # mass-game, 3 rounds, every set-up of bench/ui_latency.py
    python bench/browser_frames.py --rounds 5 --seconds 5

One real ``massgame serve`` on the preset, and one headless Chromium (1400 x 900) per set-up of
``bench/ui_latency.py``'s ``BROWSERS`` (the GPU process on SwiftShader, and ``--disable-gpu``'s software
compositing), all open at once. In each round, each page in turn has its camera wheeled in and out over
the stage (a wheel event every 100 ms, so the page draws frame after frame) for ``--seconds``, while the
page logs its main thread's long tasks (``PerformanceObserver``, ``longtask``) and how late a 10 ms
interval timer fires (what a field, a click or a poll waits for). Prints, per set-up: what chrome://gpu
says of compositing and WebGL, the long tasks (count, median, their share of the wheeling's time) and the
timer's lateness (median, p95, max). Benchmarks print figures; nothing here asserts.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import machine_line  # noqa: E402
from bench.ui_latency import BROWSERS, CHROMIUM, Output, p95, program_file, serving  # noqa: E402

PAGE_HOOKS = r"""
window.__long = [];
new PerformanceObserver((list) => { for (const e of list.getEntries()) window.__long.push(e.duration); })
  .observe({type: 'longtask'});
"""
START = """() => { window.__long.length = 0; window.__late = []; let last = performance.now();
  window.__timer = setInterval(() => {
    const now = performance.now(); window.__late.push(now - last - 10); last = now; }, 10); }"""
STOP = "() => { clearInterval(window.__timer); return [window.__long, window.__late]; }"


def gpu_status(browser) -> str:
    """chrome://gpu's lines on compositing and WebGL, as that browser says them."""
    page = browser.new_page()
    try:
        page.goto("chrome://gpu")
        page.wait_for_function("() => { const v = document.querySelector('info-view'); return v && v.shadowRoot "
                               "&& v.shadowRoot.textContent.includes('Graphics Feature Status'); }")  # fmt: skip
        text = page.evaluate("() => document.querySelector('info-view').shadowRoot.textContent")
    finally:
        page.close()
    found = dict(re.findall(r"\*\s*(Compositing|WebGL):\s*([^*]+)", text))
    return "; ".join(f"{k}: {v.strip()}" for k, v in found.items())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    parser.add_argument("--preset", default="mass-game", help="the program: a preset name or a .json file")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=5.0, help="s of wheeling per page and round")
    args = parser.parse_args(argv)
    from playwright.sync_api import sync_playwright

    long_tasks: dict[str, list[float]] = {b: [] for b in BROWSERS}
    late: dict[str, list[float]] = {b: [] for b in BROWSERS}
    spent: dict[str, float] = dict.fromkeys(BROWSERS, 0.0)
    status: dict[str, str] = {}
    output = Output()
    with (
        tempfile.TemporaryDirectory(prefix="massgame-frames-") as folder,
        serving(ROOT, program_file(args.preset, Path(folder)), Path(folder), output) as url,
        sync_playwright() as pw,
    ):
        pages = {}
        for setup, chromium_args in BROWSERS.items():
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=chromium_args)
            status[setup] = gpu_status(browser)
            context = browser.new_context(viewport={"width": 1400, "height": 900})
            context.set_default_timeout(120_000)
            context.add_init_script(PAGE_HOOKS)
            page = context.new_page()
            page.goto(url)
            page.wait_for_selector("canvas", timeout=120_000)
            page.get_by_role("button", name="Play").first.wait_for(timeout=120_000)
            page.wait_for_timeout(3000)
            pages[setup] = page
        for r in range(args.rounds):
            for setup, page in pages.items():
                page.mouse.move(680, 500)  # over the stage, between the panels
                page.evaluate(START)
                began = time.monotonic()
                for k in range(int(args.seconds * 10)):
                    page.mouse.wheel(0, 60 if (k // 10) % 2 == 0 else -60)
                    page.wait_for_timeout(100)
                got_long, got_late = page.evaluate(STOP)
                spent[setup] += time.monotonic() - began
                long_tasks[setup] += got_long
                late[setup] += got_late
                print(f"  round {r + 1} {setup}: {len(got_long)} long tasks, {sum(got_long):.0f} ms of them in "
                      f"{time.monotonic() - began:.1f} s", file=sys.stderr, flush=True)  # fmt: skip
    print(f"the page's main thread while its camera is wheeled ({args.preset}, Chromium 1400x900, "
          f"{args.rounds} rounds of {args.seconds:g} s per set-up, interleaved)")  # fmt: skip
    print(f"  {'set-up':<22} {'long tasks':>10} {'median ms':>10} {'share':>6} {'late median':>12} {'p95':>6}"
          f" {'max':>6}")  # fmt: skip
    for setup in BROWSERS:
        lt, lag = long_tasks[setup], late[setup] or [0.0]
        share = sum(lt) / 1000 / spent[setup] if spent[setup] else 0.0
        print(f"  {setup:<22} {len(lt):>10} {statistics.median(lt) if lt else 0:>10.0f} {share:>6.0%} "
              f"{statistics.median(lag):>12.0f} {p95(lag):>6.0f} {max(lag):>6.0f}")  # fmt: skip
    for setup in BROWSERS:
        print(f"  {setup}: {status[setup]}; {' '.join(BROWSERS[setup])}")
    print(machine_line())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
