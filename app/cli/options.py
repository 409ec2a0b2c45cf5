"""The command line's shared parts: the parser class every parser is made of, argument types (each option is
checked once, by its type) and the parent parsers of the options several commands take."""

from __future__ import annotations

import argparse
import difflib
import math
import stat
import sys
from collections.abc import Callable
from pathlib import Path

SCENARIO_HELP = "scenario file (massgame.scenario/1 or /2 JSON) or a preset's name (simulation1, experiment, ...)"


# -- the parser: no abbreviations, and an unknown option named before anything else -----------------------


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` for every parser and subparser of the command line.

    ``allow_abbrev`` is off (``--ou`` is not ``--out``: a script keeps working when an option is added), and
    Python 3.14's ``suggest_on_error`` is on where it exists. Argparse reports a missing required option
    before an unknown one (``--ouput x`` gives only "--out is required"); here any error first names the
    unknown options of the command, each with the closest known one (``--ouput (did you mean --out?)``).
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        if sys.version_info >= (3, 14):
            kwargs.setdefault("suggest_on_error", True)
        super().__init__(*args, **kwargs)
        self._words: list[str] = []

    def parse_known_args(self, args=None, namespace=None):
        # Kept for error(): argparse does not hand the words to it.
        self._words = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _command(self, words: list[str]) -> tuple[Parser, list[str]]:
        """The parser of the command the words name (itself when it has no commands) and the words after it."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                first = next((i for i, w in enumerate(words) if not w.startswith("-")), None)
                if first is not None and words[first] in action.choices:
                    return action.choices[words[first]]._command(words[first + 1 :])
        return self, words

    def _unknown_command(self, words: list[str]) -> str | None:
        """What to say of a command name this parser has not (the close ones named), None if it is not that."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                word = next((w for w in words if not w.startswith("-")), None)
                if word is not None and word not in action.choices:
                    close = difflib.get_close_matches(word, list(action.choices), n=2, cutoff=0.6)
                    hint = f"did you mean {' or '.join(close)}?" if close else f"commands: {', '.join(action.choices)}"
                    return f"unknown command {word!r}; {hint}"
        return None

    def unknown_options(self, words: list[str]) -> list[str]:
        """The words that look like options this parser does not take (``--out=x`` is ``--out``)."""
        unknown = []
        for word in words:
            if word == "--":
                break
            if not word.startswith("-") or word == "-" or self._negative_number_matcher.match(word):
                continue
            name = word.split("=", 1)[0] if word.startswith("--") else word
            if name not in self._option_string_actions and word[:2] not in self._option_string_actions:
                unknown.append(name)
        return unknown

    def error(self, message: str):
        parser, words = self._command(self._words)
        command = parser._unknown_command(words)
        if command is not None:
            argparse.ArgumentParser.error(parser, command)
        unknown = parser.unknown_options(words)
        if unknown:
            known = [o for o in parser._option_string_actions if o.startswith("--")]

            def named(option: str) -> str:  # compared without the dashes, which every name shares
                close = difflib.get_close_matches(option.lstrip("-"), [k[2:] for k in known], n=1, cutoff=0.6)
                return f"{option} (did you mean --{close[0]}?)" if close else option

            message = ("unrecognized option " if len(unknown) == 1 else "unrecognized options ") + ", ".join(
                named(o) for o in unknown
            )
            if parser is not self:  # the usage of the command whose option it is
                argparse.ArgumentParser.error(parser, message)
        argparse.ArgumentParser.error(self, message)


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


SUBSTEPS_RANGE = (1, 1000)
"""The RK4 sub-steps a scenario file allows, ``Integration.substeps``' rule (``core.model.scenario``; a test keeps
them equal): the command line's parser imports nothing of ``core`` (``app.cli``)."""
MAX_DELAY = 1000
"""``core.control.perception.MAX_DELAY`` (a test keeps them equal), for the same reason."""

SECONDS = number(above=0, unit="s")
"""A duration, s: finite and positive."""
COUNT = whole(minimum=1)
"""A count of at least 1 (runs, workers, fixes to keep)."""
SUBSTEPS = whole(minimum=SUBSTEPS_RANGE[0], maximum=SUBSTEPS_RANGE[1])
"""RK4 sub-steps per control period, within the range a scenario file allows (``Integration.substeps``)."""


# -- parent parsers: the options several commands share, declared once ----------------------------------


def scenario_parent() -> argparse.ArgumentParser:
    """The scenario argument."""
    p = Parser(add_help=False)
    p.add_argument("scenario", help=SCENARIO_HELP)
    return p


def duration_parent() -> argparse.ArgumentParser:
    """``--duration``: the run length."""
    p = Parser(add_help=False)
    # Finite and positive here; the steps it makes (duration / Ts) are checked against the file's limit
    # once the scenario (and so Ts) is known: ``common.with_duration``.
    p.add_argument("--duration", type=SECONDS, help="run length in s (default: the scenario's)")
    return p


def workers_parent() -> argparse.ArgumentParser:
    """``--workers`` and ``--dask``: where a study's runs go."""
    p = Parser(add_help=False)
    p.add_argument("--workers", type=COUNT, help="local processes (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS", help="send the runs to this Dask distributed scheduler instead")
    return p


def perturbation_parent() -> argparse.ArgumentParser:
    """The perturbations of a robustness study (``core.control.perception.Perturbation``) and its seed."""
    p = Parser(add_help=False)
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
