"""The controller stands alone: importing it loads numpy and scipy, nothing of the file schema,
the stepper, the exporters or the app (issue 12, point 9)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import json, sys
import {module}
top = sorted({{m.split(".")[0] for m in sys.modules}})
print(json.dumps({{"modules": sorted(sys.modules), "top": top, "stdlib": sorted(sys.stdlib_module_names)}}))
"""

HEAVY = ("pydantic", "matplotlib", "pyarrow", "rosbags", "fastapi", "viser")
NOT_ON_THE_CONTROLLER_CHAIN = (
    "core.sim.stepper", "core.files.scenario_file", "core.files.run_writer", "core.checks.summary", "core.control.orca",
)  # fmt: skip


BASELINE = "numpy, scipy.sparse, scipy.sparse.csgraph, scipy.spatial"
"""What the controller may use: numpy and the scipy modules it needs (with whatever they load)."""


def _third_party(seen: dict[str, list[str]]) -> set[str]:
    return {m for m in seen["top"] if m not in set(seen["stdlib"]) and not m.startswith("_")}


def _imported(module: str) -> dict[str, list[str]]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(module=module)], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def test_controller_imports_numpy_and_scipy_only() -> None:
    seen = _imported("core.control.controller")
    modules = set(seen["modules"])
    heavy = sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert not heavy, f"import core.control.controller loads {heavy}"
    chain = sorted(m for m in NOT_ON_THE_CONTROLLER_CHAIN if m in modules)
    assert not chain, f"import core.control.controller loads {chain}"
    # Every package outside the standard library is core, or one that numpy and scipy load themselves.
    extra = _third_party(seen) - _third_party(_imported(BASELINE)) - {"core"}
    assert not extra, f"import core.control.controller loads {sorted(extra)} beyond numpy and scipy"
    assert "core.control.controller" in modules and "scipy.spatial" in modules


def test_terms_import_numpy_and_scipy_only() -> None:
    terms = ("collision_velocity", "collision_position", "formation", "tracking")
    seen = _imported(", ".join(f"core.control.terms.{t}" for t in terms))
    extra = _third_party(seen) - _third_party(_imported(BASELINE)) - {"core"}
    assert not extra, f"the cost terms load {sorted(extra)} beyond numpy and scipy"


def test_the_package_api_still_resolves_lazily() -> None:
    import core

    assert callable(core.simulate) and callable(core.load_scenario) and callable(core.summarize)
    assert issubclass(core.SimulationRefused, ValueError)
    assert core.sim.stepper.simulate is core.simulate
    assert set(core.__all__) <= set(dir(core))
    try:
        core.no_such_name  # noqa: B018
    except AttributeError as err:
        assert "no_such_name" in str(err)
    else:
        raise AssertionError("core.no_such_name should raise AttributeError")
