"""The player's history in bounded memory (issue 14): the newest frames in memory, older ones read
back from the run's temporary record on disk, everything freed when the run is dropped."""

from __future__ import annotations

import gc
import math
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet  # noqa: F401 (imported before the baseline: the library is not the history)

import core
import core.results.record
from app.designer.player import Player

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
GROWTH_BOUND_MB = 210.0
"""RSS growth allowed while 2,000 robots play 3,000 frames, from after pyarrow is imported: the
history's budget (64 MB), the run record's two block buffers (2 x 15 columns x 125 steps x 2,000
robots x 8 B = 60 MB) and the tables a block write makes (34 MB). Measured here: 154 MB; keeping
every frame (the list before: 3,001 x 96 kB = 288 MB of frames) grew by 278 MB."""


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def still_program(n: int, steps: int, ts: float) -> core.Scenario:
    """n robots in two grids far apart, holding their places: the controller is cheap, the frames are not."""
    per = n // 2
    cols = int(per**0.5) or 1
    groups = []
    for g in range(2):
        start = [-40.0 + 80.0 * g, 0.0]
        groups.append({
            "name": f"g{g}", "formation": [[0.8 * (k % cols), 0.8 * (k // cols)] for k in range(per)],
            "graph": "path", "start": start,
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": start}]},
        })  # fmt: skip
    doc = {"format": "massgame.scenario/1", "name": "history", "duration": steps * ts,
           "params": {"sense_radius": 1.5, "control_period": ts}, "groups": groups}  # fmt: skip
    return core.files.scenario_file.scenario_from_data(doc)


def test_2000_robots_for_3000_frames_stay_under_the_bound_and_restart_frees_them():
    player = Player()
    player.time_limit = None
    player.load(still_program(2000, 3000, 0.01))
    player.set_speed(math.inf)
    gc.collect()
    base = rss_mb()
    peak = [base]
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], rss_mb())
            time.sleep(0.02)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    player.play()
    assert player.wait(300)
    done.set()
    sampler.join()
    peak[0] = max(peak[0], rss_mb())
    assert len(player.frames) == 3001 and player.status == "finished", (len(player.frames), player.message)
    assert peak[0] - base < GROWTH_BOUND_MB, f"RSS {base:.0f} -> {peak[0]:.0f} MB"
    from app.designer import history as history_module  # (after the bound: the list before it fails there)

    frames = player.frames
    budget = history_module.HISTORY_BUDGET_MB * 1e6
    assert frames.memory_bytes <= budget, frames.memory_bytes  # once the run has ended
    assert frames.in_memory < 3001 / 2  # most frames are on disk only
    first, z0 = frames[0], core.model.scenario.initial_state(player.scenario)[0]
    np.testing.assert_array_equal(first.z, z0)  # read back from the record, to the bit
    assert frames.disk_reads >= 1
    folder = frames.record
    assert folder is not None and folder.is_dir()

    player.restart()  # a new run: the old one's frames and its temporary record go
    player.pause()
    assert frames.memory_bytes == 0 and len(frames) == 0 and frames.at(None) is None
    assert not folder.exists()
    player.close()
    gc.collect()
    after = rss_mb()
    assert after - base < GROWTH_BOUND_MB / 2, f"RSS after Restart {after:.0f} MB, before the run {base:.0f} MB"


def test_every_frame_reads_back_as_computed_from_memory_and_from_disk(monkeypatch):
    from app.designer import history as history_module

    scenario = core.load_scenario(PRESETS / "experiment.json")
    n = sum(g.size for g in scenario.groups)
    monkeypatch.setattr(core.results.record, "BLOCK_ROWS", n * 7)  # seven steps per block
    monkeypatch.setattr(history_module, "CHUNK_BYTES", 3 * n * 2 * 8 * 5)  # five frames per chunk
    reference: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
    core.simulate(scenario, duration=6.0, on_step=lambda i: reference.append((i.t, i.z.copy(), i.v.copy(),
                                                                              i.z_d.copy())))  # fmt: skip
    player = Player()
    player.history_budget_mb = 3 * n * 2 * 8 * 5 * 2 / 1e6  # two chunks
    document = core.files.scenario_file.to_document(scenario)
    player.load(core.files.scenario_file.scenario_from_data({**document, "duration": 6.0}))
    player.set_speed(math.inf)
    player.play()
    assert player.wait(60) and player.status == "finished"
    frames = player.frames
    assert len(frames) == len(reference) == 61
    assert frames.in_memory <= 2 * 5  # two chunks (the budget), once every block is on disk
    got = list(frames)  # in order: the old ones from the record's blocks
    assert frames.disk_reads >= 61 // 7 - 3
    for k, (frame, (t, z, v, z_d)) in enumerate(zip(got, reference, strict=True)):
        assert frame.k == k and frame.t == t
        np.testing.assert_array_equal(frame.z, z)
        np.testing.assert_array_equal(frame.v, v)
        np.testing.assert_array_equal(frame.z_d, z_d)
    t, mix, dist, track = player.series()
    assert len(t) == 61 and mix.shape == (61, 2)
    assert frames.at(3).k == 3 and frames.at(10_000).k == 60 and frames.at(None).k == 60


def test_a_run_dropped_while_it_computes_has_its_record_deleted_when_its_worker_ends(tmp_path):
    player = Player()
    player.load(core.load_scenario(PRESETS / "experiment.json"))
    player.set_speed(1.0)  # real time: the worker is still running when the run is dropped
    player.play()
    deadline = time.monotonic() + 10
    while len(player.frames) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    frames = player.frames
    folder = frames.record
    thread = player._token.thread
    assert folder is not None and folder.is_dir()
    player.invalidate()  # an edit
    assert frames.memory_bytes == 0  # the frames go at once
    thread.join(10)
    assert not thread.is_alive() and not folder.exists()  # the record once its worker has ended
    player.close()


def test_a_finished_run_still_being_exported_keeps_its_record_until_the_export_lets_go():
    player = Player()
    player.load(core.load_scenario(PRESETS / "experiment.json"))
    player.set_speed(math.inf)
    player.play()
    assert player.wait(60) and player.status == "finished"
    exporting = player.run  # a download in another person's callback
    folder = exporting.record_path
    player.invalidate()  # someone edits meanwhile
    assert player.run is None and player.frames.at(None) is None
    assert folder.is_dir()
    csv = core.files.run_writer.timeline_csv(exporting)  # the export finishes
    assert csv.count("\n") == exporting.n_inputs * exporting.swarm.n_robots + 1
    del exporting
    gc.collect()
    assert not folder.exists()
    player.close()
