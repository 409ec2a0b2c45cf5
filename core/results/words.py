"""One way to write a moment of a run in words: ``at_time(7)`` is "t = 7.0 s", to 0.1 s, everywhere a
person reads a time (the designer's flags, status line and notices; the command line's text). JSON keeps
the numbers as numbers."""

from __future__ import annotations

import math


def seconds(t: float) -> str:
    """A time to 0.1 s: "7.0 s", "18.1 s" (never "-0.0 s")."""
    if not math.isfinite(t):
        return f"{t} s"
    return f"{round(float(t), 1) + 0.0:.1f} s"


def at_time(t: float) -> str:
    """ "t = 7.0 s": a moment of the run as the designer and the command line write it."""
    return "t = " + seconds(t)


def span(a: float, b: float) -> str:
    """ "t = 7.0..9.5 s", or "t = 7.0 s" when the two are the same to 0.1 s."""
    first, last = seconds(a)[:-2], seconds(b)[:-2]
    return f"t = {first} s" if first == last else f"t = {first}..{last} s"


def seconds_list(ts) -> str:
    """ "35.7, 36.1, 170.0 s": several times to 0.1 s, in one unit (empty for none)."""
    said = [seconds(t)[:-2] for t in ts]
    return ", ".join(said) + " s" if said else ""


def times(ts) -> str:
    """ "t = 35.7, 36.1, 170.0 s": several moments of a run, as ``at_time`` writes one (empty for none)."""
    said = seconds_list(ts)
    return "t = " + said if said else ""
