"""Scenarios saved by name in the data folder: safe names, atomic writes, nothing outside the folder.

Names are case-insensitive and case-preserving, as on macOS and Windows: one saved scenario per name
ignoring case, listed with the spelling it was saved under, found by any spelling. Saving under a
name that differs only in case from a saved one is refused (``NameTaken``) rather than creating a
second file, so a data folder moved to a case-insensitive file system keeps every scenario.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path

from core.files import scenario_file
from core.files.atomic import atomic_write_text
from core.model.scenario import Scenario

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: the in-process lock still serialises writes
    fcntl = None  # type: ignore[assignment]

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # always fullmatch: `$` would allow a final "\n"
NAME_RULE = "1-64 characters: letters, digits, '_', '-', '.', starting with a letter or digit, no '..'"

FULL = frozenset({errno.ENOSPC, errno.EDQUOT})
NOT_WRITABLE = frozenset({errno.EROFS, errno.EACCES, errno.EPERM})

_WRITE_LOCK = threading.Lock()  # every store of the process (the REST API's and the designer's)


class BadName(ValueError):
    """A scenario name that does not match the safe pattern."""


class NameTaken(ValueError):
    """A name that differs only in case from a saved scenario's.

    Attributes:
        name: the name asked for.
        existing: the saved scenario's name, as it was saved.
    """

    def __init__(self, name: str, existing: str) -> None:
        self.name, self.existing = name, existing
        super().__init__(
            f"not saved: a saved scenario named {existing!r} exists, and names that differ only in case are the "
            f"same name here; save under {existing!r} to replace it, or choose another name"
        )


class StorageError(RuntimeError):
    """The data folder refused a write; the message is a sentence for a person.

    Attributes:
        reason: ``full`` (no space or quota), ``not writable`` (read-only or no permission) or ``error``.
        cause: the operating system's words (``No space left on device``).
    """

    def __init__(self, message: str, reason: str, cause: str = "") -> None:
        self.reason, self.cause = reason, cause
        super().__init__(message)


def write_failure(err: OSError, what: str, folder: Path, outcome: str = "nothing was changed") -> StorageError:
    """A StorageError: why ``what`` (e.g. "saving 'x'") failed in ``folder``, then ``outcome``."""
    cause = err.strerror or str(err)
    if err.errno in FULL:
        return StorageError(f"{what} failed: the data folder {folder} is full ({cause}); {outcome}", "full", cause)
    if err.errno in NOT_WRITABLE:
        return StorageError(
            f"{what} failed: the data folder {folder} is not writable ({cause}); {outcome}", "not writable", cause
        )
    return StorageError(f"{what} failed in the data folder {folder}: {cause}; {outcome}", "error", cause)


def check_name(name: str) -> str:
    if not NAME_PATTERN.fullmatch(name) or ".." in name:
        raise BadName(f"invalid scenario name {name!r}: {NAME_RULE}")
    return name


class ScenarioStore:
    """``<data>/scenarios/<name>.json``, written atomically (temporary file, then rename).

    Args:
        data_dir: the data folder (created if missing).
    """

    def __init__(self, data_dir: Path) -> None:
        self.root = Path(data_dir) / "scenarios"
        self.root.mkdir(parents=True, exist_ok=True)

    def saved_name(self, name: str) -> str | None:
        """The saved scenario's name that equals ``name`` ignoring case (the exact spelling first), if any."""
        check_name(name)
        names = self.names()
        if name in names:
            return name
        return next((n for n in names if n.lower() == name.lower()), None)

    def path(self, name: str) -> Path:
        """The file of the scenario saved under ``name`` in any case, else the file ``name`` would be saved in."""
        stem = self.saved_name(name) or name
        path = (self.root / f"{stem}.json").resolve()
        if path.parent != self.root.resolve():  # belt and braces: the pattern already forbids it
            raise BadName(f"invalid scenario name {name!r}")
        return path

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.root.glob("*.json") if NAME_PATTERN.fullmatch(p.stem) and ".." not in p.stem)

    def load(self, name: str) -> Scenario:
        return scenario_file.load_scenario(self.path(name))

    def text(self, name: str) -> str:
        return self.path(name).read_text(encoding="utf-8")

    def save(self, name: str, scenario: Scenario) -> None:
        """Save atomically. Raises BadName, NameTaken (another case is saved) or StorageError (nothing changed)."""
        check_name(name)
        text = scenario_file.dumps(scenario)
        with self._writing(f"saving {name!r}"):
            existing = self.saved_name(name)
            if existing is not None and existing != name:
                raise NameTaken(name, existing)
            atomic_write_text(self.path(name), text)

    def delete(self, name: str) -> bool:
        """Delete the scenario saved under ``name`` in any case; False if there is none. Raises StorageError."""
        check_name(name)
        with self._writing(f"deleting {name!r}"):
            path = self.path(name)
            if not path.exists():
                return False
            path.unlink()
            return True

    @contextlib.contextmanager
    def _writing(self, what: str) -> Iterator[None]:
        """Serialise check-then-write across threads and processes; OSError becomes StorageError."""
        with _WRITE_LOCK, contextlib.ExitStack() as stack:
            try:
                self.root.mkdir(parents=True, exist_ok=True)  # removed while the server runs: made again
                if fcntl is not None:  # another server on the same folder (a directory's fd is POSIX only)
                    fd = os.open(self.root, os.O_RDONLY)
                    stack.callback(os.close, fd)
                    fcntl.flock(fd, fcntl.LOCK_EX)
                yield
            except OSError as err:
                raise write_failure(err, what, self.root.parent) from None

