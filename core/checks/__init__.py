"""Conditions (6)-(8) and assumptions A1-A6: static checks of a program, checks of a run, limits, the summary."""
