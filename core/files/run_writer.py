"""Writing a run folder: the record (``core.results.record``), ``timeline.csv`` from it, ``summary.json``,
``scenario.json``."""

from __future__ import annotations

import io
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from core.checks.summary import summarize
from core.files import scenario_file
from core.files.atomic import atomic_write_text
from core.results.record import TIMELINE_HEADER
from core.results.run import Run

TIMELINE_FORMAT = "massgame.timeline/1"
TIMELINE_ROWS_PER_CHUNK = 20_000


def _csv_options(run: Run) -> Any:
    import pyarrow.csv as pcsv

    plain = not any(c in name for name in run.swarm.group_names for c in ',"\r\n')
    return pcsv.WriteOptions(include_header=False, quoting_style="none" if plain else "needed")


def iter_timeline_tables(run: Run, rows_per_chunk: int = TIMELINE_ROWS_PER_CHUNK) -> Iterator[Any]:
    """The timeline as pyarrow tables of whole control steps, about ``rows_per_chunk`` rows each."""
    steps = max(1, rows_per_chunk // max(run.swarm.n_robots, 1))
    per = steps * run.swarm.n_robots
    for table in run.record.tables():
        for start in range(0, table.num_rows, per):
            yield table.slice(start, per)


def iter_timeline_csv(run: Run, rows_per_chunk: int = TIMELINE_ROWS_PER_CHUNK) -> Iterator[str]:
    """``timeline.csv`` in pieces of about ``rows_per_chunk`` rows (whole control steps; the header
    comes first, on its own), read from the run's record and written by pyarrow's CSV writer: every
    number reads back as the same float64 (shortest round-trip text, ``1`` for ``1.0``). Memory
    stays that of one block of the record: the source of streamed downloads.
    """
    import pyarrow.csv as pcsv

    options = _csv_options(run)
    yield TIMELINE_HEADER + "\n"
    for table in iter_timeline_tables(run, rows_per_chunk):
        buffer = io.BytesIO()
        pcsv.write_csv(table, buffer, write_options=options)
        yield buffer.getvalue().decode("utf-8")


class _Chunks(io.RawIOBase):
    """A write-only stream that keeps what was written until taken (for streaming a Parquet file)."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.pos = 0

    def writable(self) -> bool:
        return True

    def write(self, data: Any) -> int:
        data = bytes(data)
        self.parts.append(data)
        self.pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self.pos

    def take(self) -> bytes:
        out, self.parts = b"".join(self.parts), []
        return out


def iter_timeline_parquet(run: Run) -> Iterator[bytes]:
    """``timeline.parquet`` as one file (a row group per block of the record), in pieces as each block
    is written: the same columns and float64s as timeline.csv; memory: one block."""
    import pyarrow.parquet as pq

    sink = _Chunks()
    writer = None
    for table in run.record.tables():
        if writer is None:
            writer = pq.ParquetWriter(sink, table.schema, compression="none")
        writer.write_table(table)
        if chunk := sink.take():
            yield chunk
    if writer is None:
        from core.results.record import timeline_schema

        writer = pq.ParquetWriter(sink, timeline_schema(run.swarm.group_names), compression="none")
    writer.close()
    yield sink.take()


def timeline_lines(run: Run) -> Iterator[str]:
    """The lines of ``timeline.csv`` (header first), each ending in a newline."""
    for chunk in iter_timeline_csv(run):
        yield from chunk.splitlines(keepends=True)


def timeline_csv(run: Run) -> str:
    """``timeline.csv`` as text."""
    return "".join(iter_timeline_csv(run))


def write_timeline(run: Run, path: str | os.PathLike[str]) -> None:
    """Write ``timeline.csv`` (atomically) from the run's record, block by block: one row per robot
    per control step."""
    write_record_csv(run.record_path, run.swarm.n_robots, run.swarm.group_names, path)


def write_record_csv(
    record: str | os.PathLike[str], n_robots: int, group_names: Any, path: str | os.PathLike[str]
) -> None:
    """``timeline.csv`` of a record folder, streamed block by block with pyarrow's CSV writer (atomic)."""
    import pyarrow.csv as pcsv

    from core.results.record import Record

    tmp = Path(str(path) + ".tmp")
    plain = not any(c in name for name in group_names for c in ',"\r\n')
    options = pcsv.WriteOptions(include_header=False, quoting_style="none" if plain else "needed")
    with open(tmp, "wb") as f:
        f.write((TIMELINE_HEADER + "\n").encode())
        writer = None
        for table in Record(record, n_robots).tables():
            if writer is None:
                writer = pcsv.CSVWriter(f, table.schema, write_options=options)
            writer.write_table(table)
        if writer is not None:
            writer.close()
    os.replace(tmp, path)


CSV_BYTES_PER_ROBOT_STEP = 215
"""What a timeline.csv row takes (17 numbers as repr writes them), bytes: measured 193-220 on the presets
simulation1, fig2-crossing, experiment and four-swarms-centre (2026-12-17; the old 330 made the estimate 2x)."""
RECORD_BYTES_PER_ROBOT_STEP = 80
"""What a robot-step takes in the record (``timeline.parquet/`` as Parquet compresses it, 68-80 bytes, and
``record/``'s events of interacting pairs and states, 3-13 bytes), measured on the same presets."""
RECORD_FIXED_BYTES = 250_000
"""The part of a run folder that does not grow with the run (Parquet footers, scenario.json, summary.json,
the last state), bytes: a generous bound of the 0.17-0.38 MB measured."""
DISK_MARGIN = 1.1


def disk_estimate(scenario: Any, duration: float | None = None, *, csv: bool = True) -> int:
    """Bytes a run of the scenario will write into its run folder (record, and timeline.csv unless not),
    if it runs to its end: within 0.7-1.5x of what ``du`` finds after (tests/app/test_cli_small.py)."""
    duration = scenario.duration if duration is None else duration
    robot_steps = sum(g.size for g in scenario.groups) * (int(round(duration / scenario.params.control_period)) + 1)
    per = RECORD_BYTES_PER_ROBOT_STEP + (CSV_BYTES_PER_ROBOT_STEP if csv else 0)
    return int(DISK_MARGIN * robot_steps * per) + RECORD_FIXED_BYTES


class DiskSpaceError(OSError):
    """The disk has not the room a run would write."""


def check_disk(folder: str | os.PathLike[str], needed: int) -> None:
    """Refuse (DiskSpaceError) when the file system of ``folder`` has less than ``needed`` bytes free."""
    folder = Path(folder)
    probe = folder
    while not probe.exists():
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    if free < needed:
        raise DiskSpaceError(
            f"{folder}: the run would write about {needed / 1e6:.1f} MB but the disk has {free / 1e6:.1f} MB free; "
            f"free some space, shorten the run, choose another --out, or skip the CSV with --no-csv"
        )


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_run(run: Run, out_dir: str | os.PathLike[str], *, csv: bool = True) -> dict[str, Any]:
    """Write the run folder: the record (``timeline.parquet/`` and the rest; copied there unless the run
    was simulated with ``record=out_dir``), ``timeline.csv`` (unless ``csv`` is False),
    ``summary.json`` and ``scenario.json`` (graphs resolved) into out_dir.

    Returns:
        The summary that was written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if out.resolve() != run.record_path.resolve():
        copy_record(run.record_path, out)
    if csv:
        write_timeline(run, out / "timeline.csv")
    else:
        (out / "timeline.csv").unlink(missing_ok=True)
    summary = summarize(run)
    write_json(out / "summary.json", summary)
    atomic_write_text(out / "scenario.json", scenario_file.dumps(run.scenario, resolve_graphs=True))
    return summary


def copy_record(source: Path, out: Path) -> None:
    """Copy a record folder's files into out (each block file whole)."""
    from core.results.record import EVENTS_DIR, LAST_FILE, STATE_BLOCKS_DIR, STATES_FILE, TIMELINE_DIR

    for name in (TIMELINE_DIR, EVENTS_DIR, STATE_BLOCKS_DIR):
        if (out / name).exists():
            shutil.rmtree(out / name)
        if (source / name).is_dir():
            shutil.copytree(source / name, out / name)
    for name in (STATES_FILE, LAST_FILE):
        (out / name).unlink(missing_ok=True)
        if (source / name).is_file():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source / name, out / name)
