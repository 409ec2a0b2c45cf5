"""Repair of a failing program: candidate changes a choreographer accepts, each verified by a full run.

A program fails when a run stops at a barrier, one of conditions (6), (7), (8) does not hold, or one of
the checks A3, A5, A6 (or another of ``REPAIRED_CHECKS``) is flagged. ``repair`` diagnoses the program
with the same ``simulate`` a user gets, then tries changes with these levers, cheapest first:

- ``pass-through``: when groups' robots are predicted to meet, interleaved lanes for every crossing
  (``core.studies.passthrough``): lane keys inserted, every original key and path kept; offered only when
  every crossing is planned; it costs ``PASS_THROUGH_COST`` per crossing, so it is tried first;
- ``stagger``: a group holds where it is (v^d = 0) at the start of the move that led into the failure
  and makes that move, and every later time of its program, ``s`` seconds later (the run gets ``s``
  seconds longer); the groups in the failing interactions first; with three or more groups involved
  also "one after another": every group with a move in progress at the failure, the k-th ``k s``
  later (the groups in the failure first, and in the file's order);
- ``staged``: a group's step move goes to a staging point part of the way, clear of the others'
  desired positions and moves, holds there, and goes on ``h`` seconds later (step waypoints, so v^d
  stays 0 while groups meet);
- ``rate``: a shorter control period Ts on ``RATE_GRID``, each verified (the outcome need not be
  monotone in Ts);
- ``params``: R_safe, R_sense and the gains on grids within bounds the user can set;
- and pairs of them, once the single changes have run, cheaper than the best fix found.

Every candidate is simulated in full (in each mode asked for) in a process pool or on a Dask cluster;
nothing is proposed that was not simulated. Candidates whose programs share a ``core.sim.batch.share_key``
are verified in batches, their ZOH runs stepped as one swarm (``batch``); the candidates tried and their
verdicts are the same for every batch size (``batching``). Costs are relative and add up: a stagger or staging hold
costs (seconds the program gets longer + a quarter of the total delay) / duration, a control period
Ts_old / Ts_new - 1 (twice the rate costs 1), a parameter |ln(new / old)|.

The package, by job: ``changes`` (the levers' changes and a candidate's cost), ``candidates`` (what the
failure involves, every candidate on its grid), ``verify`` (a candidate simulated and judged), ``search``
(``repair``: the candidates verified on a ``core.studies.runner`` runner within the budget), ``batching``
(the rule that takes the results in cost order, and the batches of candidates as runner tasks), ``report``
(what was found, as text and JSON), ``ranking`` (fixes ranked by their robustness).
"""

from __future__ import annotations

from core.studies.repair.candidates import (
    PARAM_ALIASES,
    PARAM_NAMES,
    RATE_GRID,
    STAGED_FRACTIONS,
    STAGED_HOLDS,
    STAGGER_GRID,
    default_param_grid,
    involved_groups,
    pair_candidates,
    parse_param,
    single_candidates,
)
from core.studies.repair.changes import (
    LEVER_WORDS,
    LEVERS,
    Candidate,
    Change,
    RepairError,
    apply_change,
    delay_path,
    group_moves,
    moves,
    shift_group,
    staged_path,
)
from core.studies.repair.ranking import RANKS, rank_by_robustness, robustness_key
from core.studies.repair.report import Report, Tried, best_scenario, format_report, rate_line, robustness_line
from core.studies.repair.search import end_conflicts, repair
from core.studies.repair.verify import REPAIRED_CHECKS, STEP_CHECK, Verdict, verification_modes, verify

__all__ = [
    "LEVER_WORDS", "LEVERS", "PARAM_ALIASES", "PARAM_NAMES", "RANKS", "RATE_GRID", "REPAIRED_CHECKS",
    "STAGED_FRACTIONS",
    "STAGED_HOLDS", "STAGGER_GRID", "STEP_CHECK", "Candidate", "Change", "RepairError", "Report", "Tried",
    "Verdict", "apply_change", "best_scenario", "default_param_grid", "delay_path", "end_conflicts",
    "format_report", "group_moves", "involved_groups", "moves", "pair_candidates", "parse_param",
    "rank_by_robustness", "rate_line", "repair", "robustness_key", "robustness_line", "shift_group",
    "single_candidates", "staged_path", "verification_modes", "verify",
]  # fmt: skip
