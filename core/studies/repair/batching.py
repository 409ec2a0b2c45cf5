"""The search's candidates verified in batches, with the same outcome as one at a time.

The rule (the same for ``--batch 1`` and ``--batch N``, for any number of workers): the candidates of a
stage (the single changes, then the pairs) are tried as if one at a time in cost order. Candidate i is
skipped when ``keep`` fixes are already verified among the candidates before it and it costs as much
as the keep-th cheapest of them or more (``bound``; a rate candidate is never skipped). Runs may go
ahead of that order (several at once on the workers, and in batches of candidates that share a key,
``core.sim.batch.share_key``); their results are taken in order, and a result that the rule skips is
dropped (counted as skipped, as if never run). So the candidates tried, their order and their verdicts
are those of one worker running one candidate at a time, whatever the batch size; only the wall times
differ. At the budget's deadline or a Cancel, the candidates not verified are counted as not reached.

The order the runs are sent in (the rule does not depend on it): the candidates cheaper than every rate
candidate first, in cost order (``RATES_AFTER_CHEAPER``: the likely fixes, which need no rate result to be
taken, so the first fix comes back before the longest runs end); then the single rate candidates, the
longest (the most control steps) first, since the rule never skips one (each is run, whatever the other
results, so sending it early wastes nothing) and each is the longest task of its stage, alone at its own
Ts; then the others in cost order. A task takes the first candidate not yet sent and those after it that
share its key, at most ``batch`` and at most a ``SHARE`` of those left with that key for each worker
(``runner.window``), but not fewer than ``FEWEST`` while every worker can have as many (at the very end,
those left split evenly over the workers): the batches shrink as a stage nears its end, so the workers
finish together instead of one waiting for the other's large batch, and the first fixes (which the pairs
wait for) come back sooner.

A batch is one task on the study runner: ``verify.verify_batch`` steps the members' ZOH mode as one
swarm (``core.sim.batch.simulate_batch``) and runs the other modes (RK4 ``--fine``, the program's own
RK4) of the members that hold in ZOH alone, in the same task.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Hashable
from typing import Any

from core.files import scenario_file
from core.model.scenario import Integration, Scenario
from core.sim.batch import share_key
from core.studies.repair.changes import Candidate, is_rate, lever_of
from core.studies.repair.report import Tried
from core.studies.repair.verify import verify, verify_batch
from core.studies.runner import Runner
from core.studies.work import run_work

SHARE = 0.5
"""A task takes at most this share of one worker's part of the candidates left with its key (a half: each
worker gets at least two tasks of a stage, so the one that finishes first takes the next)."""
RATES_AFTER_CHEAPER = True
"""Send the candidates that cost less than the cheapest rate candidate (Ts 0.05 s from 0.1 s: 1) before the rate
candidates (False: the rate candidates first, as before issue 25's designer target). Those are the cheap fixes a
person waits for: a fix is taken only once every cheaper candidate is (the rule above), and no rate candidate is
cheaper, so their results are taken without waiting for the longest runs; the rate candidates then start while the
pairs are generated and run. It changes when runs are sent, never what is tried or found."""
ENDS_EARLY = True
"""A candidate's runs end at the first state that raises A3, A5, (6) or (7) (``verify.ENDING_CHECKS``: final once
raised, and a fix raises none), in both modes alike (False: every run to its end or its barrier, as before issue
25's search end). On four-swarms-centre Ts 0.01 s raises A5 at t = 30.2 s of 200: 3,000 of its 20,000 steps."""
FEWEST = 8
"""The fewest candidates a task takes while there are as many left with its key for every worker (a batch of 8
saves most of what batching saves: the fixed cost of a controller evaluation, ``core.studies.work.batch_step_work``)."""


class InOrder:
    """One stage of the search (its candidates in cost order) verified on ``runner``, ``batch`` at most in a
    task, the results taken in order under the rule above.

    Args:
        scenario: the program repaired.
        queue: the stage's candidates, cheapest first.
        runner: the study runner.
        modes: the verification modes (ZOH first).
        allowed: checks the original program raised (``verify``).
        deadline: ``time.time()`` of the budget's end.
        batch: candidates at most in one task (1: each alone, ``verify``).
        bound: the cost from which a candidate is skipped, from the fixes taken so far.
        take: called with each candidate verified, in order (the search adds it to what was tried).
        more: the next stage: called after results are taken, until it gives the next stage's candidates
            (cheapest first) and their batch size, which go after this stage's (None: not known yet; the
            pairs, once the cheapest fix of the singles is known). So the next stage's runs may start while
            this stage's last, longest runs go on (a rate candidate alone); they are taken after them.
    """

    def __init__(self, scenario: Scenario, queue: list[Candidate], runner: Runner, modes: list[dict[str, Any]],
                 allowed: list[str], deadline: float, batch: int, bound: Callable[[], float],
                 take: Callable[[Tried], None],
                 more: Callable[[InOrder], tuple[list[Candidate], int] | None] | None = None) -> None:  # fmt: skip
        self.scenario, self.queue, self.runner = scenario, list(queue), runner
        self.modes, self.allowed, self.deadline, self.batch = modes, allowed, deadline, max(1, batch)
        self.bound, self.take = bound, take
        self.costs = [c.cost(scenario) for c in queue]
        self.documents: dict[int, dict[str, Any]] = {}
        self.keys: dict[int, Hashable | None] = {}
        self.works: dict[int, int] = {}
        self.closing = False  # finishing: no follow-up is added
        self.results: dict[int, Any] = {}
        self.submitted: set[int] = set()
        self.order = list(range(len(queue)))  # the candidates (their index in ``queue``) in the order taken
        self.done = 0  # the candidates before this place of ``order`` are taken or skipped
        self.skipped = 0
        self.largest = 0  # the most candidates sent in one task
        self.untried: dict[str, int] = {}
        self.first = Integration(**modes[0])
        self.more = more
        self.sizes = [self.batch]  # the batch size of each stage
        self.singles = set(self.order)  # the first stage's candidates (and their follow-ups) before the pairs
        self.waiting: dict[Any, Callable[[Any], list[Candidate]]] = {}  # candidates still being made (``wait_for``)
        self.unmade = 0  # those never made (a Cancel before they came)

    def grow(self) -> None:
        """The next stage appended, once ``more`` gives it."""
        if self.more is None:
            return
        stage = self.more(self)
        if stage is None:
            return
        queue, batch = stage
        self.more = None
        self.order += range(len(self.queue), len(self.queue) + len(queue))
        self.queue = self.queue + list(queue)
        self.costs += [c.cost(self.scenario) for c in queue]
        self.batch = max(1, batch)
        self.sizes.append(self.batch)

    def wait_for(self, future: Any, made: Callable[[Any], list[Candidate]]) -> None:
        """Candidates of this stage still being made on the runner (the pass-through's plan): ``made(result)``
        gives them, cheapest first, when ``future`` is done. Until then nothing is taken (any may be the first in
        cost order), while the others' runs are sent; then each goes in its place in cost order (before the
        first candidate that costs as much or more: where ``single_candidates`` sorts it)."""
        self.waiting[future] = made

    def insert(self, made: list[Candidate]) -> None:
        """Candidates made late, each in its place in cost order among the stage's (nothing taken yet)."""
        assert self.done == 0, "late candidates come before any is taken"
        for candidate in made:
            cost = candidate.cost(self.scenario)
            at = next((p for p, i in enumerate(self.order) if i in self.singles and self.costs[i] >= cost),
                      len(self.order))  # fmt: skip
            self.order.insert(at, len(self.queue))
            self.singles.add(len(self.queue))
            self.queue = self.queue + [candidate]
            self.costs.append(cost)

    def follow(self, candidate: Candidate) -> bool:
        """A follow-up candidate, taken next: called as a result is taken (``take``), it goes right after that
        result in the order (so at the same place for every batch size); False once the stage is finishing."""
        if self.closing:
            return False
        self.order.insert(self.done + 1, len(self.queue))
        if self.more is not None:  # before the pairs: one of the first stage (``next_cost``)
            self.singles.add(len(self.queue))
        self.queue = self.queue + [candidate]
        self.costs.append(candidate.cost(self.scenario))
        return True

    def next_cost(self) -> float | None:
        """The cost of the next candidate of the first stage to take (a single, or a single's settle follow-up;
        None: all taken): the pairs wait for a follow-up, which may be a cheaper fix than those taken."""
        return next((self.costs[i] for i in self.order[self.done :] if i in self.singles), None)

    def skip(self, i: int) -> bool:
        return self.costs[i] >= self.bound() and not is_rate(self.queue[i])

    def document(self, i: int) -> dict[str, Any]:
        if i not in self.documents:
            changed = self.queue[i].apply(self.scenario)
            self.documents[i] = scenario_file.to_document(changed)
            if self.batch > 1:
                self.keys[i] = share_key(dataclasses.replace(changed, integration=self.first))
        return self.documents[i]

    def work(self, i: int) -> int:
        """Candidate i's expected work (``core.studies.work.run_work`` of its ZOH run)."""
        if i not in self.works:
            changed = self.queue[i].apply(self.scenario)
            self.works[i] = run_work(dataclasses.replace(changed, integration=self.first))
        return self.works[i]

    def next_task(self) -> list[int]:
        """The next candidates to verify in one task (the order above): the first candidate not yet sent (nor
        skipped) when it costs less than every rate candidate, else the longest rate candidate not yet sent,
        else the first candidate not yet sent; and after it those that share its key, at
        most ``batch`` and a ``SHARE`` of a worker's part of those left with the key, ``FEWEST`` at least
        while each worker can have as many."""
        left = [i for i in self.order[self.done :] if i not in self.submitted and not self.skip(i)]
        if not left:
            return []
        rates = [i for i in left if is_rate(self.queue[i])]
        cheaper = not is_rate(self.queue[left[0]]) and self.costs[left[0]] < self.cheapest_rate()
        head = max(rates, key=lambda i: (self.work(i), -i)) if rates and not cheaper else left[0]
        self.document(head)
        if self.batch <= 1 or self.keys.get(head) is None:
            return [head]
        mates = []
        for i in left:
            if i != head:
                self.document(i)
                if self.keys.get(i) == self.keys[head]:
                    mates.append(i)
        workers, n = max(self.runner.window, 1), len(mates) + 1
        size = min(self.batch, max(math.ceil(SHARE * n / workers), min(FEWEST, math.ceil(n / workers))))
        return [head] + mates[: size - 1]

    def cheapest_rate(self) -> float:
        """The cost of the cheapest rate candidate of the stage (inf: none); the candidates cheaper than it
        are sent before the rate candidates (``RATES_AFTER_CHEAPER``)."""
        if not RATES_AFTER_CHEAPER:
            return -math.inf
        return min((c for c, q in zip(self.costs, self.queue, strict=True) if is_rate(q)), default=math.inf)

    def submit(self, chosen: list[int]) -> Any:
        self.submitted.update(chosen)
        self.largest = max(self.largest, len(chosen))
        documents = [self.document(i) for i in chosen]
        if len(chosen) == 1:
            return self.runner.submit(verify, documents[0], self.modes, self.allowed, self.deadline, ENDS_EARLY)
        return self.runner.submit(verify_batch, documents, self.modes, self.allowed, self.deadline, ENDS_EARLY)

    def settle(self) -> None:
        """Take the results in order, up to the first candidate still running (or never sent); nothing while
        candidates are still being made (``wait_for``)."""
        while self.done < len(self.order) and not self.waiting:
            i = self.order[self.done]
            if self.skip(i):
                self.skipped += 1
            elif i in self.results:
                self.take(Tried(self.queue[i], self.costs[i], self.results[i]))
            else:
                return
            self.done += 1

    def finish(self) -> None:
        """At the deadline or a Cancel: every result there is, in order; the rest not reached."""
        self.closing = True
        self.unmade += len(self.waiting)
        self.waiting.clear()
        for i in self.order[self.done :]:
            if self.skip(i):
                self.skipped += 1
            elif i in self.results:
                self.take(Tried(self.queue[i], self.costs[i], self.results[i]))
            else:
                what = lever_of(self.queue[i])
                self.untried[what] = self.untried.get(what, 0) + 1
        self.done = len(self.order)

    def run(self, cancelled: Callable[[], bool] | None) -> bool:
        """Verify the stage; False when Cancel ended it (the runs in flight killed)."""
        pending: dict[Any, list[int]] = {}
        while True:
            stop = time.time() >= self.deadline or (cancelled is not None and cancelled())
            if not stop:
                self.grow()
            while not stop and len(pending) < self.runner.window:
                chosen = self.next_task()
                if not chosen:
                    break
                pending[self.submit(chosen)] = chosen
            if not pending and not self.waiting:
                break
            if cancelled is not None and cancelled():
                self.runner.cancel()  # the runs in flight end now, not at the deadline
                self.finish()
                return False
            for future in self.runner.wait_any(set(pending) | set(self.waiting), timeout=0.25):
                if future in self.waiting:
                    self.insert(self.waiting.pop(future)(future.result()))
                    continue
                chosen = pending.pop(future)
                verdicts = future.result()
                self.results.update(zip(chosen, [verdicts] if len(chosen) == 1 else verdicts, strict=True))
            self.settle()
        self.finish()
        return True


__all__ = ["InOrder"]
