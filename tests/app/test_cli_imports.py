"""The command line's parser imports nothing of ``core`` (nor numpy, scipy, pydantic, matplotlib): ``massgame
--help`` and argparse's errors answer at once, each command importing what it needs when it runs (``app.cli``);
the constants the parser shows are kept equal to the ones they copy."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

HEAVY = ("numpy", "scipy", "pydantic", "matplotlib", "pyarrow", "tqdm", "core")


def imported_after(code: str) -> list[str]:
    """The top-level packages of HEAVY that a fresh interpreter has imported after running ``code``."""
    probe = code + "\nimport sys\nprint(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    loaded = set(done.stdout.split())
    return [name for name in HEAVY if name in loaded]


def test_the_parser_and_help_import_no_core_numpy_or_matplotlib():
    assert imported_after("import app.cli\napp.cli.build_parser()") == []
    code = "import contextlib, io\nfrom app.cli import main\nwith contextlib.redirect_stdout(io.StringIO()):\n"
    for words in (["--help"], ["robustness", "--help"], ["sweep", "--help"], ["repair", "--help"]):
        assert imported_after(code + f"    assert main({words!r}) == 0") == [], words


def test_a_bad_argument_is_answered_without_core():
    code = "import contextlib, io\nfrom app.cli import main\nwith contextlib.redirect_stderr(io.StringIO()):\n"
    assert imported_after(code + "    assert main(['robustness', 'x.json', '--runs', '0', '--out', 'o']) == 2") == []


def test_the_parsers_constants_are_the_cores():
    from app.cli import files, options, serve
    from app.settings import HOST, PORT
    from core.control.perception import MAX_DELAY
    from core.files.exporters import EXPORT_FORMATS
    from core.model.scenario import Integration

    rule = next(f for f in dataclasses.fields(Integration) if f.name == "substeps").metadata["rule"]
    assert options.SUBSTEPS_RANGE == (rule.ge, rule.le)
    assert options.MAX_DELAY == MAX_DELAY
    assert files.EXPORT_FORMATS == EXPORT_FORMATS
    assert (serve.HOST, serve.PORT) == (HOST, PORT)
