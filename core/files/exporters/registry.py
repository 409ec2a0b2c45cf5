"""Every exporter, in one explicit list.

The format modules declare their ``Exporter`` and import only ``base``; this module imports them and
lists them, so the registry is whole as soon as it is imported (no module registers itself on import,
so there is no import order to get right and no import circle).
"""

from __future__ import annotations

from core.files.exporters import formats, report, rosbag
from core.files.exporters.base import Exporter

EXPORTERS: dict[str, Exporter] = {
    e.name: e for e in (rosbag.ROSBAG, formats.SHOW, formats.ROBOT_CSV, formats.CSV, report.REPORT)
}
"""Every exporter by its name, in the order ``--help`` lists them."""
EXPORT_FORMATS: tuple[str, ...] = tuple(name for name in EXPORTERS if name != report.REPORT.name)
"""What ``massgame export --format`` takes: every exporter but the report, which has its own command."""


def get_exporter(name: str) -> Exporter:
    """The exporter of that name.

    Raises:
        KeyError: no exporter has that name (the message lists those that do).
    """
    if name not in EXPORTERS:
        raise KeyError(f"unknown format {name!r}; expected one of {', '.join(sorted(EXPORTERS))}")
    return EXPORTERS[name]
