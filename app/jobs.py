"""Background runs for the REST API: start one, watch its progress, cancel it.

Each job holds one of the bounded run slots while it computes; cancelling sets an event the
stepper's per-step callback reads, so the worker thread ends at the next control step.
"""

from __future__ import annotations

import dataclasses
import threading
import uuid
from typing import Any

import core
from app.runs import RunStore


@dataclasses.dataclass
class Job:
    id: str
    thread: threading.Thread
    cancel: threading.Event
    status: str = "running"  # running, finished, stopped (barrier), cancelled, refused
    step: int = 0
    steps: int = 0
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {
            "run_id": self.id,
            "status": self.status,
            "step": self.step,
            "steps": self.steps,
            "message": self.message,
        }


class Jobs:
    """Jobs by id; finished runs go to the RunStore under the same id."""

    def __init__(self, runs: RunStore, slots: threading.BoundedSemaphore) -> None:
        self.runs = runs
        self.slots = slots
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def start(self, scenario) -> Job | None:
        """Start a run in the background; None when every slot is busy."""
        if not self.slots.acquire(blocking=False):
            return None
        job_id = uuid.uuid4().hex[:12]
        job = Job(job_id, threading.Thread(), threading.Event(), steps=scenario.n_steps)
        job.thread = threading.Thread(
            target=self._work, args=(job, scenario), name=f"massgame-job-{job_id}", daemon=True
        )
        with self._lock:
            self._jobs[job_id] = job
        job.thread.start()
        return job

    def _work(self, job: Job, scenario) -> None:
        def on_step(info) -> bool:
            job.step = info.k
            return not job.cancel.is_set()

        try:
            run = core.simulate(scenario, on_step=on_step)
        except core.SimulationRefused as err:
            job.status, job.message = "refused", str(err)
            return
        finally:
            self.slots.release()
        self.runs.add(run, run_id=job.id)
        if run.stop is None:
            job.status, job.message = "finished", f"finished at t = {run.t[-1]:g} s"
        elif run.stop.reason == "cancelled":
            job.status, job.message = "cancelled", run.stop.message
        else:
            job.status, job.message = "stopped", run.stop.message

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)

    def cancel(self, job_id: str, timeout: float = 10.0) -> Job | None:
        job = self.get(job_id)
        if job is None:
            return None
        job.cancel.set()
        job.thread.join(timeout)
        return job
