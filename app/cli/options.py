"""The command line's shared parts: argument types (each option is checked once, by its type) and the
parent parsers of the options several commands take."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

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


SECONDS = number(above=0, unit="s")
"""A duration, s: finite and positive."""
COUNT = whole(minimum=1)
"""A count of at least 1 (runs, workers, sub-steps, fixes to keep)."""


# -- parent parsers: the options several commands share, declared once ----------------------------------


def scenario_parent() -> argparse.ArgumentParser:
    """The scenario argument."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("scenario", help=SCENARIO_HELP)
    return p


def duration_parent() -> argparse.ArgumentParser:
    """``--duration``: the run length."""
    p = argparse.ArgumentParser(add_help=False)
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
