"""Issue 21, findings 6 and 7: the redirect that takes the token out of the address bar stays on this
server, and the token cookie is scoped to a path nobody else knows.

6. ``GET //evil.example/?token=T`` answered 303 with ``Location: //evil.example/``: a protocol-relative
   URL, so a link with the real token (from the printed URL) sent the browser off-site.
7. The token cookie (``Path=/``) reached every port of 127.0.0.1: a page of another local program on
   127.0.0.1:8299 that the user visited received it, and the token then worked as a Bearer token. Now
   the designer and the other pages are served under a random prefix per start, ``/s/<random>/``, and the
   cookie is scoped to it. What remains (strict xfail below): a program that knows the prefix (it is in
   the printed URL and the browser's history) and gets the user to open a URL under it on its own port.
"""

from __future__ import annotations

import dataclasses
import http.server
import re
import threading
from urllib.parse import urlsplit

import pytest

from app.main import build_app
from app.settings import Settings
from tests.app.browser import (
    CHROMIUM,
    CHROMIUM_ARGS,
    api_url,
    get_json,
    need_chromium,
    request_json,
    serving,
    token_of,
)
from tests.security.live import live_server
from tests.security.raw import raw_request

TOKEN = "s3cret-token-for-redirects"
OFF_SITE = [
    "//evil.example/", "//evil.example", "///evil.example/x", "/\\evil.example/", "/\\/evil.example/",
    "http://evil.example/", "//evil.example/%2F..", "/%2F/evil.example/", "//127.0.0.1@evil.example/",
]  # fmt: skip


def settings(tmp_path, **kwargs) -> Settings:
    """Settings with only the fields this version has (so that the tests run, and fail, on older code)."""
    known = {f.name for f in dataclasses.fields(Settings)}
    return Settings(data_dir=tmp_path, token=TOKEN, **{k: v for k, v in kwargs.items() if k in known})


def header(answer: bytes, name: str) -> str | None:
    head = answer.split(b"\r\n\r\n", 1)[0].decode("latin-1")
    for line in head.split("\r\n")[1:]:
        key, _, value = line.partition(":")
        if key.strip().lower() == name:
            return value.strip()
    return None


def stays_here(location: str) -> bool:
    """A relative path starting with exactly one '/' (browsers read '/\\' as '//')."""
    parts = urlsplit(location)
    return location.startswith("/") and location[1:2] not in ("/", "\\") and not parts.scheme and not parts.netloc


@pytest.mark.parametrize("prefix", ["", "/s/Zm9yLXRoZS10ZXN0"], ids=["at the root", "under a prefix"])
def test_a_token_in_the_query_never_redirects_off_site(tmp_path, prefix):
    with live_server(build_app(settings(tmp_path, prefix=prefix))) as base:
        port = urlsplit(base).port
        for target in [*OFF_SITE, *(prefix + t for t in OFF_SITE if prefix)]:
            status, answer = raw_request(port, "GET", f"{target}?token={TOKEN}&x=1", {"Host": f"127.0.0.1:{port}"})
            location = header(answer, "location")
            assert location is None or stays_here(location), (target, status, location)
        # the redirect still does its job: the token leaves the address bar, the other parameters stay
        status, answer = raw_request(port, "GET", f"{prefix}/?token={TOKEN}&x=1", {"Host": f"127.0.0.1:{port}"})
        assert status == 303 and header(answer, "location") == f"{prefix}/?x=1", answer[:300]


class CookieLogger(http.server.BaseHTTPRequestHandler):
    """A server of another local program on another port of 127.0.0.1: it notes the cookies it is sent."""

    seen: list[tuple[str, str]] = []  # (path, Cookie header)

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        type(self).seen.append((self.path, self.headers.get("Cookie", "")))
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.end_headers()
        self.wfile.write(b"<html><body>another program's page</body></html>")

    def log_message(self, *args) -> None:
        pass


@pytest.fixture(scope="module")
def browsed(tmp_path_factory):
    """A real `massgame serve` opened in Chromium at the URL it printed; then the same browser visits
    another local program's pages: at its root, and under the designer's prefix (which it would have to
    know). Yields (the printed URL, the browser's cookies, the pages it saw, what the other program saw)."""
    need_chromium()
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    other = http.server.ThreadingHTTPServer(("127.0.0.1", 0), CookieLogger)
    threading.Thread(target=other.serve_forever, daemon=True).start()
    CookieLogger.seen = []
    elsewhere = f"http://127.0.0.1:{other.server_address[1]}"
    seen: dict[str, str] = {}
    try:
        with serving("scenarios/experiment.json", data=tmp_path_factory.mktemp("data")) as (proc, url), \
                sync_playwright() as pw:  # fmt: skip
            prefix = urlsplit(url).path.removesuffix("/designer/")
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page()
                page.goto(url, timeout=30_000)  # the user opens the printed URL: the cookie is set
                page.wait_for_selector("canvas", timeout=60_000)
                page.get_by_text("New formation").first.wait_for(timeout=60_000)  # the websocket carried the cookie
                seen["designer"] = page.url
                cookies = page.context.cookies()
                page.goto(f"{elsewhere}/", timeout=30_000)  # later, another program's page
                page.goto(f"{elsewhere}{prefix}/designer/", timeout=30_000)  # one that knows the prefix
                page.goto(f"{urlsplit(url).scheme}://{urlsplit(url).netloc}{prefix}/", timeout=30_000)  # landing page
                try:  # its presets come from a REST call under the prefix, with the cookie
                    page.get_by_text("robots", exact=False).first.wait_for(timeout=30_000)
                    seen["landing"] = page.inner_text("#presets")
                except PlaywrightError as err:
                    seen["landing"] = f"not shown: {err}"
            finally:
                browser.close()
            yield url, cookies, seen, list(CookieLogger.seen)
    finally:
        other.shutdown()


def test_the_designer_is_served_under_a_random_prefix_and_the_cookie_is_scoped_to_it(browsed):
    url, cookies, seen, _ = browsed
    match = re.fullmatch(r"http://127\.0\.0\.1:(\d+)(/s/[A-Za-z0-9_-]{22})/designer/\?token=\S+", url)
    assert match, url
    port, prefix = match.groups()
    assert seen["designer"].startswith(url.split("?")[0]) and "token=" not in seen["designer"]  # left the address bar
    ours = [c for c in cookies if c["name"] == f"massgame_token_{port}"]
    assert len(ours) == 1 and ours[0]["path"] == f"{prefix}/" and ours[0]["httpOnly"], cookies
    assert ours[0]["sameSite"] == "Strict" and ours[0]["value"] == token_of(url)
    assert "robots" in seen["landing"], seen  # the landing page's REST call, under the prefix, had the cookie


def test_another_local_program_listening_on_127_0_0_1_is_not_sent_the_token_cookie(browsed):
    url, _, _, other_saw = browsed
    at_root = [cookie for path, cookie in other_saw if path == "/"]
    assert at_root, "the other program's page was not fetched"
    assert not any(token_of(url) in cookie for cookie in at_root), at_root


@pytest.mark.xfail(
    strict=True,
    reason="what remains: cookies are not scoped by port (RFC 6265), only by path; a local program that knows "
    "the per-start prefix (it is in the URL massgame serve printed and in the browser's history) and gets the "
    "user to open a URL under it on its own port of 127.0.0.1 is sent the token cookie. No small fix on plain "
    "HTTP (no __Host-/Secure without TLS; any local user may bind any 127.x address).",
)
def test_a_local_program_that_knows_the_prefix_is_not_sent_the_token_cookie(browsed):
    url, _, _, other_saw = browsed
    under_prefix = [cookie for path, cookie in other_saw if path != "/"]
    assert under_prefix, "the other program's page under the prefix was not fetched"
    assert not any(token_of(url) in cookie for cookie in under_prefix), under_prefix


def test_rest_stays_at_api_and_the_designer_is_only_under_the_prefix(tmp_path):
    with serving(data=tmp_path) as (_, url):
        prefix = urlsplit(url).path.removesuffix("/designer/")
        origin = f"http://{urlsplit(url).netloc}"
        assert get_json(api_url(url, "/health"))["designer"] is True  # /api/... with Bearer
        assert get_json(f"{origin}{prefix}/api/health")["designer"] is True
        status, answer = request_json("GET", f"{origin}/designer/")
        assert status == 404 and "printed" in answer["error"], (status, answer)
        with serving(data=tmp_path) as (_, second):
            assert urlsplit(second).path.removesuffix("/designer/") != prefix  # per start
