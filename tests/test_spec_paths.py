"""Study files as typed data: every refusal of a campaign, margin or tune file is a ConfigError
whose ``path`` is the field's YAML path, set where it is raised, and whose one line names the
file, the field and its value; the defaults a file leaves out are its dataclass's."""

import ast
import dataclasses
import pathlib

import pytest

from conftest import CAMPAIGN, MARGIN, TUNE
from drake_cable_arm.errors import ConfigError
from drake_cable_arm.studies.campaign.spec import CampaignFile, load_campaign
from drake_cable_arm.studies.margin.spec import MarginFile, load_margin
from drake_cable_arm.studies.tune.spec import Robust, Stop, TuneSpec, load_tune_file

SPEC_MODULES = (
    "specs.py",
    "campaign/spec.py",
    "campaign/paths.py",
    "margin/spec.py",
    "tune/spec.py",
)
LOADERS = {"c": load_campaign, "m": load_margin, "t": load_tune_file}
M = MARGIN + "parameter: delay_samples\n"
M6 = M + "range: [0, 6]\n"
STUDY = TUNE.replace("controller: cnftsm_sta\n", "") + "controllers: {cnftsm_sta: {}, sm_sta: "

# (id, kind, file text, the error's path, a fragment of its message)
ROWS = [
    ("c-unknown-key", "c", CAMPAIGN + "sample: 3\n", "sample", "sample is not a campaign key"),
    ("c-samples", "c", CAMPAIGN + "samples: 0\n", "samples", "must be a whole number in [1,"),
    ("c-seed-type", "c", CAMPAIGN + "seed: x\n", "seed", "seed = 'x' must be a whole number"),
    ("c-name-type", "c", CAMPAIGN + "name: [1]\n", "name", "name = [1] must be a string"),
    ("c-controller", "c", CAMPAIGN.replace("[sm_sta]", "[sm_sta, pid]"), "controllers[1]", "pid"),
    ("c-twice", "c", CAMPAIGN.replace("[sm_sta]", "[sm_sta, sm_sta]"), "controllers", "twice"),
    (
        "c-vary-vector-min",
        "c",
        CAMPAIGN + "vary: {plant.motor.Ks: !UniformVector {min: [1.0, .nan], max: [2.0, 3.0]}}\n",
        "vary.plant.motor.Ks.min",
        "nan is not finite",
    ),
    (
        "c-vary-order",
        "c",
        CAMPAIGN + "vary: {plant.motor.Ks: !UniformVector {min: [1.0, 5.0], max: [2.0, 3.0]}}\n",
        "vary.plant.motor.Ks",
        "min[1] = 5 must be < max[1] = 3",
    ),
    ("c-vary-tag", "c", CAMPAIGN + "vary: {seed: 3}\n", "vary.seed", "must be a distribution"),
    (
        "c-grid-value",
        "c",
        CAMPAIGN + "grid: {plant.payload_mass: [0.1, fast]}\n",
        "grid.plant.payload_mass[1]",
        "grid.plant.payload_mass[1] = 'fast' must be a number",
    ),
    ("c-grid-empty", "c", CAMPAIGN + "grid: {seed: []}\n", "grid.seed", "non-empty list"),
    (
        "c-set-index",
        "c",
        "controllers: [sm_sta]\nset:\n  duration: 0.05\n  plant.motor.Ks[5]: 1.0\n",
        "set.plant.motor.Ks[5]",
        "index [5] is outside plant.motor.Ks",
    ),
    (
        "c-paired",
        "c",
        CAMPAIGN + "paired_metrics: [rmse_deg_w9_sum]\n",
        "paired_metrics[0]",
        "w in [0, 0]",
    ),
    ("m-unknown-key", "m", M6 + "colour: 1\n", "colour", "not a margin key"),
    ("m-range-missing", "m", M, "range", "range = None must be [low, high]"),
    ("m-range-whole", "m", M + "range: [0, 2.5]\n", "range[1]", "must be a whole number"),
    ("m-range-arm", "m", M + "range: [-1, 3]\n", "range[0]", "delay_samples = -1 is outside"),
    ("m-tolerance", "m", M6 + "tolerance: 0.1\n", "tolerance", "drop tolerance"),
    ("m-replicates", "m", M6 + "replicates: 101\n", "replicates", "[0, 100]"),
    ("m-fail-on", "m", M6 + "fail_on: [diverged, nope]\n", "fail_on[1]", "'nope' is unknown"),
    ("m-scale", "m", M6 + "grid: {gains_scale.Mbar: [-1.0]}\n", "grid.gains_scale.Mbar[0]", "> 0"),
    ("m-grid-parameter", "m", M6 + "grid: {delay_samples: [1]}\n", "grid.delay_samples", "is the"),
    ("m-set-parameter", "m", M6 + "set: {delay_samples: 2}\n", "set.delay_samples", "sets the"),
    ("t-unknown-key", "t", TUNE + "bogus: 1\n", "bogus", "bogus is not a tune key"),
    ("t-missing", "t", TUNE.replace("search: {k1: [0.1, 10.0]}\n", ""), "search", "is missing"),
    ("t-sigma0", "t", TUNE + "sigma0: 2.0\n", "sigma0", "sigma0 = 2 is outside the allowed"),
    ("t-popsize", "t", TUNE.replace("popsize: 3", "popsize: 2"), "popsize", "[3, 1000]"),
    ("t-stop", "t", TUNE + "stop: {plateau_tolerance: 3}\n", "stop.plateau_tolerance", "[0, 1]"),
    ("t-nested-type", "t", TUNE + "objective: {rmse: x}\n", "objective.rmse", "not a number"),
    ("t-mode", "t", TUNE + "restart_mode: again\n", "restart_mode", "use ipop or seeds"),
    ("t-vary", "t", TUNE + "robust: {vary: {seed: !Uniform {}}}\n", "robust.vary.seed", "needs"),
    (
        "t-held-out-seed",
        "t",
        TUNE
        + "robust: {samples: 1, vary: {plant.payload_mass: !Uniform {min: 0, max: 1}}}\n"
        + "seed: 9\nheld_out: {seed: 9}\n",
        "held_out.seed",
        "is the tuning seed",
    ),
    ("t-study-override", "t", STUDY + "{budget: 0}}\n", "controllers.sm_sta.budget", "[1, 100000]"),
    ("t-study-key", "t", STUDY + "{colour: 1}}\n", "controllers.sm_sta.colour", "not a tune key"),
]


@pytest.mark.parametrize(
    "kind, text, path, fragment", [pytest.param(*row[1:], id=row[0]) for row in ROWS]
)
def test_a_bad_study_file_names_its_field_by_path(tmp_path, kind, text, path, fragment):
    file = tmp_path / f"{kind}.yaml"
    file.write_text(text)
    with pytest.raises(ConfigError) as info:
        LOADERS[kind](str(file))
    message = str(info.value)
    assert info.value.path == path, message
    assert message.startswith(f"{dict(c='campaign', m='margin', t='tune')[kind]} file '{file}': ")
    assert fragment in message and "\n" not in message, message


def test_what_a_file_leaves_out_is_its_dataclass_default(tmp_path):
    (tmp_path / "c.yaml").write_text("samples: 1e3\n")
    campaign = load_campaign(str(tmp_path / "c.yaml"))
    assert campaign.samples == 1000 and isinstance(campaign.samples, int)  # 1e3: a whole number
    assert (campaign.seed, campaign.controllers) == (
        CampaignFile().seed,
        CampaignFile().controllers,
    )
    assert campaign.scenario.name == CampaignFile().scenario and campaign.name == "c"
    (tmp_path / "m.yaml").write_text("range: [0, 3]\n")
    margin = load_margin(str(tmp_path / "m.yaml"))
    assert (margin.parameter, margin.replicates) == (MarginFile().parameter, 0)
    assert (margin.low, margin.high, margin.integer) == (0, 3, True)
    (tmp_path / "t.yaml").write_text(TUNE + "stop: {plateau_generations: 7}\nrobust:\n")
    tune = load_tune_file(str(tmp_path / "t.yaml"))
    assert tune.stop == Stop(plateau_generations=7)  # the other field keeps its default
    assert tune.robust == Robust() and tune.budget == 5 and tune.popsize == 3  # null: defaults
    defaults = TuneSpec(scenario="", controller="", search={})
    for f in ("sigma0", "max_tries", "restarts", "restart_mode", "gain_condition", "held_out"):
        assert getattr(tune, f) == getattr(defaults, f), f
    assert {f.name for f in dataclasses.fields(TuneSpec)} >= set(tune.raw) - {"controller"}


@pytest.mark.parametrize(
    "kind, text, token",
    [
        ("c", CAMPAIGN + "samples: 0\n", "samples"),  # a key: where the key starts
        ("c", CAMPAIGN + "grid:\n  plant.payload_mass: [0.1, fast]\n", "fast"),  # an item
        ("t", STUDY + "{budget: 0}}\n", "budget"),  # a key inside a controller's entry
        ("m", M + "range: [0, 2.5]\n", "2.5"),
    ],
)
def test_the_line_and_column_of_the_field_follow_the_file(tmp_path, kind, text, token):
    file = tmp_path / f"{kind}.yaml"
    file.write_text(text)
    with pytest.raises(ConfigError) as info:
        LOADERS[kind](str(file))
    lines = text.splitlines()
    line = max(i for i, x in enumerate(lines) if token in x)  # the last: the one refused
    where = f"line {line + 1}, column {lines[line].rindex(token) + 1}: "
    assert f"file '{file}': {where}{info.value.path}" in str(info.value), str(info.value)


def test_every_refusal_of_the_spec_modules_passes_its_path():
    studies = pathlib.Path(__file__).resolve().parents[1] / "src" / "drake_cable_arm" / "studies"
    missing, seen = [], 0
    for name in SPEC_MODULES:
        for node in ast.walk(ast.parse((studies / name).read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "ConfigError":
                seen += 1
                if "path" not in {k.arg for k in node.keywords}:
                    missing.append(f"{name}:{node.lineno}")
    assert seen > 60 and missing == [], missing
