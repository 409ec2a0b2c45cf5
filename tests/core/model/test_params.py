"""One source for every setting: the dataclasses in core.model.params (and core.model.scenario.Integration) declare
defaults and ranges once; the scenario file's schema is built from them."""

from __future__ import annotations

import dataclasses
import math

import pytest

from core.errors import ScenarioError
from core.files import scenario_file
from core.model.params import POSITIVE, OrcaParams, Params, RobotLimits, Rule, check_settings, setting
from core.model.scenario import Integration
from tests.helpers import document

SECTIONS = {"params": Params, "orca": OrcaParams, "robot": RobotLimits, "integration": Integration}
CANDIDATES = [0, -1, 0.5, 3, 1000, 1001, math.nan, math.inf, None, True, "rk4", "zoh", "x"]


@pytest.mark.parametrize("section", SECTIONS)
def test_the_file_defaults_are_the_dataclass_defaults(section):
    loaded = scenario_file.scenario_from_data(document([]))
    assert getattr(loaded, section) == SECTIONS[section]()


@pytest.mark.parametrize("section", SECTIONS)
def test_the_file_and_the_dataclass_refuse_the_same_values(section):
    cls = SECTIONS[section]
    for field in dataclasses.fields(cls):
        for value in CANDIDATES:
            try:
                cls(**{field.name: value})
                in_python = None
            except (ValueError, TypeError) as err:
                in_python = str(err)
            doc = document([], **{section: {field.name: value}})
            try:
                scenario_file.scenario_from_data(doc)
                in_file = None
            except ScenarioError as err:
                in_file = err.problems
            assert (in_python is None) == (in_file is None), (section, field.name, value, in_python, in_file)
            if in_python is not None:
                assert in_python.startswith(f"{section}.{field.name}: ")
                assert in_file[0].place == f"{section}.{field.name}"


def test_a_new_setting_declared_once_reaches_the_file_schema():
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Lights:
        brightness: float = setting(0.8, "fraction of full power", Rule(gt=0, le=1))
        blink_period: float | None = setting(None, "s", Rule(gt=0, nullable=True))

        def __post_init__(self) -> None:
            check_settings(self, "lights")

    model = scenario_file.settings_model(Lights, "LightsModel", "test")
    assert model().model_dump() == dataclasses.asdict(Lights())
    schema = model.model_json_schema()["properties"]
    assert schema["brightness"]["maximum"] == 1 and schema["brightness"]["description"] == "fraction of full power"
    with pytest.raises(ValueError, match=r"lights.brightness: must be a finite number > 0 and <= 1, got 1.5"):
        Lights(brightness=1.5)
    with pytest.raises(Exception, match="less than or equal to 1"):
        model(brightness=1.5)
    assert Lights(blink_period=None).blink_period is None


def test_rule_messages_name_the_range():
    assert POSITIVE.problem(-2) == "must be a positive finite number, got -2"
    assert Rule(ge=1, le=1000, integer=True).problem(0.5) == "must be an integer from 1 to 1000, got 0.5"
    assert Rule(choices=("zoh", "rk4")).problem("euler") == "must be one of 'zoh', 'rk4', got 'euler'"
