"""`massgame check` forecasts crossings: pictures that meet without lanes are warned, with the pair and the time."""

from __future__ import annotations

from core.files import scenario_file
from core.studies import passthrough
from tests.app.test_cli import massgame
from tests.core.studies import crossing_programs as programs


def test_check_warns_of_letters_that_meet_and_not_of_their_pass_through(tmp_path):
    drawn = programs.letters(90.0)
    path = tmp_path / "letters.json"
    path.write_text(scenario_file.dumps(drawn))
    result = massgame("check", str(path))
    assert result.returncode == 0, result.stderr  # a forecast is a warning, not a violation
    assert "WARNING   crossing: red's M meets green's A around t = " in result.stdout
    assert "(6) is expected to break" in result.stdout

    planned = tmp_path / "planned.json"
    planned.write_text(scenario_file.dumps(passthrough.plan(drawn).scenario))
    result = massgame("check", str(planned))
    assert result.returncode == 0 and "crossing" not in result.stdout, result.stdout
