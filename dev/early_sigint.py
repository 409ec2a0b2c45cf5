"""An early Ctrl-C against a fresh study pool (issue 24 item 7): how many tasks are lost per start method.

    python dev/early_sigint.py               # 10 tries of each of fork, forkserver, spawn
    python dev/early_sigint.py --tries 20 --methods spawn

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


def _tries(method: str, tries: int) -> None:
    from core.studies.pool import WorkerPool

    signal.signal(signal.SIGINT, lambda *_: None)
    ok, failed, first = 0, 0, ""
    for _ in range(tries):
        with WorkerPool(1, context=method) as pool:
            future = pool.submit(divmod, 7, 2)
            os.killpg(os.getpgid(0), signal.SIGINT)
            try:
                assert future.result(timeout=60) == (3, 1)
                ok += 1
            except Exception as err:  # counted and shown: the point of the script
                failed += 1
                first = first or f"{type(err).__name__}: {err}"
    print(f"{method:>10}: {ok}/{tries} results, {failed}/{tries} failed" + (f" (first: {first})" if first else ""),
          flush=True)  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tries", type=int, default=10)
    parser.add_argument("--methods", nargs="+", default=["fork", "forkserver", "spawn"])
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _tries(args.child, args.tries)
        return 0
    for method in args.methods:  # one new session each: the SIGINT reaches nothing but that child's processes
        cmd = [sys.executable, __file__, "--child", method, "--tries", str(args.tries)]
        done = subprocess.run(cmd, cwd=ROOT, check=True, start_new_session=True, stderr=subprocess.PIPE, text=True)
        print(f"{'':>10}  {done.stderr.count('Traceback')} tracebacks on stderr", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
