"""The kept plug-in API: ``drake_cable_arm.plugins`` holds everything a plug-in imports, and
the import paths of release 0.2 (``controllers.tde``) keep working with a DeprecationWarning
that names the new path.

Two plug-ins under tests/data, one written against the 0.2 paths (TDE + PI sliding, one
integral) and one against the public module (TDE + continuous SM), each run through
``simulate``, a two-sample ``campaign`` (read back with ``pandas.read_parquet``, as
docs/campaigns.md does) and a four-run ``tune``. The old one's ``simulate`` runs as a user runs
it, in a fresh interpreter (what its warnings look like on the command line is under test);
every other command through ``cli.main`` in this process (``conftest.run_in_process``: the
warnings it lets through on its stderr, each plug-in file loaded anew as in a fresh
interpreter; any other warning is an error).

These tests guard against a name a plug-in needs that leaves the public module, an old path
that breaks or warns without naming its replacement (or whose warning the command line hides),
and a plug-in that runs in one command but not another.
"""

import importlib
import math
import re
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from numpy.testing import assert_allclose

import drake_cable_arm.controllers.tde as tde
from conftest import run_in_process, run_subprocess
from drake_cable_arm import plugins
from drake_cable_arm.cli import main

DATA = Path(__file__).resolve().parent / "data"
DOCS = Path(__file__).resolve().parents[1] / "docs"
OLD = f"{DATA / 'plugin_v02.py'}:PI_SLIDING"
NEW = f"{DATA / 'plugin_public.py'}:CONTINUOUS_SM"
# name, reference, a gain the campaign varies and the tune searches, its range
PLUGINS = {
    "pi_sliding": (OLD, "K", (5.0, 20.0)),
    "continuous_sm": (NEW, "k2", (6.0, 24.0)),
}
MOVED = ["NON_NEGATIVE", "POSITIVE", "ControlLaw", "joint_gains", "validated_gains"]
DURATION = 0.3


def deprecation(name):
    return (
        rf"drake_cable_arm\.controllers\.tde\.{name} is deprecated: import it from "
        rf"drake_cable_arm\.plugins \(from drake_cable_arm\.plugins import {name}\)"
    )


@pytest.mark.parametrize("name", MOVED)
def test_an_old_path_warns_naming_the_new_one_and_gives_the_same_object(name):
    with pytest.warns(DeprecationWarning, match=deprecation(name)) as caught:
        exec(f"from drake_cable_arm.controllers.tde import {name} as old", namespace := {})
    assert namespace["old"] is getattr(plugins, name)
    assert len(caught) == 1 and caught[0].filename == "<string>"  # the importing line's
    with pytest.warns(DeprecationWarning, match=deprecation(name)):
        assert getattr(tde, name) is getattr(plugins, name)


def test_the_public_module_imports_every_name_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        namespace = {}
        exec("from drake_cable_arm.plugins import *", namespace)
    assert set(plugins.__all__) <= set(namespace)
    assert {"ControllerSpec", "ControlLaw", "validated_gains", "POSITIVE", "NON_NEGATIVE"} <= set(
        plugins.__all__
    )
    with pytest.raises(AttributeError, match="has no attribute 'tde_nothing'"):
        tde.tde_nothing  # noqa: B018 - an unknown name is still an AttributeError


def test_the_laws_against_their_equations_and_the_integral_convention():
    """The 0.2 law's integral: given z_k-1 it returns z_k = z_k-1 + h s_k and uses z_k; the
    public one has none. Hand-computed at one sample, on one joint's gains (joint_gains)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # its warnings: the tests above
        old = plugins.controller_spec(OLD)
    new = plugins.controller_spec(NEW)
    e, e_d, qr_dd, h, z_prev = 0.01, -0.02, 0.5, 1e-3, 0.003
    g = plugins.joint_gains(old.gains_type(Ki=[5.0, 7.0]).validated(2), 1)
    assert (g.lam, g.K, g.Ki) == (10.0, 10.0, 7.0)
    s = -0.02 + 10.0 * 0.01
    u, s_out, z = old.law.law(g, e, e_d, qr_dd, (z_prev,), h)
    assert_allclose([s_out, z[0]], [s, z_prev + h * s], rtol=1e-15)
    assert_allclose(u, 0.5 + 10.0 * -0.02 + 10.0 * s + 7.0 * (z_prev + h * s), rtol=1e-15)
    g = plugins.joint_gains(new.gains_type().validated(2), 0)
    u, s_out, z = new.law.law(g, e, e_d, qr_dd, (), h)
    s = -0.02 + 8.0 * 0.01
    assert z == () and s_out == pytest.approx(s, rel=1e-15)
    assert u == pytest.approx(0.5 + 8.0 * -0.02 + 2.0 * math.sqrt(s) + 12.0 * s, rel=1e-15)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """For each plug-in, in a folder of its own: simulate, campaign and tune (the 0.2 one's
    simulate in a fresh interpreter, the rest in this process); {name: (folder, {command:
    what it returned, printed and wrote})}."""
    out = {}
    for name, (ref, gain, (low, high)) in PLUGINS.items():
        fresh = run_subprocess if name == "pi_sliding" else run_in_process
        work = tmp_path_factory.mktemp(name)
        (work / "campaign.yaml").write_text(
            textwrap.dedent(f"""\
            scenario: paper-simulation
            set: {{duration: {DURATION}, metrics.windows: [[0.0, {DURATION}]]}}
            controllers: [cnftsm_sta, '{ref}']
            samples: 2
            seed: 3
            vary:
              gains.{name}.{gain}: !Uniform {{min: {low}, max: {high}}}
            """)
        )
        (work / "tune.yaml").write_text(
            textwrap.dedent(f"""\
            scenario: paper-simulation
            set: {{duration: {DURATION}, metrics.windows: [[0.0, {DURATION}]]}}
            controller: '{ref}'
            start: paper-simulation
            search: {{{gain}: [{low}, {high}]}}
            objective: {{rmse: 1.0}}
            budget: 4
            popsize: 3
            seed: 1
            """)
        )
        done = {
            "simulate": fresh(
                "simulate",
                "--scenario",
                "paper-simulation",
                "--controller",
                ref,
                "--duration",
                DURATION,
                "--out",
                "runs",
                cwd=work,
            ),
            "campaign": run_in_process(
                "campaign",
                "campaign.yaml",
                "--out",
                "camp",
                "--workers",
                "1",
                "--no-figures",
                cwd=work,
            ),
            "tune": run_in_process(
                "tune", "tune.yaml", "--out", "tuned", "--workers", "1", "--no-figures", cwd=work
            ),
        }
        out[name] = work, done
    return out


@pytest.mark.parametrize("name", PLUGINS)
def test_each_command_runs_the_plugin(runs, name):
    work, done = runs[name]
    for command, proc in done.items():
        assert proc.returncode == 0, (command, proc.stderr)
    # simulate: the log of the run, which tracks the reference
    with np.load(work / "runs" / "paper-simulation" / f"{name}.npz") as log:
        e = np.degrees(np.abs(log["q_ref"] - log["q"]))
    # measured: the start-up transient peaks at 0.238 / 0.179 deg (either joint) and is down
    # to 0.092 / 0.041 deg at 0.3 s; bounds at twice that
    peak, final = {"pi_sliding": (0.48, 0.19), "continuous_sm": (0.36, 0.083)}[name]
    assert e.max() < peak and e[-1].max() < final
    # campaign: two samples of each controller, none diverged, the varied gain inside its range
    rows = pd.read_parquet(work / "camp" / "runs.parquet")
    mine = rows[rows["controller"] == PLUGINS[name][0]]
    assert len(rows) == 4 and len(mine) == 2 and not rows["diverged"].any()
    low, high = PLUGINS[name][2]
    assert mine[f"gains.{name}.{PLUGINS[name][1]}"].between(low, high).all()
    # tune: four runs (the start and one generation of three), best gains inside the range
    evaluations = pd.read_parquet(work / "tuned" / "evaluations.parquet")
    assert len(evaluations) == 4 and np.isfinite(evaluations["objective"]).all()
    best = yaml.safe_load((work / "tuned" / "best_gains.yaml").read_text())
    assert all(low <= v <= high for v in np.atleast_1d(best[PLUGINS[name][1]]))


def test_the_command_line_shows_the_old_paths_warnings_and_no_other(runs):
    """Each command that loads the 0.2 plug-in prints one DeprecationWarning per moved name it
    imports, naming the new path (simulate in a fresh interpreter; campaign and tune in this
    process, which loads the file anew for each); the public-module plug-in prints none."""
    for proc in runs["pi_sliding"][1].values():
        lines = [line for line in proc.stderr.splitlines() if "DeprecationWarning" in line]
        for name in ("NON_NEGATIVE", "POSITIVE", "ControlLaw", "validated_gains"):
            assert sum(bool(re.search(deprecation(name), line)) for line in lines) == 1, lines
        assert len(lines) == 4 and all("plugin_v02.py:15:" in line for line in lines), lines
    for proc in runs["continuous_sm"][1].values():
        assert "Warning" not in proc.stderr, proc.stderr


def python_block(page, marker):
    """The one ```python block of docs/``page`` that holds ``marker``."""
    text = (DOCS / page).read_text(encoding="utf-8")
    blocks = [b for b in re.findall(r"^```python\n(.*?)^```$", text, re.M | re.S) if marker in b]
    assert len(blocks) == 1, f"{page}: {len(blocks)} python blocks hold {marker!r}"
    return blocks[0]


def test_the_contracts_example_keeps_it_and_runs(tmp_path, monkeypatch, capsys):
    """docs/controllers.md's complete plug-in, saved as the page says: its law against the
    contract over two samples (the integral it returns is z_k = z_k-1 + h e_k, and u uses
    it), then the documented simulate command, whose RMSE is the page's."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_pid.py").write_text(python_block("controllers.md", '"""my_pid.py'))
    spec = plugins.controller_spec("my_pid.py:TDE_PID")
    assert spec.law.num_integrals == 1
    g = plugins.joint_gains(spec.gains_type().validated(2), 1)
    z, h = (0.0,), 1e-3
    for e, e_d, qr_dd in ((0.01, -0.02, 0.5), (0.012, -0.01, 0.4)):
        z_k = z[0] + h * e
        u, s, z = spec.law.law(g, e, e_d, qr_dd, z, h)
        assert z == (pytest.approx(z_k, rel=1e-15),)
        assert u == pytest.approx(qr_dd + 20.0 * e_d + 100.0 * e + 50.0 * z_k, rel=1e-15)
        assert s == pytest.approx(e_d + 5.0 * e, rel=1e-15)
    assert z[0] == pytest.approx(h * (0.01 + 0.012), rel=1e-15)
    argv = "simulate --scenario paper-simulation --controller my_pid.py:TDE_PID --duration 2"
    assert argv in (DOCS / "controllers.md").read_text(encoding="utf-8")
    assert main(argv.split() + ["--out", "runs"]) == 0
    capsys.readouterr()
    folder = tmp_path / "runs" / "paper-simulation"
    with np.load(folder / "tde_pid.npz") as log:
        late = log["t"] >= 1.0 - 1e-9
        rmse = np.sqrt(np.mean(np.degrees(log["q_ref"] - log["q"])[late] ** 2, axis=0))
    table = pd.read_csv(folder / "tde_pid.metrics.csv")
    assert_allclose(table["rmse_deg_1-2s"], rmse, rtol=1e-9)
    stated = f"within {rmse[0]:.3f} / {rmse[1]:.3f} deg RMSE over 1-2 s"
    assert stated in " ".join((DOCS / "controllers.md").read_text(encoding="utf-8").split())


def test_the_campaign_pages_pandas_snippet_on_a_real_campaign(runs, capsys):
    """docs/campaigns.md's analysis snippet, pointed at the public plug-in's campaign: it
    reads the folder with pandas.read_parquet and gives the paired table that the rows read
    by pyarrow give."""
    import pyarrow.parquet as pq

    from drake_cable_arm.reporting.statistics import paired_comparisons

    folder = runs["continuous_sm"][0] / "camp" / "runs.parquet"
    code = python_block("campaigns.md", "pd.read_parquet")
    assert '"runs/robustness/runs.parquet"' in code
    namespace = {}
    exec(code.replace('"runs/robustness/runs.parquet"', repr(str(folder))), namespace)
    printed = capsys.readouterr().out
    rows = pq.read_table(folder).to_pylist()
    expected = paired_comparisons(rows, ["rmse_deg_w0_j1"], seed=7)
    assert len(expected) == 1 and expected[0]["n"] == 2
    assert namespace["table"] == expected
    for controller in ("cnftsm_sta", NEW):
        median = np.median([r["rmse_deg_w0_j1"] for r in rows if r["controller"] == controller])
        assert f"{median:.6f}"[:7] in printed, printed


def test_dir_of_the_package_lists_its_public_names_before_any_is_imported():
    """In a fresh interpreter (the package imports its names lazily): dir() lists every name
    of __all__ and the public modules, each of which then resolves; nothing private."""
    code = (
        "import sys, drake_cable_arm as d\n"
        "names = dir(d)\n"
        "print(' '.join(names))\n"
        "print(' '.join(d.__all__))\n"
        "print('drake_cable_arm.loop' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    listed, public, loaded = proc.stdout.splitlines()
    listed, public = listed.split(), public.split()
    assert loaded == "False"  # dir() imported nothing
    assert set(public) <= set(listed) and listed == sorted(listed)
    for name in ("BuildClosedLoop", "MakeClosedLoop", "ControllerSpec", "load_scenario"):
        assert name in public
    assert {"plugins", "controllers", "scenario", "loop", "studies"} <= set(listed)
    assert not {"version", "PackageNotFoundError", "importlib", "_PUBLIC"} & set(listed)
    import drake_cable_arm

    for name in listed:  # each resolves: a public name, or a module imported when asked for
        if not name.startswith("__") and name not in public:
            assert getattr(drake_cable_arm, name) is importlib.import_module(
                f"drake_cable_arm.{name}"
            )
    assert drake_cable_arm.BuildClosedLoop.__module__ == "drake_cable_arm.loop.closed_loop"


def test_the_docs_table_lists_exactly_the_public_names():
    text = (DOCS / "controllers.md").read_text(encoding="utf-8")
    table = text.split("### The plug-in API")[1].split("**Policy.**")[0]
    names = set()
    for row in table.splitlines():
        if row.startswith("| `"):
            first = row.split(" | ")[0]
            names |= {re.sub(r"\(.*", "", n) for n in re.findall(r"`([^`]+)`", first)}
    assert names == set(plugins.__all__)
