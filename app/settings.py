"""Settings of the server, in one place."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from core import scenario_file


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
    runs_kept: finished REST runs kept in memory.
    max_concurrent_runs: POST /api/simulate runs at once; more are answered 429 at once.
    token: when set, every route, page and the designer's websocket require it (``massgame serve``
        sets a random one unless told --no-token).
    allowed_hosts: names accepted in the Host header besides the loopback ones and ``host``.
    """

    host: str = "127.0.0.1"
    port: int = 8080
    data_dir: Path = dataclasses.field(default_factory=default_data_dir)
    max_body_bytes: int = scenario_file.MAX_FILE_BYTES
    api_max_robots: int = 2000
    api_max_steps: int = 20000
    api_max_robot_steps: int = 2_000_000
    runs_kept: int = 16
    max_concurrent_runs: int = 2
    token: str | None = None
    allowed_hosts: tuple[str, ...] = ()
