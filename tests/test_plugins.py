"""Controller plug-ins: a ControllerSpec in a file outside the package (the shipped
examples/tde_pd.py), in an importable module, or registered by an installed distribution's
entry point, runs through ``simulate`` and ``reproduce`` exactly like a built-in; bad
references are one line and exit 2."""

import importlib
import os
import shutil
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.cli import main
from drake_cable_arm.controllers import (
    TdeController,
    controller_name,
    controller_spec,
    load_gains,
    registered,
)
from drake_cable_arm.controllers.registry import canonical_reference, find_spec
from drake_cable_arm.loop.closed_loop import BuildClosedLoop
from drake_cable_arm.loop.records import saved_gains
from drake_cable_arm.loop.simulate import run_loop
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tde_pd.py"


@pytest.fixture
def outside(tmp_path, monkeypatch):
    """A copy of the example in a folder of its own, which is the working directory; Python
    writes bytecode (as it does where PYTHONDONTWRITEBYTECODE is not set), so that the tests
    that list the folder see a ``__pycache__/`` a plug-in file's loading would leave."""
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(EXAMPLE, work / "my_pd.py")
    monkeypatch.chdir(work)
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    return work


def error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drake-cable-arm: error: "), err
    return err[0]


def test_law_against_its_equation():
    spec = controller_spec(f"{EXAMPLE}:TDE_PD")
    g = load_gains(f"{EXAMPLE}:TDE_PD", {"Kp": [9.0], "Kd": [6.0]})
    joint = type(g)(Kp=9.0, Kd=6.0, Mbar=0.12, L=1e-3)
    u, s, z = spec.law.law(joint, 0.01, -0.02, 0.5, (), 1e-3)
    assert_allclose([u, s], [0.5 + 6.0 * -0.02 + 9.0 * 0.01, -0.02 + 1.5 * 0.01], rtol=1e-15)
    assert z == ()


def test_reference_forms_resolve_to_one_spec(outside, monkeypatch):
    by_file = controller_spec("my_pd.py:TDE_PD")
    assert controller_spec(str(outside / "my_pd.py") + ":TDE_PD") is by_file
    assert controller_name("my_pd.py:TDE_PD") == "tde_pd" and by_file.color is None
    assert canonical_reference("my_pd.py:TDE_PD") == f"{outside / 'my_pd.py'}:TDE_PD"
    assert canonical_reference("cnftsm_sta") == "cnftsm_sta"
    monkeypatch.syspath_prepend(str(outside))
    by_module = controller_spec("my_pd:TDE_PD")
    assert by_module.title == by_file.title and controller_name("my_pd:TDE_PD") == "tde_pd"
    assert find_spec("tde_pd").title == by_file.title
    from drake_cable_arm.reporting.figure_style import controller_styles

    label, color, _ = controller_styles(["cnftsm_sta", "tde_pd"])["tde_pd"]
    assert label == "TDE + PD (example plug-in)" and color not in (
        "tab:red",
        "tab:blue",
        "tab:green",
    )


def test_plugin_through_simulate_matches_a_hand_built_loop(outside, capsys):
    """simulate --controller my_pd.py:TDE_PD writes the same log, bit for bit, as the loop
    built by hand from the example's law, and tracks the reference."""
    code = main(
        [
            "simulate",
            "--scenario",
            "paper-simulation",
            "--controller",
            "my_pd.py:TDE_PD",
            "--duration",
            "0.5",
            "--out",
            "runs",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "| paper-simulation | TDE + PD (example plug-in) | 1 |" in out
    folder = outside / "runs" / "paper-simulation"
    assert sorted(os.listdir(folder)) == [
        "tde_pd.csv",
        "tde_pd.metrics.csv",
        "tde_pd.metrics.md",
        "tde_pd.npz",
    ]
    assert saved_gains(folder / "tde_pd.npz") == {
        "Kp": [100.0, 100.0],
        "Kd": [20.0, 20.0],
        "Mbar": [0.12, 0.12],
        "L": 0.001,
    }
    assert "Kp = [100, 100]" in (folder / "tde_pd.metrics.md").read_text()

    module = importlib.import_module(type(load_gains("my_pd.py:TDE_PD")).__module__)
    scenario = load_scenario("paper-simulation")
    hand = TdeController(module.TDE_PD.law, module.TdePdGains().validated(2), 2)
    loop = BuildClosedLoop(
        hand,
        reference=reference_factory(scenario.reference),
        plant_config=scenario.plant,
        disturbance=disturbance_factory(scenario.disturbance),
    )
    logs, _ = run_loop(loop, 0.5, scenario.simulator)
    with np.load(folder / "tde_pd.npz") as data:
        for name in ("q", "tau_m", "s", "H_hat"):
            assert_allclose(data[name], logs[name], rtol=0, atol=0, err_msg=name)
        # TDE + PD on the simulation study: a start-up transient of 0.240 deg on joint 1
        # (measured), then 0.032 deg at 0.5 s, shrinking.
        e = np.abs(np.degrees(data["q_ref"] - data["q"]))
        assert np.max(e) < 0.3 and np.max(e[-1]) < 0.04 and np.max(e[-1]) < np.max(e[-100])


def test_plugin_and_user_scenario_through_reproduce_on_two_workers(outside, capsys):
    """reproduce --scenario FILE --controllers built-in,file.py:NAME: the spawned workers
    resolve the plug-in from its reference alone; logs, per-run and study metrics with the
    gains, tables and figures."""
    (outside / "mine.yaml").write_text(
        textwrap.dedent("""\
        name: mine
        duration: 2.0
        gains: {tde_pd: {Kp: [64.0], Kd: [16.0]}, cnftsm_sta: paper-simulation}
        figure_prefix: mine
        figures: [{kind: errors}]
    """)
    )
    code = main(
        [
            "reproduce",
            "--scenario",
            "mine.yaml",
            "paper-simulation",
            "--controllers",
            "cnftsm_sta,my_pd.py:TDE_PD",
            "--duration",
            "0.3",
            "--jobs",
            "2",
            "--dpi",
            "50",  # the figures' names and count are checked here, not their resolution
            "--out",
            "study",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    study = outside / "study"
    for scenario in ("mine", "paper-simulation"):
        files = sorted(os.listdir(study / scenario))
        assert files == sorted(
            ["metrics.md", "metrics.csv", "scenario.yaml"]
            + [
                f"{c}.{ext}"
                for c in ("cnftsm_sta", "tde_pd")
                for ext in ("npz", "metrics.md", "metrics.csv")  # no .csv without --csv
            ]
        ), files
        md = (study / scenario / "metrics.md").read_text()
        # The Markdown names the plug-in by its title, the CSV by its key.
        assert f"| {scenario} | TDE + PD (example plug-in) | 2 |" in md and "`tde_pd`" in md
        assert (
            f"{scenario},tde_pd,TDE + PD (example plug-in),2,"
            in (study / scenario / "metrics.csv").read_text()
        )
    assert saved_gains(study / "mine" / "tde_pd.npz")["Kp"] == [64.0, 64.0]
    assert saved_gains(study / "paper-simulation" / "tde_pd.npz")["Kp"] == [100.0, 100.0]
    assert (
        "- TDE + PD (example plug-in), `tde_pd`, gains defaults with Kp, Kd: Kp = [64, 64]"
        in (study / "mine" / "metrics.md").read_text()
    )
    figures = sorted(f for f in os.listdir(study / "figures") if f.endswith(".png"))
    expected = 1 + len(load_scenario("paper-simulation").figures)
    assert "mine_errors.png" in figures and len(figures) == expected, figures
    assert "reproduce: 2 scenarios x 2 controllers on 2 processes" in out


@pytest.mark.parametrize(
    "ref, message",
    [
        ("no_such_module:SPEC", r"controller = 'no_such_module:SPEC': cannot import"),
        ("my_pd.py:NOPE", r"controller = 'my_pd.py:NOPE': my_pd.py has no 'NOPE'"),
        ("my_pd.py:TdePdGains", r"is a type, not a ControllerSpec \(it has no law"),
        ("missing.py:X", r"controller = 'missing.py:X': file '.*missing.py' does not exist"),
        (
            "tde-pd",
            r"controller = 'tde-pd' is unknown: choose one of cnftsm_sta, sm_sta, "
            r"nftsm_fast",
        ),
    ],
)
def test_bad_reference_is_one_line(outside, capsys, ref, message):
    code = main(
        ["simulate", "--scenario", "paper-simulation", "--controller", ref, "--duration", "0.1"]
    )
    assert code == 2
    import re

    assert re.search(message, error_line(capsys))
    assert sorted(os.listdir(outside)) == ["my_pd.py"]


def test_plugin_may_not_take_a_builtin_name(outside, capsys):
    (outside / "clash.py").write_text(
        "from drake_cable_arm.controllers import ControllerSpec, CONTROLLERS\n"
        "s = CONTROLLERS['sm_sta']\n"
        "FAKE = ControllerSpec(s.law, s.gains_type, s.presets, 'fake', name='cnftsm_sta')\n"
    )
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "paper-simulation",
                "--controller",
                "clash.py:FAKE",
                "--duration",
                "0.1",
            ]
        )
        == 2
    )
    assert "its name 'cnftsm_sta' is a built-in controller's" in error_line(capsys)


def test_plugin_gains_refused_by_field(outside, capsys):
    (outside / "g.yaml").write_text("Kp: [-1.0]\n")
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "paper-simulation",
                "--controller",
                "my_pd.py:TDE_PD",
                "--gains",
                "g.yaml",
                "--duration",
                "0.1",
            ]
        )
        == 2
    )
    line = error_line(capsys)
    assert "gains file 'g.yaml': Kp[0] = -1 is outside the allowed range (0, inf)" in line
    assert not (outside / "runs").exists()


# --- entry points ---------------------------------------------------------------------------


@pytest.fixture
def installed(tmp_path, monkeypatch):
    """A distribution installed into a folder on sys.path: package ``pd_plugin`` and a
    dist-info whose entry_points.txt registers it in ``drake_cable_arm.controllers``."""
    site = tmp_path / "site"
    (site / "pd_plugin").mkdir(parents=True)
    shutil.copy(EXAMPLE, site / "pd_plugin" / "__init__.py")
    info = site / "pd_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: pd-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[drake_cable_arm.controllers]\npd = pd_plugin:TDE_PD\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", str(site))  # for spawned workers and subprocesses
    return site


def test_entry_point_registers_the_controller(installed, tmp_path, capsys):
    assert list(registered()) == ["cnftsm_sta", "sm_sta", "nftsm_fast", "pd"]
    assert controller_name("pd") == "pd" and controller_spec("pd").title.startswith("TDE + PD")
    assert main(["simulate", "--help"]) == 0
    assert (
        "pd          TDE + PD (example plug-in); presets: paper-simulation"
        in capsys.readouterr().out
    )
    out = tmp_path / "out"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "paper-experiment-1",
                "--controller",
                "pd",
                "--duration",
                "0.2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert saved_gains(out / "paper-experiment-1" / "pd.npz")["Mbar"] == [0.011, 0.012]


def test_plugin_through_a_campaign_on_two_workers(outside, capsys):
    """campaign with controllers [cnftsm_sta, my_pd.py:TDE_PD]: the spawned workers resolve
    the plug-in from its reference; its rows replay through simulate."""
    import pyarrow.parquet as pq

    (outside / "c.yaml").write_text(
        textwrap.dedent("""\
        scenario: paper-simulation
        set: {duration: 0.3, metrics.windows: [[0.0, 0.3], [0.1, 0.3]]}
        controllers: [cnftsm_sta, my_pd.py:TDE_PD]
        samples: 2
        seed: 5
        vary:
          plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
          gains.tde_pd.Kp: !Uniform {min: 50.0, max: 150.0}
    """)
    )
    assert main(["campaign", "c.yaml", "--out", "camp", "--workers", "2", "--no-figures"]) == 0
    rows = pq.read_table(outside / "camp" / "runs.parquet").to_pylist()
    pd_rows = [r for r in rows if r["controller"] != "cnftsm_sta"]
    assert len(rows) == 4 and len(pd_rows) == 2 and not any(r["diverged"] for r in rows)
    row = pd_rows[1]
    sample = outside / "camp" / "samples" / f"{row['sample']}.yaml"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(sample),
                "--controller",
                "my_pd.py:TDE_PD",
                "--out",
                "replay",
            ]
        )
        == 0
    )
    scenario = load_scenario(str(sample))
    with np.load(outside / "replay" / scenario.name / "tde_pd.npz") as data:
        e = np.degrees(data["q_ref"] - data["q"])
        assert (
            saved_gains(outside / "replay" / scenario.name / "tde_pd.npz")["Kp"][0]
            == row["gains.tde_pd.Kp"]
        )
    assert_allclose(
        np.sqrt(np.mean(e**2, axis=0)), [row["rmse_deg_w0_j1"], row["rmse_deg_w0_j2"]], rtol=1e-12
    )
