"""Mutation testing of the controller core with mutmut, one module group at a time.

mutmut 3 reads one ``[tool.mutmut]`` section, so one test selection for the whole run. Each module
group here gets its own: the tests that exercise that module, not the suite. For every group the
driver copies ``core/``, ``tests/`` and ``pyproject.toml`` into ``.mutation/<group>/`` with the
group's ``[tool.mutmut]`` section in place of the project's, runs ``mutmut run`` there (niced, at
most ``--workers`` children) and reads the counts back. mutmut then picks, for each mutated
function, the tests of that selection which called it (its stats run).

    python dev/mutation.py                 # every group, then the table
    python dev/mutation.py limits terms    # some groups
    python dev/mutation.py --table         # the table of the last runs, no new run
    python dev/mutation.py --survivors     # the surviving mutants of the last runs, with their diffs
    python dev/mutation.py --again limits  # new tests against the last survivors (and unchecked mutants)

Score = killed / (mutants - equivalent survivors), where dev/mutation-equivalents.md lists the
survivors judged equivalent (by their ``core.module.x_function__mutmut_N`` names).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / ".mutation"
MUTMUT = Path(sys.executable).parent / "mutmut"
EQUIVALENTS = ROOT / "dev" / "mutation-equivalents.md"

# group -> (modules to mutate, tests that exercise them). The fine-mode convergence study in
# test_stepper.py (7 s, many substep counts) is left out: the other stepper tests reach the same code.
GROUPS: dict[str, tuple[list[str], list[str]]] = {
    "limits": (["core/checks/limits.py"], ["tests/core/checks/test_limits.py", "tests/core/sim/test_stepper.py"]),
    "terms": (
        ["core/control/terms/*.py"],
        ["tests/core/control/test_terms.py", "tests/core/control/test_reference.py"],
    ),
    "controller": (
        ["core/control/controller.py"],
        ["tests/core/control/test_reference.py", "tests/core/control/test_terms.py", "tests/core/sim/test_stepper.py"],
    ),
    "run_checks": (
        ["core/checks/dynamic.py"],
        [
            "tests/core/checks/test_static.py",
            "tests/core/checks/test_planted_bugs.py",
            "tests/core/checks/test_tracking.py",
            "tests/core/checks/test_a4.py",
            "tests/core/checks/test_dynamic.py",
        ],
    ),
    "between_samples": (
        ["core/checks/between_samples.py"],
        [
            "tests/core/checks/test_between_samples.py",
            "tests/core/checks/test_planted_bugs.py",
            "tests/core/sim/test_stepper.py",
        ],
    ),
}
SLOW_TESTS = ["--deselect", "tests/core/sim/test_stepper.py::test_fine_mode_converges_as_substeps_grow"]


def _toml_list(items: list[str]) -> str:
    return json.dumps(items)  # a JSON list of strings is a TOML array


def mutmut_section(modules: list[str], tests: list[str]) -> str:
    return "\n".join(
        [
            "[tool.mutmut]",
            'source_paths = ["core"]',
            'also_copy = ["scenarios"]',
            f"only_mutate = {_toml_list(modules)}",
            f"pytest_add_cli_args_test_selection = {_toml_list(tests)}",
            f"pytest_add_cli_args = {_toml_list(['-p', 'no:cacheprovider', '-x', '-q', *SLOW_TESTS])}",
            "use_git_change_detection = false",
            "timeout_multiplier = 5.0",
            "",
        ]
    )


def prepare(group: str) -> Path:
    modules, tests = GROUPS[group]
    where = WORK / group
    if where.exists():
        shutil.rmtree(where)
    where.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", ".hypothesis", "*.pyc")
    shutil.copytree(ROOT / "core", where / "core", ignore=ignore)
    shutil.copytree(ROOT / "tests", where / "tests", ignore=ignore)
    shutil.copytree(ROOT / "scenarios", where / "scenarios", ignore=ignore)
    text = (ROOT / "pyproject.toml").read_text()
    text = re.sub(r"\n\[tool\.mutmut\]\n(?:(?!\n\[).)*", "\n", text, flags=re.S)  # the project's own section
    (where / "pyproject.toml").write_text(text.rstrip() + "\n\n" + mutmut_section(modules, tests))
    return where


def run(group: str, workers: int) -> float:
    where = prepare(group)
    started = time.monotonic()
    cmd = ["nice", "-n", "10", str(MUTMUT), "run", "--max-children", str(workers)]
    print(f"[{group}] {' '.join(cmd)} (in {where})", flush=True)
    with open(where / "mutmut.log", "w") as log:
        subprocess.run(cmd, cwd=where, stdout=log, stderr=subprocess.STDOUT, check=False)
    elapsed = time.monotonic() - started
    (where / "elapsed.txt").write_text(f"{elapsed:.0f}\n")
    subprocess.run([str(MUTMUT), "export-cicd-stats"], cwd=where, capture_output=True, check=False)
    return elapsed


def again(group: str, workers: int) -> float:
    """Copy the current tests into the group's last run and run only its survivors again."""
    where = WORK / group
    names = [name for name, status in survivors(group) if status in ("survived", "no tests", "not checked")]
    for dest in (where / "tests", where / "mutants" / "tests"):
        shutil.rmtree(dest)
        shutil.copytree(ROOT / "tests", dest, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
    modules, tests = GROUPS[group]  # the selection may have grown (a new test file) since the run
    for toml in (where / "pyproject.toml", where / "mutants" / "pyproject.toml"):
        if toml.exists():
            text = re.sub(r"\n\[tool\.mutmut\]\n(?:(?!\n\[).)*", "\n", toml.read_text(), flags=re.S)
            toml.write_text(text.rstrip() + "\n\n" + mutmut_section(modules, tests))
    stats = where / "mutants" / "mutmut-stats.json"
    if stats.exists():
        stats.unlink()  # the new tests must be mapped to the functions they call
    started = time.monotonic()
    cmd = ["nice", "-n", "10", str(MUTMUT), "run", "--max-children", str(workers), *names]
    with open(where / "mutmut-again.log", "w") as log:
        subprocess.run(cmd, cwd=where, stdout=log, stderr=subprocess.STDOUT, check=False)
    elapsed = time.monotonic() - started
    subprocess.run([str(MUTMUT), "export-cicd-stats"], cwd=where, capture_output=True, check=False)
    return elapsed


def equivalents() -> set[str]:
    if not EQUIVALENTS.exists():
        return set()
    return set(re.findall(r"core\.[\w.]+__mutmut_\d+", EQUIVALENTS.read_text()))


def survivors(group: str) -> list[tuple[str, str]]:
    out = subprocess.run([str(MUTMUT), "results"], cwd=WORK / group, capture_output=True, text=True, check=False)
    rows = []
    for line in out.stdout.splitlines():
        name, _, status = line.strip().partition(": ")
        if name and status:
            rows.append((name, status))
    return rows


def table(groups: list[str]) -> None:
    equiv = equivalents()
    header = f"{'module':<16}{'mutants':>8}{'killed':>8}{'survived':>9}{'timeout':>8}{'suspic.':>8}{'no test':>8}"
    header += f"{'equiv.':>7}{'score':>8}{'time':>7}"
    print(header)
    totals = dict.fromkeys(["total", "killed", "survived", "timeout", "suspicious", "no_tests", "equiv"], 0)
    for group in groups:
        stats_file = WORK / group / "mutants" / "mutmut-cicd-stats.json"
        if not stats_file.exists():
            print(f"{group:<16}(not run)")
            continue
        s = json.loads(stats_file.read_text())
        s["equiv"] = sum(1 for name, status in survivors(group) if status == "survived" and name in equiv)
        for key in totals:
            totals[key] += s[key]
        elapsed = (WORK / group / "elapsed.txt").read_text().strip()
        print(_row(group, s) + f"{elapsed + 's':>7}")
    print(_row("all", totals))


def _row(name: str, s: dict) -> str:
    # a timeout counts as killed (the mutant changed behaviour enough to hang the tests)
    behaviour = s["total"] - s["equiv"]
    caught = s["killed"] + s["timeout"]
    score = f"{100 * caught / behaviour:.1f}%" if behaviour else "-"
    return (
        f"{name:<16}{s['total']:>8}{s['killed']:>8}{s['survived']:>9}{s['timeout']:>8}{s['suspicious']:>8}"
        f"{s['no_tests']:>8}{s['equiv']:>7}{score:>8}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("groups", nargs="*", choices=[*GROUPS, []], help="module groups (default: all)")
    parser.add_argument("--workers", type=int, default=2, help="mutmut children (default 2)")
    parser.add_argument("--again", action="store_true", help="run the last survivors against the current tests")
    parser.add_argument("--table", action="store_true", help="print the table of the last runs only")
    parser.add_argument("--survivors", action="store_true", help="list the survivors of the last runs, with diffs")
    args = parser.parse_args()
    groups = args.groups or list(GROUPS)
    if args.survivors:
        equiv = equivalents()
        for group in groups:
            for name, status in survivors(group):
                mark = " (equivalent)" if name in equiv else ""
                print(f"## {group}: {name}: {status}{mark}")
                shown = subprocess.run([str(MUTMUT), "show", name], cwd=WORK / group, capture_output=True, text=True)
                print(shown.stdout)
        return
    if args.again:
        for group in groups:
            print(f"[{group}] survivors again: {again(group, args.workers):.0f} s", flush=True)
    elif not args.table:
        for group in groups:
            elapsed = run(group, args.workers)
            print(f"[{group}] {elapsed:.0f} s", flush=True)
    table(groups)


if __name__ == "__main__":
    main()
