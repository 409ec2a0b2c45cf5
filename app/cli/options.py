"""The command line's shared parts: argument types (each option is checked once, by its type) and the
parent parsers of the options several commands take."""

from __future__ import annotations

import argparse
import dataclasses
import math
import stat
from collections.abc import Callable
from pathlib import Path

SCENARIO_HELP = "scenario file (massgame.scenario/1 or /2 JSON) or a preset's name (simulation1, experiment, ...)"


# -- argument types: a bad value is an argparse error (usage, one line, exit 2) ----------------------


def number(*, minimum: float | None = None, above: float | None = None, maximum: float | None = None,
           unit: str = "") -> Callable[[str], float]:  # fmt: skip
    """A finite float within bounds (``above``: strictly greater), as an argparse ``type``."""
    unit = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if above is not None and not value > above:
            raise argparse.ArgumentTypeError(f"must be more than {above:g}{unit}, got {text}")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum:g}{unit}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum:g}{unit}, got {text}")
        return value

    return parse


def whole(*, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    """An integer within bounds, as an argparse ``type``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum}, got {value}")
        return value

    return parse


def _kind(path: Path) -> str | None:
    """What is at ``path`` (None: nothing), from ``lstat`` alone: a FIFO is never opened."""
    try:
        mode = path.lstat().st_mode
    except FileNotFoundError:
        return None
    except OSError as err:
        raise argparse.ArgumentTypeError(f"{path}: {err.strerror or err}") from None
    if stat.S_ISLNK(mode):
        try:
            mode = path.stat().st_mode
        except OSError:
            return "a broken link"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISREG(mode):
        return "file"
    return "a FIFO, device or socket"


def regular_file(text: str) -> str:
    """An existing regular file to read (a FIFO or device is refused without opening it: it would block)."""
    kind = _kind(Path(text))
    if kind == "file":
        return text
    raise argparse.ArgumentTypeError(f"{text}: " + ("no such file" if kind is None else f"not a regular file ({kind})"))


def out_folder(text: str) -> Path:
    """A folder to write into: missing (it is made) or an existing folder; never a file, FIFO or device."""
    kind = _kind(Path(text))
    if kind in (None, "folder"):
        return Path(text)
    what = "a file" if kind == "file" else kind
    raise argparse.ArgumentTypeError(f"{text} is {what}, not a folder: choose a folder (missing ones are made)")


def out_file(text: str) -> Path:
    """A file to write: missing or an existing regular file (replaced); never a folder, FIFO or device."""
    kind = _kind(Path(text))
    if kind in (None, "file"):
        return Path(text)
    what = "a folder" if kind == "folder" else kind
    raise argparse.ArgumentTypeError(f"{text} is {what}, not a file")


def _substeps_rule():
    from core.model.scenario import Integration

    return next(f for f in dataclasses.fields(Integration) if f.name == "substeps").metadata["rule"]


SECONDS = number(above=0, unit="s")
"""A duration, s: finite and positive."""
COUNT = whole(minimum=1)
"""A count of at least 1 (runs, workers, fixes to keep)."""
SUBSTEPS = whole(minimum=int(_substeps_rule().ge), maximum=int(_substeps_rule().le))
"""RK4 sub-steps per control period, within the range a scenario file allows (``Integration.substeps``)."""


# -- parent parsers: the options several commands share, declared once ----------------------------------


def scenario_parent() -> argparse.ArgumentParser:
    """The scenario argument."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("scenario", help=SCENARIO_HELP)
    return p


def duration_parent() -> argparse.ArgumentParser:
    """``--duration``: the run length."""
    p = argparse.ArgumentParser(add_help=False)
    # Finite and positive here; the steps it makes (duration / Ts) are checked against the file's limit
    # once the scenario (and so Ts) is known: ``common.with_duration``.
    p.add_argument("--duration", type=SECONDS, help="run length in s (default: the scenario's)")
    return p


def workers_parent() -> argparse.ArgumentParser:
    """``--workers`` and ``--dask``: where a study's runs go."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--workers", type=COUNT, help="local processes (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS", help="send the runs to this Dask distributed scheduler instead")
    return p


def perturbation_parent() -> argparse.ArgumentParser:
    """The perturbations of a robustness study (``core.control.perception.Perturbation``) and its seed."""
    from core.control.perception import MAX_DELAY

    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("perturbations (core.control.perception)")
    g.add_argument("--seed", type=int, default=0, help="seed of the perturbed runs (default 0): the same seed gives "
                   "the same runs")  # fmt: skip
    amount = number(minimum=0)
    g.add_argument("--placement", type=amount, default=0.0, metavar="M", help="placement error, m (std per axis)")
    g.add_argument("--sense-pos", type=amount, default=0.0, metavar="M", help="noise on perceived positions, m")
    g.add_argument("--sense-vel", type=amount, default=0.0, metavar="MS", help="noise on perceived velocities, m/s")
    g.add_argument("--actuation", type=amount, default=0.0, metavar="A", help="noise on the applied input, m/s^2")
    g.add_argument("--delay", type=whole(minimum=0, maximum=MAX_DELAY), default=0, metavar="K",
                   help="perception and D^sc delay, control periods")  # fmt: skip
    g.add_argument("--dropout", type=number(minimum=0, maximum=1), default=0.0, metavar="P",
                   help="probability that a robot drops out")  # fmt: skip
    return p
