"""Bad input to the Python API: ``run_loop`` and ``BuildClosedLoop`` name the bad argument
(TypeError for a wrong type, ValueError for a wrong value) before anything is built or run."""

import math

import pytest

from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.run_spec import resolve_run


@pytest.fixture(scope="module")
def loop():
    from drake_cable_arm.loop.closed_loop import MakeClosedLoop

    return MakeClosedLoop(resolve_run(load_scenario("paper-simulation"), "sm_sta"))


@pytest.mark.parametrize("duration", [-1.0, 0, 0.0, math.nan, math.inf, 1e308, "1", None])
def test_run_loop_refuses_a_bad_duration(loop, duration):
    from drake_cable_arm.loop.simulate import run_loop

    with pytest.raises(ValueError, match=r"^duration = "):
        run_loop(loop, duration, load_scenario("paper-simulation").simulator)


def test_run_loop_refuses_what_is_not_a_loop():
    from drake_cable_arm.loop.simulate import run_loop

    with pytest.raises(TypeError, match=r"^loop = .* must be a ClosedLoop"):
        run_loop("paper-simulation", 1.0, None)


def _reference():
    from drake_cable_arm.scenario.sources import reference_factory

    return reference_factory(load_scenario("paper-simulation").reference)


@pytest.mark.parametrize(
    "kwargs, error, fragment",
    [
        (dict(controller=None), TypeError, "controller = None must be a controller name"),
        (dict(controller=3), TypeError, "controller = 3 must be"),
        (
            dict(plant_config={"payload_mass": 1.0}),
            TypeError,
            "plant_config = dict must be a PlantConfig",
        ),
        (dict(sensor="encoders"), TypeError, "sensor = 'encoders' must be a SensorConfig"),
        (dict(reference=None), TypeError, "reference = None must be a function"),
        (dict(disturbance=1.0), TypeError, "disturbance = 1.0 must be a function"),
        (dict(period=-1e-3), ValueError, "period = -0.001 is outside"),
        (dict(period=math.nan), ValueError, "period = nan is not finite"),
    ],
)
def test_build_closed_loop_names_the_bad_argument(kwargs, error, fragment):
    from drake_cable_arm.loop.closed_loop import BuildClosedLoop

    args = dict(controller="sm_sta", reference=_reference())
    args.update(kwargs)
    with pytest.raises(error) as info:
        BuildClosedLoop(args.pop("controller"), "paper-simulation", **args)
    assert fragment in str(info.value)


def test_build_closed_loop_refuses_a_reference_returning_a_port():
    from drake_cable_arm.loop.closed_loop import BuildClosedLoop

    add = _reference()

    def returns_port(builder, n):
        return add(builder, n).get_output_port(0)

    with pytest.raises(TypeError, match=r"returned \w*OutputPort: it must add and return a System"):
        BuildClosedLoop("sm_sta", "paper-simulation", reference=returns_port)
