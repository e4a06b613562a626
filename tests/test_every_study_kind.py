"""One table of hostile folder and input cases, run against every study kind (issue 26).

Each kind (reproduce, campaign, margin, tune) runs one tiny study once (one 0.05 s run per
controller; the tune 4 simulations) on files of its own: a scenario file whose arm is a copy of
the package's URDF and whose gains are a gains file, the controller the example plug-in copied
beside them. Then every case, through ``cli.main``, must exit 2 with one line naming the file or
field, and leave the study's folder as it was (every file's bytes; ``.lock``, the folder lock
each run takes, aside):

    urdf, plugin, gains   one input file edited (a link's mass, the plug-in's default gain, a
                          gain), then the same study re-run into its folder
    foreign-part          a Parquet part of another kind's study copied into the records
    oversized             a plan above the kind's stated bound (grid points, replicates, budget)
    bad-grid-list         a list-valued grid value of the wrong type (kinds with a grid)
    damaged-manifest      the study's ``<kind>.json`` cut short
    planted-part          a FIFO, or a link to ``/dev/zero``, where a Parquet part is expected
    fifo-input            a FIFO where an input file (the gains file) is expected

and list-valued grid values a kind with a grid accepts are stored as ``path[i]`` columns.
"""

import os
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.plant.arm_model import default_urdf_path

KINDS = ("reproduce", "campaign", "margin", "tune")
TABLE = {"tune": "evaluations.parquet"}  # where a kind's records are (else runs.parquet)
FOREIGN = {"reproduce": "campaign", "campaign": "margin", "margin": "tune", "tune": "margin"}
PLUGIN = Path(__file__).parents[1] / "examples" / "tde_pd.py"

SCENARIO = """\
base: paper-experiment-1
duration: 0.05
metrics: {windows: [[0.0, 0.05]]}
plant: {urdf: arm.urdf}
gains: {tde_pd: g.yaml}
"""
GAINS = "Kp: [100.0]\nKd: [20.0]\n"
SPECS = {
    "campaign": "scenario: s.yaml\ncontrollers: [{plugin}]\n",
    "margin": (
        "scenario: s.yaml\ncontrollers: [{plugin}]\nparameter: delay_samples\nrange: [0, 1]\n"
    ),
    "tune": (
        "scenario: s.yaml\ncontroller: {plugin}\nstart: g.yaml\nsearch: {{Kp: [10.0, 200.0]}}\n"
        "popsize: 3\nbudget: 4\n"
    ),
}
# 101 x 100 = 10 100 combinations, above the bound of 10 000 (a file of 200 values to read,
# not one of 20 000).
BIG_GRID = (
    "grid: {seed: [" + ", ".join(map(str, range(101))) + "], "
    "sensor.velocity_cutoff_hz: [" + ", ".join(f"{f}.0" for f in range(1, 101)) + "]}\n"
)
EDITS = {  # case: (file, old text, new text)
    "urdf": ("arm.urdf", '<mass value="2.5"/>', '<mass value="5.0"/>'),
    "plugin": ("tde_pd.py", "lambda: [100.0]", "lambda: [150.0]"),
    "gains": ("g.yaml", "Kp: [100.0]", "Kp: [101.0]"),
}


class Work:
    """The work folder: input files, each kind's spec and its study folder."""

    def __init__(self, folder):
        self.dir = folder
        shutil.copy(default_urdf_path(), folder / "arm.urdf")
        shutil.copy(PLUGIN, folder / "tde_pd.py")
        (folder / "g.yaml").write_text(GAINS)
        (folder / "s.yaml").write_text(SCENARIO)
        self.plugin = f"{folder / 'tde_pd.py'}:TDE_PD"
        for kind, text in SPECS.items():
            self.spec(kind, text.format(plugin=self.plugin))

    def spec(self, name, text):
        path = self.dir / f"{name}.yaml"
        path.write_text(text)
        return str(path)

    def out(self, kind):
        return self.dir / kind

    def argv(self, kind, spec=None, extra=()):
        out = ["--out", str(self.out(kind))]
        if kind == "reproduce":
            return [kind, "--scenario", str(self.dir / "s.yaml"), "--controllers", self.plugin,
                    *out, "--jobs", "1", "--no-figures", *extra]  # fmt: skip
        spec = spec or str(self.dir / f"{kind}.yaml")
        return [kind, spec, *out, "--workers", "1", "--no-figures"]

    def table(self, kind):
        return self.out(kind) / TABLE.get(kind, "runs.parquet")


def snapshot(folder):
    """{relative path: bytes} of every file below ``folder`` but the folder lock (a link or a
    FIFO, never read: what it is)."""
    out = {}
    for d, _, names in os.walk(folder):
        for name in names:
            path = os.path.join(d, name)
            if os.path.relpath(path, folder) == ".lock":
                continue
            if os.path.islink(path):
                out[os.path.relpath(path, folder)] = "link to " + os.readlink(path)
            elif not os.path.isfile(path):
                out[os.path.relpath(path, folder)] = "not a regular file"
            else:
                out[os.path.relpath(path, folder)] = Path(path).read_bytes()
    return out


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """Every kind's study run once into its folder (exit 0)."""
    w = Work(tmp_path_factory.mktemp("every-kind"))
    for kind in KINDS:
        assert main(w.argv(kind)) == 0, kind
        assert os.path.isfile(w.out(kind) / f"{kind}.json"), kind
    return w


def refused(capsys, argv, folder):
    """Runs ``argv``: exit 2, one line (returned), ``folder`` left as it was."""
    before = snapshot(folder)
    capsys.readouterr()
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert snapshot(folder) == before, "a refused run changed the folder"
    return lines[0]


@pytest.mark.parametrize("case", list(EDITS))
@pytest.mark.parametrize("kind", KINDS)
def test_an_edited_input_file_is_refused_on_resume_by_name(work, capsys, kind, case):
    name, old, new = EDITS[case]
    path = work.dir / name
    original = path.read_text()
    assert old in original
    path.write_text(original.replace(old, new))
    try:
        line = refused(capsys, work.argv(kind), work.out(kind))
    finally:
        path.write_text(original)
    assert f"other content of '{path}' (edited since)" in line, line
    assert f"--out '{work.out(kind)}' holds {kind}" in line, line


@pytest.mark.parametrize("kind", KINDS)
def test_a_part_of_another_study_is_refused_by_every_kind(work, capsys, kind):
    source = sorted(work.table(FOREIGN[kind]).glob("part-*.parquet"))[0]
    planted = work.table(kind) / "part-foreign.parquet"
    shutil.copy(source, planted)
    try:
        line = refused(capsys, work.argv(kind), work.out(kind))
    finally:
        planted.unlink()
    table = TABLE.get(kind, "runs.parquet")
    assert f"{table}/part-foreign.parquet is not a part of" in line, line
    assert kind in line, line


@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_manifest_is_refused_by_every_kind(work, capsys, kind):
    manifest = work.out(kind) / f"{kind}.json"
    original = manifest.read_bytes()
    manifest.write_bytes(original[: len(original) // 2])
    try:
        line = refused(capsys, work.argv(kind), work.out(kind))
    finally:
        manifest.write_bytes(original)
    assert f"{kind}.json is damaged" in line, line


@pytest.mark.parametrize("planted", ["fifo", "dev-zero"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_fifo_or_device_where_a_part_is_expected_is_refused_by_every_kind(
    work, capsys, kind, planted
):
    path = work.table(kind) / "part-planted.parquet"
    if planted == "fifo":
        os.mkfifo(path)
    else:
        os.symlink("/dev/zero", path)
    try:
        line = refused(capsys, work.argv(kind), work.out(kind))
    finally:
        path.unlink()
    assert "part-planted.parquet" in line, line


@pytest.mark.parametrize("kind", KINDS)
def test_a_fifo_where_an_input_file_is_expected_is_refused_by_every_kind(work, capsys, kind):
    path = work.dir / "g.yaml"
    original = path.read_bytes()
    path.unlink()
    os.mkfifo(path)
    try:
        line = refused(capsys, work.argv(kind), work.out(kind))
    finally:
        path.unlink()
        path.write_bytes(original)
    assert "g.yaml" in line, line


OVERSIZED = {  # kind: (spec text added, extra argv, fragment of the line)
    "reproduce": (
        "",
        ["--replicates", "1001"],
        "--replicates: '1001' is not allowed: a whole number in the range [1, 1000]",
    ),
    "campaign": (BIG_GRID, [], "grid has more than 10000 points"),
    "margin": (BIG_GRID, [], "grid has more than 10000 points"),
    "tune": ("", [], "budget = 200000 must be a whole number in [1, 100000]"),
}


@pytest.mark.parametrize("kind", KINDS)
def test_an_oversized_plan_is_refused_at_load(work, capsys, kind):
    text, extra, fragment = OVERSIZED[kind]
    spec = None
    if kind != "reproduce":
        body = SPECS[kind].format(plugin=work.plugin)
        if kind == "tune":
            body = body.replace("budget: 4", "budget: 200000")
        spec = work.spec(f"{kind}-big", body + text)
    line = refused(capsys, work.argv(kind, spec, extra), work.out(kind))
    assert fragment in line, line


GRIDDED = ("campaign", "margin")
LISTS = "grid: {plant.motor.Ks: [[10000.0], [20000.0, 20000.0]]}\n"


@pytest.mark.parametrize("kind", GRIDDED)
def test_a_bad_list_valued_grid_value_is_refused_by_its_path(work, capsys, kind):
    body = SPECS[kind].format(plugin=work.plugin)
    spec = work.spec(f"{kind}-bad-list", body + "grid: {plant.motor.Ks: [[10000.0, x]]}\n")
    line = refused(capsys, work.argv(kind, spec), work.out(kind))
    assert "grid.plant.motor.Ks[0][1] = 'x' must be a number" in line, line


@pytest.mark.parametrize("kind", GRIDDED)
def test_list_valued_grid_values_are_stored_as_indexed_columns(work, capsys, kind):
    spec = work.spec(f"{kind}-lists", SPECS[kind].format(plugin=work.plugin) + LISTS)
    out = work.dir / f"{kind}-lists"
    argv = work.argv(kind, spec)
    argv[argv.index("--out") + 1] = str(out)
    assert main(argv) == 0, capsys.readouterr().err
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    ks = sorted({(r["plant.motor.Ks[0]"], r["plant.motor.Ks[1]"]) for r in rows}, key=str)
    assert ks == [(10000.0, None), (20000.0, 20000.0)]


def test_a_tune_studys_own_manifest_holds_its_inputs_and_refuses_an_edit(work, capsys):
    """A tune STUDY's top-level tune.json holds the SHA-256 of every tune's input files."""
    import json

    text = SPECS["tune"].format(plugin=work.plugin)
    study = text.replace(f"controller: {work.plugin}\n", f"controllers: {{{work.plugin}: {{}}}}\n")
    spec, out = work.spec("study", study), work.dir / "study"
    assert main(["tune", spec, "--out", str(out), "--workers", "1", "--dpi", "50"]) == 0
    inputs = json.loads((out / "tune.json").read_text())["inputs"]
    for name in ("s.yaml", "arm.urdf", "g.yaml", "tde_pd.py"):
        assert str(work.dir / name) in inputs, inputs
    gains = work.dir / "g.yaml"
    gains.write_text(GAINS.replace("100.0", "101.0"))
    try:
        line = refused(capsys, ["tune", spec, "--out", str(out), "--workers", "1"], out)
    finally:
        gains.write_text(GAINS)
    assert f"other content of '{gains}' (edited since)" in line, line


@pytest.mark.parametrize("index", [0, 1])
def test_a_joints_gain_is_a_margin_parameter_on_a_two_joint_arm(tmp_path, capsys, index):
    """``gains.sm_sta.Mbar[i]``: paper-simulation gives Mbar one value (every joint's); the
    margin writes it out per joint, so [1] reaches joint 2 and [0] is a number, not a list."""
    from drake_cable_arm.studies.campaign import paths
    from drake_cable_arm.studies.margin.spec import load_margin

    spec = tmp_path / "m.yaml"
    spec.write_text(
        "scenario: paper-simulation\nset: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
        f"controllers: [sm_sta]\nparameter: gains.sm_sta.Mbar[{index}]\n"
        "range: [0.05, 0.5]\ntolerance: 0.2\n"
    )
    margin = load_margin(str(spec))
    values, _ = margin.task({}, "sm_sta", margin.top)
    mbar = paths.with_values(margin.scenario, values, "grid").gains["sm_sta"]["Mbar"]
    assert mbar == ([0.5, 0.12] if index == 0 else [0.12, 0.5])
    out = tmp_path / "out"
    assert main(["margin", str(spec), "--out", str(out), "--workers", "1", "--no-figures"]) == 0
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert {0.05, 0.5} <= {r["value"] for r in rows}
    assert f"gains.sm_sta.Mbar[{index}]" in (out / "margins.csv").read_text()


@pytest.mark.parametrize("edited", ["g.yaml", "g2.yaml"])
def test_a_margin_names_a_gains_file_of_its_grid_or_of_its_written_out_gains(work, capsys, edited):
    """A grid over ``gains.tde_pd`` files: the grid's file is in the identity, and so is the
    scenario's own gains file after the margin wrote every gain out (``explicit_gains``)."""
    (work.dir / "g2.yaml").write_text(GAINS)
    body = SPECS["margin"].format(plugin=work.plugin)
    spec = work.spec("margin-grid", body + f"grid: {{gains.tde_pd: [{work.dir / 'g2.yaml'}]}}\n")
    out = work.dir / f"margin-grid-{edited}"
    argv = ["margin", spec, "--out", str(out), "--workers", "1", "--no-figures"]
    assert main(argv) == 0, capsys.readouterr().err
    path = work.dir / edited
    path.write_text(GAINS.replace("100.0", "99.0"))
    try:
        line = refused(capsys, argv, out)
    finally:
        path.write_text(GAINS)
    assert f"holds margin margin-grid run with other content of '{path}'" in line, line


def test_every_kind_runs_through_the_one_driver(work, capsys, monkeypatch):
    from drake_cable_arm.studies import driver

    opened = []
    real = driver.open_store

    def recording(study, out_dir):
        opened.append((study.kind, os.path.realpath(out_dir)))
        return real(study, out_dir)

    monkeypatch.setattr(driver, "open_store", recording)
    for kind in KINDS:  # a resume: every run is stored
        assert main(work.argv(kind)) == 0, capsys.readouterr().err
    assert opened == [(kind, os.path.realpath(work.out(kind))) for kind in KINDS]
