"""How a flag names its robots (``core.checks.flag.Flag.listed``): the count and the time only where they
add something (issue 24, round 7: mass-game's graph flags read "graph · t = 170.0 s · 2 robots at
t = 170.0 s: red/2, red/..." for red and "graph · t = 170.0 s · blue/13, blue/14" for blue)."""

from __future__ import annotations

from core.checks.flag import Flag


def test_a_flag_of_one_moment_names_its_robots_without_repeating_its_time():
    red = Flag("graph", 170.0, 170.0, ("red/2", "red/3", "red/7"), "stretched", first_robots=("red/2", "red/3"))
    blue = Flag("graph", 170.0, 170.0, ("blue/13", "blue/14"), "stretched")
    assert red.listed(3, " +{}") == "red/2, red/3"  # the robots ringed, as blue's are named
    assert blue.listed(3, " +{}") == "blue/13, blue/14"
    assert "t = 170.0 s" not in Flag("graph", 170.0, 170.0, tuple(f"red/{i}" for i in range(5)), "").listed(3)


def test_a_flag_of_an_interval_says_which_moment_its_robots_are_of():
    a3 = Flag("A3", 0.1, 10.5, tuple(f"g/{i}" for i in range(33)), "", first_robots=tuple(f"g/{i}" for i in range(29)))
    assert a3.listed(3, " +{}") == "29 robots at t = 0.1 s: g/0, g/1, g/2 +26"
    two = Flag("A3", 0.1, 10.5, ("g/0", "g/1", "g/2"), "", first_robots=("g/0", "g/1"))
    assert two.listed(3, " +{}") == "2 robots at t = 0.1 s: g/0, g/1"  # fewer than it gathered: said so
