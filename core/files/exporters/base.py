"""The exporter interface: what every format module declares (``core.files.exporters.registry`` lists them)."""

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


def default_output(run: RunFolder, exporter: Exporter) -> Path:
    return run.path / f"{exporter.name}{exporter.suffix}"
