"""A refusal carries the field it is about from where it is raised (issue 26, point 5).

An AST scan of src/ proves that every ``ConfigError(...)`` passes ``path=`` (None where no
field is concerned) and every failed run's exception its ``time=``. Then a table of bad inputs
of each kind (a scenario field, a command-line option, a gains file, a plug-in) gives the YAML
path or option as ``err.path`` and the file as ``err.file``; nothing reads a field out of a
message (the regex that did is gone from errors.py)."""

import argparse
import ast
import functools
import pathlib
import pickle

import pytest

import drake_cable_arm.errors as errors_module
from conftest import CAMPAIGN, MARGIN, TUNE
from drake_cable_arm.bridge.limits import parse_torque_limit
from drake_cable_arm.bridge.messages import check_lcm_url
from drake_cable_arm.cli.arguments import engine_of
from drake_cable_arm.controllers.gains import load_gains
from drake_cable_arm.errors import ConfigError
from drake_cable_arm.files import writable_dir
from drake_cable_arm.identify.logs import read_log
from drake_cable_arm.scenario import load_scenario, resolve_run
from drake_cable_arm.studies.campaign.spec import load_campaign
from drake_cable_arm.studies.driver import Runner
from drake_cable_arm.studies.execution_dask import parse_address
from drake_cable_arm.studies.margin.spec import load_margin
from drake_cable_arm.studies.replicates import check_replicates
from drake_cable_arm.studies.reproduce import reproduce
from drake_cable_arm.studies.store import StudyStore
from drake_cable_arm.studies.tune.run import prepare
from drake_cable_arm.studies.tune.spec import load_tune_file

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "drake_cable_arm"
DATA = pathlib.Path(__file__).resolve().parent / "data"
PLUGIN = f"{DATA / 'plugin_public.py'}:CONTINUOUS_SM"

# The folders whose raises may leave out ``path=``: none (a plug-in's may, outside src/).
NOT_YET_PASSING_PATH = ()

FAILED_RUN = {"SimulationDiverged", "ClosedLoopUnstable", "IntegratorFailed", "ControllerError"}


@functools.cache
def _sources():
    """(path under src/drake_cable_arm, its syntax tree) of every module, parsed once for the
    scans below (which only read the trees)."""
    return tuple(
        (file.relative_to(SRC).as_posix(), ast.parse(file.read_text(encoding="utf-8")))
        for file in sorted(SRC.rglob("*.py"))
    )


@functools.cache
def _parents(tree):
    """{node: its parent} of ``tree``."""
    return {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}


def _calls(tree, names):
    """(call, the function it is in) of every call of a name in ``names``."""
    parents = _parents(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            if name in names:
                scope = node
                while scope in parents and not isinstance(scope, ast.FunctionDef):
                    scope = parents[scope]
                yield node, scope


def test_every_config_error_outside_the_allow_list_passes_its_path():
    missing, seen = [], 0
    for rel, tree in _sources():
        if rel.startswith(NOT_YET_PASSING_PATH):
            continue
        for call, _ in _calls(tree, {"ConfigError"}):
            seen += 1
            if "path" not in {k.arg for k in call.keywords}:
                missing.append(f"{rel}:{call.lineno}")
    assert seen > 100  # the scan sees the package's raises
    assert missing == [], f"ConfigError without path=: {missing}"


def test_nothing_reads_a_field_or_a_time_out_of_a_message():
    users = [
        rel
        for rel, tree in _sources()
        for node in ast.walk(tree)
        if isinstance(node, (ast.Name, ast.Attribute, ast.FunctionDef))
        and getattr(node, "id", getattr(node, "attr", getattr(node, "name", None)))
        in {"_path_read_from_message", "_FIELD", "_READ_FROM_MESSAGE", "time_of"}
    ]
    assert users == []
    assert not hasattr(errors_module, "_path_read_from_message")
    assert ConfigError("a plug-in's refusal").path is None  # optional, never read


def _splat_has_time(call, scope):
    """A ``**kwargs`` of ``call`` that its function assigns ``dict(time=..., ...)``."""
    names = {k.value.id for k in call.keywords if k.arg is None and isinstance(k.value, ast.Name)}
    return any(
        isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id in names for t in node.targets)
        and isinstance(node.value, ast.Call)
        and getattr(node.value.func, "id", None) == "dict"
        and "time" in {k.arg for k in node.value.keywords}
        for node in ast.walk(scope)
    )


def test_every_failed_run_carries_its_time():
    missing, seen = [], 0
    for rel, tree in _sources():
        if rel == "errors.py":  # the classes' own pickling rebuilds
            continue
        for call, scope in _calls(tree, FAILED_RUN):
            seen += 1
            if "time" not in {k.arg for k in call.keywords} and not _splat_has_time(call, scope):
                missing.append(f"{rel}:{call.lineno}")
    assert seen >= 6
    assert missing == [], f"a failed run's exception without time=: {missing}"


def _write(folder, name, text):
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def _scenario(text):
    return lambda d: load_scenario(_write(d, "s.yaml", text))


def _resolved(text, controller, gains=None):
    return lambda d: resolve_run(load_scenario(_write(d, "s.yaml", text)), controller, gains)


def _gains_file(text):
    return lambda d: load_gains("cnftsm_sta", _write(d, "g.yaml", text))


def _based(d):
    _write(d, "a.yaml", "base: b.yaml\n")
    _write(d, "b.yaml", "base: a.yaml\n")
    return load_scenario(str(d / "a.yaml"))


def _gains_from_scenario(d):
    _write(d, "g.yaml", "Mbar: [0.1, -2.0]\n")
    return _resolved("gains: {cnftsm_sta: g.yaml}\n", "cnftsm_sta")(d)


def _out_is_a_file(d):
    return writable_dir(_write(d, "afile", ""), "--out")


def _workers(d):
    return engine_of(argparse.Namespace(workers=0, scheduler=None, scheduler_timeout=30.0))


def _store(d, kind="campaign"):
    return StudyStore(str(d / "out"), kind, "0" * 64, inputs={"s.yaml": "0" * 64})


def _not_empty(d):
    (d / "out").mkdir()
    _write(d / "out", "notes.txt", "mine\n")
    return _store(d).check()


def _damaged_manifest(d):
    (d / "out").mkdir()
    _write(d / "out", "campaign.json", "{not json")
    return _store(d).check()


def _damaged_part(d):
    store = _store(d)
    store.open()
    _write(pathlib.Path(store.parts), "part-0123.parquet", "not a parquet file")
    return store.verify()


def _tune(old, new):
    return lambda d: prepare(load_tune_file(_write(d, "t.yaml", TUNE.replace(old, new))))


def _tune_start(d):
    _write(d, "g.yaml", "k1: [-1.0]\n")
    return _tune("popsize: 3", "popsize: 3\nstart: g.yaml")(d)


def _figures_a_file(d):
    _write(d, "figures", "")  # where the figures' folder goes
    return _reproduce(d, "{}\n", str(d), figures=True)


def _reproduce(d, scenario, out=None, figures=False):
    ref = _write(d, "s.yaml", scenario)
    return reproduce(out, 1, 0.05, figures, lambda *a, **k: None, [ref], ["sm_sta"])


DRAW = "!Uniform {min: -2.0, max: -1.0}"  # every draw of a motor inertia out of range

# (id, what raises given a fresh folder, err.path, err.file: a name in the folder / None)
ROWS = [
    (
        "scenario-range",
        _scenario("plant: {motor: {Ks: [-1.0, 1.0]}}\n"),
        "plant.motor.Ks[0]",
        "s.yaml",
    ),
    ("scenario-type", _scenario("duration: fifteen\n"), "duration", "s.yaml"),
    ("scenario-list-type", _scenario("plant: {motor: {Ks: abc}}\n"), "plant.motor.Ks", "s.yaml"),
    (
        "scenario-unknown-key",
        _scenario("plant:\n  motor:\n    stiffness: [1.0, 2.0]\n"),
        "plant.motor.stiffness",
        "s.yaml",
    ),
    ("scenario-tag", _scenario("reference: !Square {a: 1}\n"), "reference", "s.yaml"),
    (
        "scenario-window",
        _scenario("metrics: {windows: [[2.0, 1.0]]}\n"),
        "metrics.windows[0]",
        "s.yaml",
    ),
    (
        "scenario-scheme",
        _scenario("simulator: {integration_scheme: foo_bar}\n"),
        "simulator.integration_scheme",
        "s.yaml",
    ),
    ("scenario-syntax", _scenario("name: x\n  duration: 3\n"), None, "s.yaml"),
    ("scenario-base-cycle", _based, "base", "a.yaml"),
    (
        "scenario-gains",
        _resolved("gains: {cnftsm_sta: {Mbar: [-1.0]}}\n", "cnftsm_sta"),
        "gains.cnftsm_sta.Mbar[0]",
        None,
    ),
    ("scenario-gains-file", _gains_from_scenario, "Mbar[1]", "g.yaml"),
    ("gains-file-range", _gains_file("Mbar: [0.1, -2.0]\n"), "Mbar[1]", "g.yaml"),
    ("gains-file-unknown", _gains_file("Mbarr: [0.1]\n"), "Mbarr", "g.yaml"),
    ("gains-file-preset", _gains_file("preset: nonesuch\n"), "preset", "g.yaml"),
    ("option-gains", _resolved("{}\n", "cnftsm_sta", {"Mbar": [-1.0]}), "--gains.Mbar[0]", None),
    ("option-out", _out_is_a_file, "--out", None),
    ("option-torque-limit", lambda d: parse_torque_limit("1,abc"), "--torque-limit", None),
    ("option-lcm", lambda d: check_lcm_url("udpm://10.0.0.1:7667"), "--lcm", None),
    ("option-workers", _workers, "--workers", None),
    ("plugin-gains", _resolved("{}\n", PLUGIN, {"lam": [-1.0]}), "--gains.lam[0]", None),
    (
        "plugin-gains-in-scenario",
        _resolved("gains: {continuous_sm: {lam: [-1.0]}}\n", PLUGIN),
        "gains.continuous_sm.lam[0]",
        None,
    ),
    ("plugin-missing", _resolved("{}\n", "nothere.py:X"), "controller", "nothere.py"),
    ("controller-unknown", _resolved("{}\n", "nonesuch"), "controller", None),
    # The studies: their files' fields, their options, their folders.
    (
        "campaign-field",
        lambda d: load_campaign(_write(d, "c.yaml", CAMPAIGN + "samples: 0\n")),
        "samples",
        "c.yaml",
    ),
    (
        "campaign-vary",
        lambda d: load_campaign(_write(d, "c.yaml", CAMPAIGN + "vary: {duration: 3}\n")),
        "vary.duration",
        "c.yaml",
    ),
    (
        "margin-field",
        lambda d: load_margin(_write(d, "m.yaml", MARGIN + "range: [5, 1]\n")),
        "range",
        "m.yaml",
    ),
    ("tune-search", _tune("[0.1, 10.0]", "[10.0, 0.1]"), "search.k1", "t.yaml"),
    ("tune-search-field", _tune("{k1:", "{k9:"), "search.k9", "t.yaml"),
    ("tune-budget", _tune("budget: 5", "budget: 2"), "budget", "t.yaml"),
    ("tune-start-file", _tune_start, "k1[0]", "g.yaml"),
    (
        "tune-robust-draw",
        _tune(
            "popsize: 3", "popsize: 3\nrobust: {samples: 2, vary: {plant.motor.J: " + DRAW + "}}"
        ),
        "robust.vary",
        "t.yaml",
    ),
    (
        "tune-robust-vary",
        _tune("popsize: 3", "popsize: 3\nrobust: {samples: 2, vary: {duration: 3}}"),
        "robust.vary.duration",
        "t.yaml",
    ),
    ("option-replicates", lambda d: check_replicates(0), "--replicates", None),
    ("option-workers-study", lambda d: Runner(workers=0), "--workers", None),
    ("option-scheduler", lambda d: parse_address("ftp://host:1"), "--scheduler", None),
    ("option-log", lambda d: read_log(str(d / "nothere.npz"), 2), "--log", "nothere.npz"),
    (
        "option-log-columns",
        lambda d: read_log(_write(d, "log.csv", "t,q_1,q_3\n0,0,0\n"), 2),
        "--log",
        "log.csv",
    ),
    ("out-not-empty", _not_empty, "--out", None),
    ("reproduce-figures", _figures_a_file, "--out", None),
    ("reproduce-no-out", lambda d: _reproduce(d, "{}\n"), "--out", None),
    (
        "reproduce-scenario-gains",
        lambda d: _reproduce(d, "gains: {sm_sta: {k1: [-1.0]}}\n", str(d / "out")),
        "gains.sm_sta.k1[0]",
        None,
    ),
    ("out-damaged-manifest", _damaged_manifest, "--out", "campaign.json"),
    ("out-damaged-part", _damaged_part, "--out", "part-0123.parquet"),
]


@pytest.mark.parametrize(
    ("raises", "path", "file"), [r[1:] for r in ROWS], ids=[r[0] for r in ROWS]
)
def test_a_bad_input_names_its_field_as_an_attribute(tmp_path, monkeypatch, raises, path, file):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as caught:
        raises(tmp_path)
    err = caught.value
    assert err.path == path, str(err)
    if path is not None:
        assert path in str(err)  # the attribute names what the message names
    if file is None:
        assert err.file is None, err.file
    else:
        assert err.file is not None and pathlib.Path(err.file).name == file, err.file
        assert file in str(err)


def test_within_and_renamed_carry_path_and_file():
    err = ConfigError("Mbar[0] = -1 is outside the allowed range (0, inf)", path="Mbar[0]")
    held = err.within("gains file 'g.yaml': ", file="g.yaml")
    assert str(held) == "gains file 'g.yaml': Mbar[0] = -1 is outside the allowed range (0, inf)"
    assert (held.path, held.file) == ("Mbar[0]", "g.yaml")
    assert held.within("study: ").file == "g.yaml"  # kept where not given
    varied = err.within(field="vary.")
    assert str(varied) == "vary.Mbar[0] = -1 is outside the allowed range (0, inf)"
    assert varied.path == "vary.Mbar[0]"
    named = err.renamed("gains.sm_sta.Mbar[0]")
    assert str(named) == "gains.sm_sta.Mbar[0] = -1 is outside the allowed range (0, inf)"
    assert named.path == "gains.sm_sta.Mbar[0]"
    loose = ConfigError("no defaults", path=None).renamed("gains")
    assert (str(loose), loose.path) == ("gains: no defaults", "gains")
    assert ConfigError("the file is empty", path=None).within(field="vary.").path is None


def test_path_and_file_survive_pickling():
    for err in (
        ConfigError("plant.motor.Ks[0] = -1 is bad", path="plant.motor.Ks[0]", file="s.yaml"),
        ConfigError("a line 3 problem", path=None, file="s.yaml"),
    ):
        back = pickle.loads(pickle.dumps(err))
        assert (type(back), str(back), back.path, back.file) == (
            ConfigError,
            str(err),
            err.path,
            err.file,
        )
