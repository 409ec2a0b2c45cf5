"""An early Ctrl-C against a fresh worker pool (issue 24 item 7): how many tasks are lost per start method.

    python dev/early_sigint.py               # 10 tries of each of fork, forkserver, spawn (study pool)
    python dev/early_sigint.py --tries 20 --methods spawn
    python dev/early_sigint.py --pool run    # the server's run pool (app.jobs.RunPool, its forkserver)
    python dev/early_sigint.py --pool parse  # the server's parse workers (app.parsing, its forkserver)

Each try opens a fresh ``WorkerPool(1)``, submits ``divmod(7, 2)`` and at once sends SIGINT to its own
process group (as Ctrl-C in a terminal does: the worker being started gets it too), then reads the
result. The script runs itself in a new session, so the signal reaches only its own processes; the
parent answers SIGINT with a handler that does nothing (a server would begin to stop). Printed per
method: how many tasks gave their result, how many failed (with the first failure), out of the tries,
and how many tracebacks the processes wrote on stderr (a worker killed by the SIGINT writes one).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _study(method: str) -> tuple:
    from core.studies.pool import WorkerPool

    with WorkerPool(1, context=method) as pool:
        future = pool.submit(divmod, 7, 2)
        os.killpg(os.getpgid(0), signal.SIGINT)
        return future.result(timeout=60)


def _run(_method: str) -> tuple:
    from app.jobs import RunPool

    pool = RunPool(1)
    try:
        future = pool._pool().submit(divmod, 7, 2)  # the pool's own workers (initializer included), a tiny task
        os.killpg(os.getpgid(0), signal.SIGINT)
        return future.result(timeout=60)
    finally:
        pool.shutdown(grace=5.0)


def _parse(_method: str) -> tuple:
    from app import workers
    from app.parsing import _Worker

    worker = _Worker(workers.context())
    try:
        os.killpg(os.getpgid(0), signal.SIGINT)
        worker.conn.send((divmod, (7, 2)))
        if not worker.conn.poll(60):
            raise TimeoutError("no answer in 60 s")
        status, answer = worker.conn.recv()
        return answer
    finally:
        worker.kill()
        worker.reap()


POOLS = {"study": _study, "run": _run, "parse": _parse}


def _tries(pool: str, method: str, tries: int) -> None:
    signal.signal(signal.SIGINT, lambda *_: None)
    ok, failed, first = 0, 0, ""
    for _ in range(tries):
        try:
            assert tuple(POOLS[pool](method)) == (3, 1)
            ok += 1
        except Exception as err:  # counted and shown: the point of the script
            failed += 1
            first = first or f"{type(err).__name__}: {err}"
    print(f"{method:>10}: {ok}/{tries} results, {failed}/{tries} failed" + (f" (first: {first})" if first else ""),
          flush=True)  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tries", type=int, default=10)
    methods_help = "start methods of the study pool (default: fork forkserver spawn); run and parse: forkserver"
    parser.add_argument("--methods", nargs="+", help=methods_help)
    parser.add_argument("--pool", choices=sorted(POOLS), default="study", help="which pool (default: study)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _tries(args.pool, args.child, args.tries)
        return 0
    methods = args.methods or (["fork", "forkserver", "spawn"] if args.pool == "study" else ["forkserver"])
    for method in methods:  # one new session each: the SIGINT reaches nothing but that child's processes
        cmd = [sys.executable, __file__, "--child", method, "--tries", str(args.tries), "--pool", args.pool]
        done = subprocess.run(cmd, cwd=ROOT, check=True, start_new_session=True, stderr=subprocess.PIPE, text=True)
        print(f"{'':>10}  {done.stderr.count('Traceback')} tracebacks on stderr", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
