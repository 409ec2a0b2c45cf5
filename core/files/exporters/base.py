"""The exporter interface and registry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from core.files.run_folder import RunFolder


@dataclass(frozen=True)
class Exporter:
    """Attributes:
    name: the ``--format`` name.
    format: the format and its version, e.g. ``massgame.show/1``.
    suffix: what the output is called by default (a file name suffix, or "" for a folder).
    write: (run folder, output path, options) -> the path written.
    description: one line for --help.
    """

    name: str
    format: str
    suffix: str
    write: Callable[..., Path]
    description: str


EXPORTERS: dict[str, Exporter] = {}


def register(exporter: Exporter) -> Exporter:
    EXPORTERS[exporter.name] = exporter
    return exporter


def get_exporter(name: str) -> Exporter:
    from core.files.exporters import formats, report, rosbag  # noqa: F401  (they register themselves)

    if name not in EXPORTERS:
        raise KeyError(f"unknown format {name!r}; expected one of {', '.join(sorted(EXPORTERS))}")
    return EXPORTERS[name]


def default_output(run: RunFolder, exporter: Exporter) -> Path:
    return run.path / f"{exporter.name}{exporter.suffix}"
