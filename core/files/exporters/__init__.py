"""Exporters of a run folder (timeline.csv + scenario.json + summary.json) to what robot teams use.

Each exporter has a name, a format version, and ``write(run_dir, out) -> Path``; ``EXPORTERS``
(``registry``) lists them for the command line and the designer.
"""

from __future__ import annotations

from core.files.exporters.base import Exporter, default_output
from core.files.exporters.registry import EXPORT_FORMATS, EXPORTERS, get_exporter
from core.files.run_folder import RunFolder, read_run_folder

__all__ = ["EXPORTERS", "EXPORT_FORMATS", "Exporter", "RunFolder", "default_output", "get_exporter", "read_run_folder"]
