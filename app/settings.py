"""Settings of the server, in one place."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from core.files import scenario_file
from core.studies.work import WorkLimits

HOST = "127.0.0.1"
"""The address ``massgame serve`` listens on unless told ``--host``: this machine only."""
PORT = 8080
"""The port ``massgame serve`` listens on unless told ``--port``."""
RUN_TIME_LIMIT = 120.0
"""Wall-clock bound of one run started through REST or the designer (its live preview and each run of its
studies), s: a run that reaches it stops, the run so far kept."""


def default_data_dir() -> Path:
    """$MASSGAME_DATA, else $XDG_DATA_HOME/massgame, else ~/.local/share/massgame."""
    if os.environ.get("MASSGAME_DATA"):
        return Path(os.environ["MASSGAME_DATA"])
    base = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return base / "massgame"


@dataclasses.dataclass(frozen=True, kw_only=True)
class Settings:
    """Attributes:
    host: address both servers are reached on (FastAPI binds it; viser stays on loopback).
    port: the FastAPI port (0: any free port).
    data_dir: saved scenarios and the designer's autosave.
    max_body_bytes: largest scenario accepted over REST.
    api_max_robots, api_max_steps, api_max_robot_steps: bounds of one POST /api/simulate.
    api_max_work: bound of the work of one run (REST, or one run of a designer study), in
        robot-evaluations (``core.studies.work``): control steps x controller evaluations per step (1 for
        ZOH, 4 x sub-steps for RK4) x (robots + in-group graph edges + a fixed 250 per evaluation); more
        is refused (413 over REST, a notification naming the limit in the designer).
    api_max_step_work: bound of the work of one control step (the same count for one step): a
        cancel, a client gone and the wall-clock bound take effect at the next control step.
    study_max_work: bound of the work of one designer study (Robustness, Tune, and each verifying run
        of Repair counted once), all its runs together, in the same unit; refused before it starts.
    study_workers: worker processes of the designer's studies, one pool for the whole server (every
        tab's Robustness, Tune and Repair share it; ``app.studies``).
    run_time_limit: wall-clock bound of every run started through REST or the designer, s; a run
        that reaches it stops (the run so far is kept) and frees its slot. None: no bound.
    run_workers: ``"process"`` (runs in worker processes, so they do not hold the server's
        interpreter) or ``"thread"``; default from $MASSGAME_RUN_WORKERS, else ``"process"``.
    runs_kept_bytes: finished REST runs are kept in memory within this many bytes of arrays
        (oldest dropped first); a larger run is answered but not kept.
    max_concurrent_runs: POST /api/simulate runs at once; more are answered 429 at once.
    max_concurrent_downloads: timeline.csv downloads built at once; more are answered 429.
    parse_workers: request bodies read (and checked) at once, each in a worker process that is killed
        when its client goes (``app.parsing``); a body that waits over 5 s for one is answered 429.
    parse_time_limit: seconds a body may take to be read and checked, s; then 413. None: no bound.
    token: when set, every route, page and the designer's websocket require it (``massgame serve``
        sets a random one unless told --no-token).
    allowed_hosts: names accepted in the Host header besides the loopback ones and ``host``.
    prefix: the path prefix of the pages (``/s/<random>``: the designer, the landing page, the API docs
        and the REST routes again for them) and the ``Path`` of the token cookie (``app.auth``);
        ``massgame serve`` makes a random one per start. ``""``: the pages at the root.
    """

    host: str = HOST
    port: int = PORT
    data_dir: Path = dataclasses.field(default_factory=default_data_dir)
    max_body_bytes: int = scenario_file.MAX_FILE_BYTES
    api_max_robots: int = 2000
    api_max_steps: int = 20000
    api_max_robot_steps: int = 2_000_000
    api_max_work: int = 30_000_000
    api_max_step_work: int = 1_000_000
    study_max_work: int = 300_000_000
    study_workers: int = 2
    run_time_limit: float | None = RUN_TIME_LIMIT
    run_workers: str = dataclasses.field(default_factory=lambda: os.environ.get("MASSGAME_RUN_WORKERS", "process"))
    runs_kept_bytes: int = 512 * 1024 * 1024
    max_concurrent_runs: int = 2
    max_concurrent_downloads: int = 2
    parse_workers: int = 2
    parse_time_limit: float | None = 60.0
    token: str | None = None
    allowed_hosts: tuple[str, ...] = ()
    prefix: str = ""

    @property
    def work_limits(self) -> WorkLimits:
        """The work limits of a run and of a study (``core.studies.work``)."""
        return WorkLimits(self.api_max_work, self.api_max_step_work, self.study_max_work)
