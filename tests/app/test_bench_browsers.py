"""bench/ui_latency.py's Chromium set-ups (issue 24 item 3), read from Chromium itself: the default draws WebGL
and composites the page in Chromium's GPU process (on SwiftShader here, as a user's browser does on its GPU),
and ``--software-compositing`` is the ``--disable-gpu`` launch, whose every 3D frame is read back on the page's
main thread."""

from __future__ import annotations

import re

import pytest

from bench import ui_latency
from tests.app.browser import CHROMIUM, need_chromium

# A WebGL canvas cleared to one colour and read back: WebGL works (the renderer's name, the pixel drawn).
WEBGL_PAGE = """data:text/html,<canvas id=c width=8 height=8></canvas><script>
const gl = document.getElementById('c').getContext('webgl2');
const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
window.renderer = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : null;
if (gl) { gl.clearColor(1, 0.5, 0, 1); gl.clear(gl.COLOR_BUFFER_BIT);
  const px = new Uint8Array(4); gl.readPixels(4, 4, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  window.pixel = Array.from(px); }
</script>"""


def chromium_facts(args: list[str]) -> dict[str, object]:
    """What a Chromium launched with ``args`` says of itself: chrome://gpu's "Graphics Feature Status"
    (feature -> status), and a WebGL canvas's renderer and drawn pixel."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=args)
        try:
            page = browser.new_page()
            page.goto("chrome://gpu")
            page.wait_for_function("() => { const v = document.querySelector('info-view'); return v && v.shadowRoot "
                                   "&& v.shadowRoot.textContent.includes('Graphics Feature Status'); }")  # fmt: skip
            text = page.evaluate("() => document.querySelector('info-view').shadowRoot.textContent")
            block = text.split("Graphics Feature Status", 1)[1].split("Version Information", 1)[0]
            status = {m[1].strip(): m[2].strip() for m in re.finditer(r"\*\s*([A-Za-z ]+?):\s*([^*]+)", block)}
            page.goto(WEBGL_PAGE)
            page.wait_for_function("() => 'renderer' in window")
            webgl = page.evaluate("() => [window.renderer, window.pixel || null]")
        finally:
            browser.close()
    return {"status": status, "renderer": webgl[0], "pixel": webgl[1]}


def test_the_default_set_up_composites_and_draws_webgl_in_the_gpu_process():
    need_chromium()
    default = next(iter(ui_latency.BROWSERS))
    assert ui_latency.CHROMIUM_ARGS == ui_latency.BROWSERS[default]
    facts = chromium_facts(ui_latency.BROWSERS[default])
    status = facts["status"]
    assert status.get("Compositing", "").startswith("Hardware accelerated"), status
    assert status.get("WebGL", "").startswith("Hardware accelerated"), status
    assert "SwiftShader" in (facts["renderer"] or ""), facts
    assert facts["pixel"] == [255, 128, 0, 255], facts


def test_software_compositing_is_the_disable_gpu_launch():
    need_chromium()
    args = ui_latency.BROWSERS["software-compositing"]
    assert "--disable-gpu" in args
    facts = chromium_facts(args)
    assert facts["status"].get("Compositing", "").startswith("Software only"), facts["status"]
    assert facts["pixel"] == [255, 128, 0, 255], facts  # WebGL still draws (SwiftShader in the renderer)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--browsers", "gpu"], "unknown browser set-up 'gpu': choose from gpu-process, software-compositing"),
        (["--browsers", ","], "unknown browser set-up ''"),
        (["--repair-program", "no-such-program"], "no program 'no-such-program'"),
    ],
)
def test_a_wrong_set_up_or_program_is_refused_by_name(argv, says, capsys):
    with pytest.raises(SystemExit) as stop:
        ui_latency.main([*argv, "--actions", "preview", "--tries", "1"])
    assert stop.value.code != 0
    assert says in capsys.readouterr().err + str(stop.value.code)
