"""Exporters of a run folder (timeline.csv + scenario.json + summary.json) to what robot teams use.

Each exporter has a name, a format version, and ``write(run_dir, out) -> Path``; ``EXPORTERS`` lists
them for the command line and the designer.
"""

from __future__ import annotations

from core.files.exporters.base import EXPORTERS, Exporter, get_exporter
from core.files.run_folder import RunFolder, read_run_folder

__all__ = ["EXPORTERS", "Exporter", "RunFolder", "get_exporter", "read_run_folder"]
