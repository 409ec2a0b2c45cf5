"""Issue 11, finding 3 and part of 6: small inputs that ask for tens of GB, or never end.

Each case runs in a child process under an address-space limit of 2 GiB (``bounded.run_limited``):
on the code before the fix, each one died of MemoryError or bad_alloc under it, took tens of
seconds, or hung. Now each is refused with a message naming the limit and its number, the same
through the core, REST (a JSON 4xx) and the command line (exit 2, no traceback).
"""

from __future__ import annotations

import json
import os
import socket
import stat

import pytest

from core.errors import ScenarioError
from core.files import scenario_file
from tests.security.big_documents import one_group, text_bomb, text_doc
from tests.security.bounded import load_three_ways, run_limited

EDGE_LIMIT = "over the limit of 200000 graph edges per scenario"  # MAX_EDGES, as docs/security.md states it


def assert_refused_everywhere(out: dict, phrase: str) -> None:
    """Refused by the core, REST (JSON 422 or 413) and `massgame check` (exit 2), each naming the limit."""
    assert out["core"]["loaded"] is False and phrase in out["core"]["error"], out["core"]
    rest = out["rest"]
    assert rest["status"] in (413, 422) and rest["type"] == "application/json", rest
    assert phrase in json.dumps(json.loads(rest["text"])), rest
    cli = out["cli"]
    assert cli["code"] == 2 and phrase in cli["stderr"] and "Traceback" not in cli["stderr"], cli


def test_50000_robots_complete_is_refused_on_its_edge_count(tmp_path):
    # triu_indices asked for 9.3 GiB before any size check.
    out = load_three_ways(tmp_path, one_group([[float(i), 0.0] for i in range(50_000)], "complete"))
    assert_refused_everywhere(out, EDGE_LIMIT)
    assert "graph 'complete' on 50000 robots makes 1249975000 edges" in out["core"]["error"]


def test_5000_robots_complete_within_the_size_limit_is_refused_on_its_edge_count(tmp_path):
    # 67 KB: took 36 s and 1.7 GB on /api/check.
    out = load_three_ways(tmp_path, one_group([[float(i), 0.0] for i in range(5_000)], "complete"))
    assert_refused_everywhere(out, EDGE_LIMIT)


def test_explicit_edges_over_the_limit_are_refused_before_they_are_validated(tmp_path):
    m = 633  # the complete graph on 633 robots, written out: 200,028 edges, connected and valid otherwise
    edges = [[a, b] for a in range(m) for b in range(a + 1, m)]
    assert len(edges) > 200_000
    out = load_three_ways(tmp_path, one_group([[float(i), 0.0] for i in range(m)], edges))
    assert_refused_everywhere(out, EDGE_LIMIT)
    assert f"{len(edges)} explicit edges" in out["core"]["error"]


def test_50000_collinear_robots_delaunay_load_without_a_dense_svd(tmp_path):
    # A full SVD of the (50000, 2) points asked for 18.6 GiB. Delaunay is a path along the line.
    out = load_three_ways(tmp_path, one_group([[0.5 * i, 0.25 * i] for i in range(50_000)], "delaunay"))
    assert out["core"] == {"loaded": True, "flags": []}, out["core"]
    assert out["rest"]["status"] == 200 and json.loads(out["rest"]["text"])["ok"] is True
    assert out["cli"]["code"] == 0 and "all clear" in out["cli"]["stdout"]


def test_50000_robots_at_one_point_are_counted_not_listed(tmp_path):
    # query_pairs on 1.25e9 overlapping pairs reached 4.4 GB, then bad_alloc.
    out = load_three_ways(tmp_path, one_group([[0.0, 0.0]] * 50_000, "path"))
    overlap = "1249975000 pair(s) of robots overlap at t = 0: closest 0 m apart"
    a1 = [f for f in out["core"]["flags"] if f["check"] == "A1" and "overlap" in f["detail"]]
    assert len(a1) == 1 and overlap in a1[0]["detail"] and len(a1[0]["robots"]) == 50_000
    rest = json.loads(out["rest"]["text"])
    assert out["rest"]["status"] == 200 and rest["ok"] is False
    assert any(overlap in f["detail"] for f in rest["flags"])
    assert out["cli"]["code"] == 1 and overlap in out["cli"]["stdout"], out["cli"]


def test_check_dev_zero_exits_2_with_a_sentence():
    # read_bytes() on /dev/zero: MemoryError traceback.
    result = run_limited(["-m", "app.cli", "check", "/dev/zero"], timeout=30)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "not a regular file but a character device" in result.stderr and "Traceback" not in result.stderr


def test_check_fifo_exits_2_at_once(tmp_path):
    # Opening a FIFO for reading blocks until a writer comes: it hung.
    fifo = tmp_path / "scenario.json"
    os.mkfifo(fifo)
    result = run_limited(["-m", "app.cli", "check", str(fifo)], timeout=30)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "not a regular file but a FIFO" in result.stderr and "Traceback" not in result.stderr


def test_a_directory_or_a_socket_is_not_read(tmp_path):
    with pytest.raises(ScenarioError, match="not a regular file but a directory"):
        scenario_file.load_scenario(tmp_path)
    path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(path))
        assert stat.S_ISSOCK(path.stat().st_mode)
        with pytest.raises(ScenarioError, match="not a regular file but a socket"):
            scenario_file.load_scenario(path)


DESIGNER = r"""
import json, os, sys
from pathlib import Path
from app.designer.document import Document
from app.designer.session import Session
from core.errors import ScenarioError

folder = Path(sys.argv[1])
fifo = folder / "autosave.json"
os.mkfifo(fifo)
assert Session.restore(fifo) is None  # autosave restore: a FIFO is skipped, not waited on
session = Session(Document(), folder / "kept.json")
big = folder / "big.json"
for load in (lambda: session.load_file(big), lambda: session.load_text(big.read_bytes(), "big.json")):
    try:  # "Open saved" (a file in the data folder) and an upload
        load()
    except ScenarioError as err:
        print("REFUSED " + json.dumps(str(err)))
print("GROUPS", len(session.document.doc["groups"]))
"""


def test_designer_restore_open_saved_and_upload_use_the_bounded_loader(tmp_path):
    (tmp_path / "big.json").write_text(json.dumps(one_group([[float(i), 0.0] for i in range(50_000)], "complete")))
    result = run_limited(["-c", DESIGNER, str(tmp_path)], timeout=60)
    assert result.returncode == 0, result.stderr[-3000:]
    refused = [json.loads(line.removeprefix("REFUSED ")) for line in result.stdout.splitlines() if "REFUSED" in line]
    assert len(refused) == 2 and all(EDGE_LIMIT in r for r in refused), result.stdout
    assert "GROUPS 0" in result.stdout  # nothing changed


def test_serve_dev_zero_exits_2_before_anything_starts():
    result = run_limited(["-m", "app.cli", "serve", "/dev/zero", "--port", "0"], timeout=30)
    assert result.returncode == 2 and "not a regular file" in result.stderr and "Traceback" not in result.stderr


def test_a_number_of_5000_digits_is_a_placed_error_not_a_crash():
    # json.loads raises a plain ValueError past sys.get_int_max_str_digits() (4300): a 500 before.
    with pytest.raises(ScenarioError, match="malformed JSON: Exceeds the limit"):
        scenario_file.parse_scenario('{"duration": ' + "1" * 5000 + "}")


def test_delaunay_of_extreme_offsets_loads_instead_of_crashing_qhull():
    # Qhull raised QhullError (a 500, a traceback) on offsets of 1e300; the triangle is its own Delaunay.
    doc = one_group([[0.0, 0.0], [1e300, 0.0], [0.0, 1e300]], "delaunay")
    scenario = scenario_file.scenario_from_data(doc)
    assert scenario.groups[0].edges.tolist() == [[0, 1], [0, 2], [1, 2]]


def test_twenty_keys_of_200_character_text_are_refused_on_their_characters(tmp_path):
    # Issue 21 #1: 48.7 s in `massgame check` before (every text shape made, then accepted).
    out = load_three_ways(tmp_path, text_bomb(keys=20, chars=200), timeout=30)
    assert_refused_everywhere(out, "over the limit of 1000 text characters per scenario (MAX_ALL_TEXT_CHARS)")


def _second_key(kind: str, spacing: float) -> dict:
    second = {"kind": "grid", "spacing": spacing} if kind == "template" else {"text": "AB", "spacing": spacing}
    return text_doc(
        [
            {"time": 0.0, "morph": 0.0, "template": {"kind": "grid", "spacing": 1.0, "count": 4}},
            {"time": 10.0, "morph": 5.0, kind: second},
        ]
    )


@pytest.mark.parametrize("kind", ["text", "template"])
@pytest.mark.parametrize(("spacing", "says"), [(1e308, "less than or equal to 100"), (1e-320, "greater than or equal")])
def test_a_spacing_of_1e308_or_1e_320_is_placed_everywhere(tmp_path, kind, spacing, says):
    # Issue 21 #2: text 1e308 hung in _scale_for, 1e-320 was a 500 and exit 1 (ArithmeticError), template
    # 1e308 printed numpy RuntimeWarnings.
    out = load_three_ways(tmp_path, _second_key(kind, spacing), timeout=30)
    place = f"groups[0].shapes[1].{kind}.spacing"
    assert_refused_everywhere(out, place)
    assert says in out["core"]["error"]
    assert "RuntimeWarning" not in out["cli"]["stderr"], out["cli"]
