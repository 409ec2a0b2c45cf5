"""Is a change invisible to users? Every preset's outputs, here and at another commit, compared bit for bit.

    python dev/compare_presets.py --base 1f266a3            # the commit before a refactor
    python dev/compare_presets.py --base HEAD~3 --only mass-game --keep /tmp/cmp

Runs the same ``massgame`` commands in this work tree and in a throwaway worktree of ``--base`` (each
with its own tree first on ``PYTHONPATH``, the same interpreter), then compares:

- every Parquet file of each run folder (the timeline and the record): schema and values, exactly;
- ``summary.json`` and every other JSON file, exactly, apart from keys that hold wall-clock times
  (their names start with ``wall``) and the output folders' own paths;
- the CSV files (``runs.csv`` of a robustness study), apart from columns starting with ``wall``.

The commands cover the three controllers and both integrators: every preset under ZOH, two under RK4
(``--fine``), two with the ORCA baseline, and perturbed robustness studies (placement, sensing noise,
actuation noise, delay, dropout). Exit 0 when everything matches, 1 with the differences listed.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
PRESETS = (
    "experiment", "fig2-crossing", "four-swarms-centre", "mass-game", "morph-breaks-a4", "simulation1",
    "simulation2", "stadium-showcase",
)  # fmt: skip
EXTRA = {
    "experiment-fine": ["simulate", "experiment", "--fine", "4", "--duration", "60"],
    "mass-game-fine": ["simulate", "mass-game", "--fine", "2", "--duration", "40"],
    "simulation1-orca": ["simulate", "simulation1", "--controller", "orca"],
    "mass-game-orca": ["simulate", "mass-game", "--controller", "orca", "--duration", "60"],
    "robust-experiment": ["robustness", "experiment", "--runs", "6", "--seed", "11", "--placement", "0.01",
                          "--sense-pos", "0.005", "--sense-vel", "0.002", "--actuation", "0.001", "--workers", "1"],
    "robust-mass-game": ["robustness", "mass-game", "--runs", "3", "--seed", "3", "--delay", "1", "--dropout", "0.05",
                         "--sense-pos", "0.002", "--duration", "60", "--workers", "1"],
    "robust-simulation1-zero": ["robustness", "simulation1", "--runs", "2", "--workers", "1"],
}  # fmt: skip


def commands(only: list[str] | None) -> dict[str, list[str]]:
    every = {p: ["simulate", p, "--no-csv"] for p in PRESETS} | EXTRA
    return {k: v for k, v in every.items() if not only or k in only}


def run_all(tree: Path, out: Path, todo: dict[str, list[str]]) -> dict[str, int]:
    """Run every command with ``tree`` first on the path; the output folder is each command's ``--out``.

    Returns each command's exit code (a barrier stop, 3, is an outcome to compare like any other)."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0")
    codes = {}
    for name, args in todo.items():
        target = out / name
        shutil.rmtree(target, ignore_errors=True)
        proc = subprocess.run(
            [sys.executable, "-c", "from app.cli import main; raise SystemExit(main())", *args, "--out", str(target)],
            cwd=tree, env=env, capture_output=True, text=True,
        )  # fmt: skip
        (out / f"{name}.log").write_text(proc.stdout + proc.stderr)
        print(f"  {tree.name}: {name}: exit {proc.returncode}", flush=True)
        codes[name] = proc.returncode
    return codes


def _strip(value: object, roots: tuple[str, ...]) -> object:
    if isinstance(value, dict):
        return {k: _strip(v, roots) for k, v in value.items() if not str(k).startswith("wall")}
    if isinstance(value, list):
        return [_strip(v, roots) for v in value]
    if isinstance(value, str):
        for r in roots:
            value = value.replace(r, "<out>")
    return value


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in row.items() if not k.startswith("wall")} for row in csv.DictReader(f)]


def _units(folder: Path) -> list[Path]:
    """The files to compare; a folder of Parquet blocks counts as one (where blocks are cut depends on the clock)."""
    units = set()
    for p in folder.rglob("*"):
        if p.is_file():
            block_dir = p.parent.suffix == ".parquet" or p.parent.name == "state-blocks"
            units.add((p.parent if block_dir else p).relative_to(folder))
    return sorted(units)


def _table(path: Path) -> pa.Table:
    if path.is_dir():
        blocks = sorted(path.glob("*.parquet"))
        tables = [pq.read_table(b) for b in blocks]
        return pa.concat_tables(tables) if tables else pa.table({})
    return pq.read_table(path)


def compare_folders(a: Path, b: Path) -> list[str]:
    """Differences between two output folders (a: this tree, b: the base)."""
    problems = []
    files_a, files_b = _units(a), _units(b)
    if files_a != files_b:
        problems.append(f"files differ: only here {sorted(set(files_a) - set(files_b))[:5]}, "
                        f"only in base {sorted(set(files_b) - set(files_a))[:5]}")  # fmt: skip
    for rel in sorted(set(files_a) & set(files_b)):
        fa, fb = a / rel, b / rel
        if rel.suffix == ".parquet" or rel.name == "state-blocks":
            ta, tb = _table(fa), _table(fb)
            if not ta.schema.equals(tb.schema, check_metadata=False):
                problems.append(f"{rel}: schema differs")
            elif not ta.equals(tb):
                cols = [c for c in ta.column_names if not ta.column(c).equals(tb.column(c))]
                problems.append(f"{rel}: values differ in columns {cols[:6]}")
            ma, mb = ta.schema.metadata or {}, tb.schema.metadata or {}
            ma = {k: v for k, v in ma.items() if not k.startswith(b"wall")}
            mb = {k: v for k, v in mb.items() if not k.startswith(b"wall")}
            if _strip({k.decode(): v.decode() for k, v in ma.items()}, (str(a), str(b))) != _strip(
                {k.decode(): v.decode() for k, v in mb.items()}, (str(a), str(b))
            ):
                problems.append(f"{rel}: metadata differs")
        elif rel.suffix == ".json":
            ja = _strip(json.loads(fa.read_text()), (str(a), str(b)))
            jb = _strip(json.loads(fb.read_text()), (str(a), str(b)))
            if ja != jb:
                both = isinstance(ja, dict) and isinstance(jb, dict)
                keys = [k for k in ja if ja.get(k) != jb.get(k)] if both else []
                problems.append(f"{rel}: differs (keys {keys[:8]})")
        elif rel.suffix == ".csv":
            if _csv_rows(fa) != _csv_rows(fb):
                problems.append(f"{rel}: rows differ")
        elif rel.suffix == ".png":
            continue  # figures: drawn from the compared numbers; matplotlib output is not bit-stable
        elif fa.read_bytes() != fb.read_bytes():
            problems.append(f"{rel}: bytes differ")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--base", required=True, help="the commit to compare against (e.g. the one before a refactor)")
    parser.add_argument("--only", nargs="*", help="only these commands (preset names or the extra names)")
    parser.add_argument("--keep", type=Path, help="keep the outputs in this folder (default: a temporary one)")
    args = parser.parse_args(argv)
    todo = commands(args.only)
    work = args.keep or Path(tempfile.mkdtemp(prefix="massgame-compare-"))
    base_tree = work / "base-tree"
    if not base_tree.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(base_tree), args.base], cwd=ROOT, check=True,
                       capture_output=True)  # fmt: skip
    try:
        (work / "here").mkdir(parents=True, exist_ok=True)
        (work / "base").mkdir(parents=True, exist_ok=True)
        print(f"running {len(todo)} commands here ({ROOT}) and at {args.base} ({base_tree})", flush=True)
        codes = run_all(ROOT, work / "here", todo)
        codes_base = run_all(base_tree, work / "base", todo)
        bad = 0
        for name in todo:
            if codes[name] != codes_base[name] or codes[name] > 3:
                print(f"FAIL {name}: exit {codes[name]} here, {codes_base[name]} at base (see {name}.log)")
                bad += 1
                continue
            problems = compare_folders(work / "here" / name, work / "base" / name)
            print(("same " if not problems else "DIFF ") + name)
            for p in problems:
                print("   ", p)
            bad += bool(problems)
        print(f"{len(todo) - bad} of {len(todo)} identical to {args.base}")
        return 1 if bad else 0
    finally:
        if args.keep is None:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, capture_output=True)
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
