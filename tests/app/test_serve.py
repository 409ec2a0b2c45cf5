"""`massgame serve` as a user starts it: one URL, loopback only, a taken port is an error, Ctrl-C stops."""

from __future__ import annotations

import signal
import socket
import subprocess

from tests.app.browser import api_url, get_json, listening_ports, massgame_command, open_page, serving


def test_serve_prints_one_url_listens_on_loopback_and_stops_on_ctrl_c(tmp_path):
    with serving("scenarios/experiment.json", data=tmp_path) as (proc, url):
        assert url.startswith("http://127.0.0.1:")
        assert get_json(api_url(url, "/health"))["designer"] is True
        page = open_page(url)
        assert b"<html" in page.lower() and len(page) > 100_000  # the viser client
        ports = listening_ports(proc.pid)
        assert ports and all(host == "127.0.0.1" for host, _ in ports), ports
        proc.send_signal(signal.SIGINT)
        assert proc.wait(15) == 0
        assert "stopped" in proc.stdout.read()


def test_a_taken_port_is_an_error_that_names_it(tmp_path):
    blocker = socket.socket()
    blocker.bind(("127.0.0.1", 0))
    blocker.listen(1)
    port = blocker.getsockname()[1]
    try:
        result = subprocess.run(
            [*massgame_command(), "serve", "--port", str(port), "--data", str(tmp_path)],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
    finally:
        blocker.close()
    assert result.returncode == 2
    assert f"port {port} on 127.0.0.1 is already in use" in result.stderr
    assert "Traceback" not in result.stderr


def test_an_invalid_scenario_is_refused_before_serving(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "massgame.scenario/1"}')
    result = subprocess.run(
        [*massgame_command(), "serve", str(bad), "--port", "0", "--data", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2 and "name: missing required key" in result.stderr


def test_unsaved_work_is_restored_after_a_restart(tmp_path):
    data = tmp_path / "data"
    with serving("scenarios/experiment.json", data=data) as (proc, url):
        pass  # the scenario is autosaved as the session starts
    autosave = data / "autosave.json"
    assert autosave.exists()
    text = autosave.read_text().replace('"name": "red"', '"name": "edited"')
    autosave.write_text(text)
    with serving(data=data) as (proc, url):
        state = get_json(api_url(url, "/designer/state"))
        assert state["scenario"]["groups"][0]["name"] == "edited"


def test_loopback_detection_and_share_url_disabled():
    from app.server import is_loopback, start_viser

    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost") and is_loopback("127.0.0.2")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.0.2.1")
    server = start_viser("s3cret-for-the-proxy")
    try:
        assert server.get_host() == "127.0.0.1"
        assert server.request_share_url() is None  # no tunnel through an outside service
    finally:
        server.stop()
