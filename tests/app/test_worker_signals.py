"""The server's worker processes are born ignoring Ctrl-C (``app.forkserver_signals``): a SIGINT that comes
while a worker starts costs no run and no body. ``python dev/early_sigint.py --pool run`` / ``--pool parse``
count the tasks an early Ctrl-C costs."""

from __future__ import annotations

import importlib
import signal
import subprocess
import sys
from pathlib import Path

from app import forkserver_signals, workers

ROOT = Path(__file__).resolve().parents[2]

# A server's process: Ctrl-C is Python's KeyboardInterrupt there (this test's own process may have been
# started with SIGINT ignored, by a shell's background job, which every child would inherit).
SERVER = """
import signal
from app import workers


def report(conn):
    handler = signal.getsignal(signal.SIGINT)
    conn.send({signal.SIG_IGN: "ignored", signal.SIG_DFL: "default"}.get(handler, getattr(handler, "__name__", "?")))


if __name__ == "__main__":
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    ctx = workers.context()
    parent, child = ctx.Pipe()
    process = ctx.Process(target=report, args=(child,), daemon=True)
    process.start()
    child.close()
    assert parent.poll(60), "the worker did not answer"
    print(parent.recv())
    process.join(10)
"""


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_a_forkserver_worker_ignores_sigint_before_any_set_up_of_its_own(tmp_path: Path) -> None:
    script = tmp_path / "server.py"
    script.write_text(SERVER)
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          preexec_fn=_sigint_default, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ignored"


def test_importing_the_module_outside_the_forkserver_leaves_ctrl_c_alone() -> None:
    before = signal.getsignal(signal.SIGINT)
    importlib.reload(forkserver_signals)
    assert signal.getsignal(signal.SIGINT) is before
    assert not forkserver_signals.in_forkserver_main()
    assert workers.PRELOAD[0] == "app.forkserver_signals"  # before the others: no window during their imports
