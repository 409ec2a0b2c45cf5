"""What an attack on a real `massgame serve` found after issue 11's fixes (one test per finding).

1. The static checks A4 and A6 listed every pair of robots within R_safe: one group of 20,000
   robots (a 0.3 MB body) with a large R_safe is 2e8 pairs, a MemoryError under 2 GiB (tens of GB
   without a limit) on /api/check, `massgame check` and the designer's upload.
2. A connection that sends half a request (or nothing) was held forever: any local program could
   hold thousands without the token, until the process had no file descriptors left (slowloris).
3. The Host allow list read '[::1]evil.example' and 'localhost:evil.example' as loopback names.
4. viser's internal port answered two X-Massgame-Proxy headers with a 500 and a traceback on the
   user's terminal (still refused, but not the 403 it promises).
5. 40 clients each sending a 20 MiB body held 3.6 GB (two parsed at a time, the rest waited with
   their bodies); now the bodies in progress stay within 8 x 20 MiB (429 beyond) and must arrive
   within 30 s (408).
6. viser buffered an upload of any declared size before the designer's 20 MiB check (250 MB held
   by one websocket): a larger declared size, or parts beyond it, are now dropped at once.
7. The token cookie was sent to every port of 127.0.0.1, so another local program listening there
   read it when the user's browser visited it: now scoped to a random path (issue 21, finding 7, in
   tests/security/test_redirect_and_cookie.py, with the strict xfail for what remains).
"""

from __future__ import annotations

import json
import re
import socket
import time
import uuid
from pathlib import Path
from urllib.parse import urlsplit

import msgspec
import pytest
import websockets.sync.client
import zstandard
from fastapi.testclient import TestClient

from app.main import build_app
from app.server import HEADER_TIMEOUT
from app.settings import Settings
from tests.app.browser import (
    auth_headers,
    get_json,
    listening_ports,
    serving,
    token_of,
)
from tests.security.bounded import load_three_ways
from tests.security.raw import raw_request

LARGE_R_SAFE = {"safe_radius": 1e4, "sense_radius": 2e4}


def grid(n: int, step: float = 0.5) -> list[list[float]]:
    side = int(n**0.5) + 1
    return [[step * (k % side), step * (k // side)] for k in range(n)]


def doc_of(groups: list[dict]) -> dict:
    return {"format": "massgame.scenario/1", "name": "pairs", "duration": 1.0, "params": LARGE_R_SAFE, "groups": groups}


def checked(out: dict) -> dict[str, dict]:
    """The flags of the core's static checks by check name, and REST and the CLI agree they ran."""
    assert out["core"]["loaded"], out["core"]
    assert out["rest"]["status"] == 200, out["rest"]
    assert out["cli"]["code"] in (0, 1) and "Traceback" not in out["cli"]["stderr"], out["cli"]
    return {f["check"]: f for f in out["core"]["flags"]}


def test_a4_counts_the_pairs_of_a_large_group_inside_r_safe_without_listing_them(tmp_path):
    # 20,000 robots 0.5 m apart (no overlap), all within R_safe of each other: 199,990,000 pairs.
    group = {"name": "g", "formation": grid(20_000), "graph": "delaunay", "start": [0, 0],
             "path": {"waypoints": [{"t": 0, "at": [0, 0]}]}}  # fmt: skip
    flags = checked(load_three_ways(tmp_path, doc_of([group]), timeout=120))
    assert "199990000 pair(s) of robots of the same group" in flags["A4"]["detail"], flags["A4"]
    assert len(flags["A4"]["robots"]) == 20_000 and flags["A4"]["value"] == pytest.approx(0.5)
    assert "A1" not in flags


def test_a6_counts_the_pairs_of_many_groups_ending_inside_r_safe_without_listing_them(tmp_path):
    # 2,000 groups of 10 robots in a line, 3 m x 0.5 m apart: 20,000 robots, 2e8 pairs across groups.
    starts = [[3.0 * (k % 45), 0.5 * (k // 45)] for k in range(2000)]
    groups = [
        {"name": f"g{k}", "formation": [[0.3 * i, 0.0] for i in range(10)], "graph": "path", "start": at,
         "path": {"waypoints": [{"t": 0, "at": at}]}}
        for k, at in enumerate(starts)
    ]  # fmt: skip
    flags = checked(load_three_ways(tmp_path, doc_of(groups), timeout=120))
    every, same = 20_000 * 19_999 // 2, 2000 * 45
    assert f"{every - same} pair(s) of robots of different groups" in flags["A6"]["detail"], flags["A6"]
    assert flags["A6"]["severity"] == "warning"
    assert f"{same} pair(s) of robots of the same group" in flags["A4"]["detail"]  # small groups: listed as before


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with serving("scenarios/experiment.json", data=tmp_path_factory.mktemp("data")) as (proc, url):
        yield proc, url


def designer_socket(url: str) -> str:
    """The designer's websocket address of the server that printed ``url`` (ws://h:p/s/<random>/designer)."""
    return f"ws://{urlsplit(url).netloc}{urlsplit(url).path.rstrip('/')}"


def closed_by_server(sock: socket.socket) -> bool:
    """True when the server closed it (an answer before the close, a 4xx, is fine)."""
    sock.setblocking(False)
    try:
        while sock.recv(4096):
            pass
        return True
    except BlockingIOError:
        return False
    except OSError:
        return True


def test_connections_that_never_finish_their_headers_are_closed(server):
    proc, url = server
    port = urlsplit(url).port
    socks = [socket.create_connection(("127.0.0.1", port), timeout=5) for _ in range(30)]
    try:
        for k, sock in enumerate(socks):  # half a request, or nothing at all
            if k % 3:
                sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        # A websocket through the proxy, and a request being answered, are not cut by the bound.
        with websockets.sync.client.connect(
            designer_socket(url), subprotocols=["viser-v1.1.1"], additional_headers=auth_headers(url),
            open_timeout=10, max_size=None,
        ) as ws:  # fmt: skip
            time.sleep(HEADER_TIMEOUT + 3)
            open_ones = [k for k, sock in enumerate(socks) if not closed_by_server(sock)]
            assert not open_ones, f"{len(open_ones)} of {len(socks)} half-sent connections still open"
            ws.ping().wait(5)  # still open
        assert get_json(url.split("/designer")[0] + "/api/health")["status"] == "ok"
    finally:
        for sock in socks:
            sock.close()


def test_the_internal_port_refuses_two_secret_headers_with_a_403_not_a_500(server):
    proc, url = server
    public = urlsplit(url).port
    internal = [port for _, port in listening_ports(proc.pid) if port != public]
    assert internal
    for port in internal:
        headers = {"Host": f"127.0.0.1:{port}", "X-Massgame-Proxy": "a"}
        status, answer = raw_request(port, "GET", "/", {**headers, "x-massgame-proxy": "b"})
        assert status == 403, answer[:300]


@pytest.mark.parametrize("host", ["[::1]evil.example", "[::1]evil.example:80", "localhost:evil.example",
                                  "127.0.0.1:80x", "[::1"])  # fmt: skip
def test_a_host_whose_name_is_followed_by_anything_but_a_port_is_refused(tmp_path, host):
    app = build_app(Settings(data_dir=tmp_path, token=None))
    with TestClient(app, base_url="http://127.0.0.1:8080") as client:
        response = client.get("/api/health", headers={"Host": host})
        assert response.status_code == 403, (host, response.text)
        assert "--allow-host" in json.loads(response.text)["error"]
        for good in ("[::1]:8080", "[::1]", "localhost:8080", "localhost.", "127.0.0.1:"):
            assert client.get("/api/health", headers={"Host": good}).status_code == 200, good


def test_the_bodies_in_progress_stay_within_their_budget(server):
    # 8 clients each send all but the last byte of a 20 MiB body and wait: 160 MiB held, the budget.
    # Before: no bound (40 such bodies held 3.6 GB while two parsed at a time).
    _, url = server
    port = urlsplit(url).port
    size = 20 * 1024 * 1024
    head = (
        f"POST /api/check HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nAuthorization: Bearer {token_of(url)}\r\n"
        f"Content-Type: application/json\r\nContent-Length: {size}\r\n\r\n"
    ).encode()
    holders = []
    try:
        for _ in range(8):
            sock = socket.create_connection(("127.0.0.1", port), timeout=30)
            sock.sendall(head + b" " * (size - 1))
            holders.append(sock)
        time.sleep(1.0)  # the server has read them
        body = Path("scenarios/experiment.json").read_bytes()
        status, answer = raw_request(port, "POST", "/api/check", {"Host": f"127.0.0.1:{port}",
                                     "Content-Type": "application/json", **auth_headers(url)}, body)  # fmt: skip
        assert status == 429, answer[:300]
        assert b"retry-after: 1" in answer.lower() and b"the request bodies in progress hold" in answer
    finally:
        for sock in holders:
            sock.close()
    time.sleep(0.5)
    status, answer = raw_request(port, "POST", "/api/check", {"Host": f"127.0.0.1:{port}",
                                 "Content-Type": "application/json", **auth_headers(url)}, body)  # fmt: skip
    assert status == 200, answer[:300]


def server_rss_mb(pid: int) -> float:
    return int(re.search(r"VmRSS:\s+(\d+)", Path(f"/proc/{pid}/status").read_text()).group(1)) / 1024


CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -10.0, 10.0), "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}  # fmt: skip


def upload_button_uuid(ws) -> str:
    """The uuid of the designer's "Upload scenario" button, read from viser's first messages
    (zstd-compressed msgpack after a 16-byte header)."""
    blob, deadline = b"", time.monotonic() + 60  # each person's panels are built once they connect
    while b"Upload scenario" not in blob and time.monotonic() < deadline:
        try:
            message = ws.recv(timeout=2)
        except TimeoutError:
            continue
        if isinstance(message, bytes) and len(message) > 16:
            blob += zstandard.ZstdDecompressor().decompressobj().decompress(message[16:])
    at = blob.find(b"Upload scenario")
    assert at >= 0, "no upload button in viser's messages"
    return re.findall(rb"\xa4uuid\xd9\x24([0-9a-f-]{36})", blob[max(0, at - 400) : at])[-1].decode()


def test_an_upload_declaring_more_than_the_limit_is_not_buffered(server):
    # The designer checks an upload's size only once viser has it all in memory; viser takes any size
    # the client declares. Before: 80 MB of parts sent here grew the server by 80 MB (250 MB with 60
    # parts of 4 MB), and a client could go on until the machine ran out.
    proc, url = server
    with websockets.sync.client.connect(
        designer_socket(url), subprotocols=["viser-v1.1.1"], additional_headers=auth_headers(url),
        open_timeout=10, max_size=None,
    ) as ws:  # fmt: skip
        ws.send(msgspec.msgpack.encode(CAMERA))  # as a browser does first: its panels are built then
        button = upload_button_uuid(ws)
        before = server_rss_mb(proc.pid)
        part, count = b"x" * (2 * 1024 * 1024), 180  # 360 MB sent: buffered, the server would grow by that
        for transfer, declared in ((uuid.uuid4().hex, 10**9), (uuid.uuid4().hex, 1024)):  # too large; parts too large
            start = {"type": "FileTransferStartUpload", "source_component_uuid": button, "transfer_uuid": transfer,
                     "filename": "big.json", "mime_type": "application/json", "part_count": count + 1,
                     "size_bytes": declared}  # fmt: skip
            ws.send(msgspec.msgpack.encode(start))
            for k in range(count // 2):
                piece = {"type": "FileTransferPart", "source_component_uuid": button, "transfer_uuid": transfer,
                         "part_index": k, "content": part}  # fmt: skip
                ws.send(msgspec.msgpack.encode(piece))
        ws.ping().wait(30)
        time.sleep(2)  # viser has handled every part
        grown = server_rss_mb(proc.pid) - before
        # transient decoding buffers the allocator keeps can add up to ~120 MB (measured on da75d45 and after,
        # 84-121 MB in 2 of 12 tries), never the 360 MB sent
        assert grown < 160, f"the server grew by {grown:.0f} MB while 360 MB of an upload over the limit came in"
