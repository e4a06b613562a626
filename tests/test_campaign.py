"""Campaigns end to end on short runs (0.5 s simulated, 2-6 samples).

These tests guard against rows that depend on the worker count or on ``samples`` (common
random numbers broken), a samples/<i>.yaml that does not replay its row, a resumed campaign
that duplicates or loses rows, a Dask path that differs from the pool, and bad campaign files
that run anyway or fail with a traceback instead of one line naming the path.
"""

import copy
import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.reporting.metrics import clip_windows, compute_metrics
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.studies import driver
from drake_cable_arm.studies import evaluate as engine
from drake_cable_arm.studies.campaign import (
    load_campaign,
    make_sample,
    run_campaign,
    sample_seed,
)
from drake_cable_arm.studies.campaign.spec import campaign_from_data
from drake_cable_arm.studies.evaluate import evaluate, scenario_text
from held import HELD_REF, holders, holding_env
from waiting import Lines, running, wait_for

SPEC = """\
scenario: paper-experiment-1
set: {duration: 0.5, metrics.windows: [[0.25, 0.5]]}
controllers: [cnftsm_sta, sm_sta]
samples: SAMPLES
seed: 3
vary:
  plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
  plant.motor.Ks: !UniformVector {min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}
  plant.friction.Fc: !GaussianVector {mean: [0.3, 0.2], stddev: [0.01, 0.01]}
GRID"""

TIMES = ("wall_time", "build_time")


def write_spec(folder, samples=2, grid="", extra=""):
    path = Path(folder) / f"spec-{samples}-{abs(hash(grid + extra))}.yaml"
    path.write_text(SPEC.replace("SAMPLES", str(samples)).replace("GRID", grid) + extra)
    return str(path)


def without_times(rows):
    """The rows without their wall times, NaN as "nan" (so that == compares them)."""
    return [
        {
            k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in r.items()
            if k not in TIMES
        }
        for r in rows
    ]


def quiet(*args, **kwargs):
    pass


def test_rows_identical_on_one_and_two_workers(tmp_path):
    spec = load_campaign(write_spec(tmp_path, samples=2))
    one = run_campaign(spec, str(tmp_path / "w1"), workers=1, log=quiet, figures=False)
    two = run_campaign(spec, str(tmp_path / "w2"), workers=2, log=quiet, figures=False)
    assert len(one) == 4
    assert without_times(one) == without_times(two)
    table = pq.read_table(tmp_path / "w2" / "runs.parquet")
    assert table.num_rows == 4
    for name in (
        "sample",
        "controller",
        "diverged",
        "diverged_at",
        "plant.payload_mass",
        "plant.motor.Ks[0]",
        "plant.motor.Ks[1]",
        "plant.friction.Fc[1]",
        "rmse_deg_w0_j1",
        "max_deg_w0_j2",
        "wall_time",
    ):
        assert name in table.column_names
    assert sorted(os.listdir(tmp_path / "w1" / "samples")) == ["0.yaml", "1.yaml"]


def test_sample_draws_do_not_depend_on_samples(tmp_path):
    small = load_campaign(write_spec(tmp_path, samples=2))
    large = load_campaign(write_spec(tmp_path, samples=6))
    for i in range(2):
        a, b = make_sample(small, i), make_sample(large, i)
        assert a.values == b.values
        assert scenario_text(a.scenario) == scenario_text(b.scenario)
    assert make_sample(large, 2).values != make_sample(large, 1).values
    # The run's own seed (sensor noise) is the draw's: common to controllers and grid points.
    assert make_sample(large, 1).scenario.seed == sample_seed(3, 1) != sample_seed(3, 0)
    # With a grid, draw i is sample i * G + g at every grid point g: the same values.
    grid = "grid:\n  sensor.velocity_cutoff_hz: [null, 20.0]\n"
    gridded = load_campaign(write_spec(tmp_path, samples=3, grid=grid))
    assert gridded.num_samples == 6
    s2, s3 = make_sample(gridded, 2), make_sample(gridded, 3)
    assert (s2.draw, s2.grid_point, s3.draw, s3.grid_point) == (1, 0, 1, 1)
    assert s2.scenario.sensor.velocity_cutoff_hz is None
    assert s3.scenario.sensor.velocity_cutoff_hz == 20.0
    assert (
        {k: v for k, v in s2.values.items() if not k.startswith("sensor")}
        == {k: v for k, v in s3.values.items() if not k.startswith("sensor")}
        == make_sample(small, 1).values
    )


def test_replaying_a_sample_file_gives_the_row(tmp_path):
    spec = load_campaign(write_spec(tmp_path, samples=2))
    rows = run_campaign(spec, str(tmp_path / "c"), workers=1, log=quiet, figures=False)
    row = next(r for r in rows if r["sample"] == 1 and r["controller"] == "sm_sta")
    sample_file = tmp_path / "c" / "samples" / "1.yaml"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(sample_file),
                "--controller",
                "sm_sta",
                "--out",
                str(tmp_path / "replay"),
            ]
        )
        == 0
    )
    scenario = load_scenario(str(sample_file))
    assert scenario.plant.payload_mass == row["plant.payload_mass"]
    assert scenario.seed == row["seed"] == sample_seed(3, 1)
    logs = dict(np.load(tmp_path / "replay" / scenario.name / "sm_sta.npz"))
    m = compute_metrics(
        "sm_sta", logs, scenario.metrics, clip_windows(scenario.metrics.windows, scenario.duration)
    )
    assert m.rmse_deg[0].tolist() == [row["rmse_deg_w0_j1"], row["rmse_deg_w0_j2"]]
    assert m.max_deg[0].tolist() == [row["max_deg_w0_j1"], row["max_deg_w0_j2"]]
    assert m.tau_tv.tolist() == [row["tau_tv_j1"], row["tau_tv_j2"]]


def test_interrupted_campaign_resumes_to_the_same_table(tmp_path, monkeypatch):
    spec = load_campaign(write_spec(tmp_path, samples=3))
    whole = run_campaign(spec, str(tmp_path / "whole"), workers=1, log=quiet, figures=False)

    # Stop after the 4th of 6 runs as SIGINT would (a KeyboardInterrupt inside map), with a
    # part written every 2 rows: the finished rows are kept, nothing partial is.
    monkeypatch.setattr(driver, "BATCH_ROWS", 2)
    real = engine.evaluate_task
    calls = []

    def stopping(task):
        calls.append(task.sample)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(engine, "evaluate_task", stopping)
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(spec, str(out), workers=1, log=quiet, figures=False)
    kept = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(kept) == 4
    assert not [n for n in os.listdir(out / "runs.parquet") if n.startswith(".")]

    monkeypatch.setattr(engine, "evaluate_task", real)
    calls.clear()
    resumed = run_campaign(spec, str(out), workers=1, log=quiet, figures=False)
    table = pq.read_table(out / "runs.parquet").to_pylist()
    keys = [(r["sample"], r["controller"]) for r in table]
    assert len(keys) == len(set(keys)) == 6
    assert without_times(resumed) == without_times(whole) == without_times(table)


def test_gains_are_varied_per_controller_and_replay(tmp_path):
    extra = "  gains.cnftsm_sta.k4: !Uniform {min: 1.0, max: 6.0}\n"
    spec = load_campaign(write_spec(tmp_path, samples=2, grid=extra))
    rows = run_campaign(spec, str(tmp_path / "c"), workers=1, log=quiet, figures=False)
    row = next(r for r in rows if r["sample"] == 1 and r["controller"] == "cnftsm_sta")
    k4 = row["gains.cnftsm_sta.k4"]
    assert 1.0 < k4 < 6.0
    scenario = load_scenario(str(tmp_path / "c" / "samples" / "1.yaml"))
    assert scenario.gains["cnftsm_sta"]["k4"] == [k4]
    assert scenario.gains["cnftsm_sta"]["k1"] == [1.2]  # the rest: the experiment preset
    assert scenario.gains["sm_sta"]["k1"] == [1.2]
    again = evaluate(scenario_text(scenario), "cnftsm_sta", None, 1)
    assert again["rmse_deg_w0_j1"] == row["rmse_deg_w0_j1"]
    # The same run from the preset with k4 given as a gains mapping.
    base = load_scenario("paper-experiment-1")
    base.plant = scenario.plant
    base.duration, base.metrics.windows = scenario.duration, scenario.metrics.windows
    direct = evaluate(scenario_text(base), "cnftsm_sta", {"k4": [k4]}, 1)
    assert direct["rmse_deg_w0_j1"] == row["rmse_deg_w0_j1"]


def test_different_campaign_into_the_same_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "c"
    a = write_spec(tmp_path, samples=1)
    assert main(["campaign", a, "--out", str(out), "--workers", "1", "--no-figures"]) == 0
    b = write_spec(tmp_path, samples=2)
    capsys.readouterr()
    assert main(["campaign", b, "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a different campaign" in err[0]
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["campaign", a, "--out", str(tmp_path / "other"), "--workers", "1"]) == 2
    assert "not empty" in capsys.readouterr().err


def test_a_diverging_run_is_a_row(tmp_path):
    scenario = load_scenario("paper-simulation")
    scenario.duration = 0.8
    scenario.metrics.windows = [[0.0, 0.8]]
    # Mbar = 0.12 against a motor inertia J = 0.05 breaks the TDE's 0 < Mbar < 2 J: |e| passes
    # 2 pi rad after about a quarter of a second (test_cli's diverging scenario).
    scenario.plant.motor.J = [0.05, 0.05]
    row = evaluate(scenario_text(scenario), "cnftsm_sta", {"Mbar": [0.12]}, 9)
    assert row["diverged"] is True and row["sample"] == 9
    assert 0.0 < row["diverged_at"] < 0.8
    assert math.isnan(row["rmse_deg_w0_j1"])


def test_dask_local_cluster_gives_the_pool_rows(tmp_path):
    from distributed import LocalCluster

    spec = load_campaign(write_spec(tmp_path, samples=1))
    pool = run_campaign(spec, str(tmp_path / "pool"), workers=1, log=quiet, figures=False)
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        dask = run_campaign(
            spec,
            str(tmp_path / "dask"),
            scheduler=cluster.scheduler_address,
            log=quiet,
            figures=False,
        )
    assert len(dask) == 2
    assert without_times(dask) == without_times(pool)


BAD = {
    "unknown path": (
        "vary:\n  plant.motor.Kss: !Uniform {min: 1.0, max: 2.0}\n",
        "vary.plant.motor.Kss: plant.motor.Kss is not a scenario field",
    ),
    "wrong size": (
        "vary:\n  plant.motor.J: !UniformVector {min: [0.1, 0.1, 0.1], max: [0.2, 0.2, 0.2]}\n",
        "sample 0 (draw 0): plant.motor.",
    ),
    "vector into a number": (
        "vary:\n  plant.payload_mass: !UniformVector {min: [0.1, 0.1], max: [0.2, 0.2]}\n",
        "vary.plant.payload_mass: a ...Vector distribution (2 values) cannot fill",
    ),
    "grid over vary": (
        "vary:\n  plant.motor.Ks: !UniformVector {min: [1.0e4, 1.0e4], max: [2.0e4, 2.0e4]}\n"
        "grid:\n  plant.motor.Ks[0]: [1.5e4, 2.5e4]\n",
        "vary.plant.motor.Ks overlaps grid.plant.motor.Ks[0]",
    ),
    "min >= max": (
        "vary:\n  plant.payload_mass: !Uniform {min: 0.9, max: 0.5}\n",
        "vary.plant.payload_mass: !Uniform min = 0.9 must be < max = 0.5",
    ),
    "max missing": (
        "vary:\n  plant.payload_mass: !Uniform {min: 0.9}\n",
        "vary.plant.payload_mass: !Uniform needs 'max'",
    ),
    "draw out of range": (
        "vary:\n  plant.friction.Fc: !GaussianVector {mean: [-0.5, 0.2], stddev: [0.01, 0.01]}\n",
        "sample 0 (draw 0): plant.friction.Fc[0] = ",
    ),
    "bad set value": (
        "set: {sensor.velocity_cutoff_hz: fast}\n",
        "set.sensor.velocity_cutoff_hz = 'fast' must be a number",
    ),
    "bad grid value": (
        "grid:\n  period: [1.0e-3, null]\n",
        "grid.period[1] = null is not allowed",
    ),
    "unknown key": ("sample: 3\n", "sample is not a campaign key"),
    "gain draw out of range": (
        "vary:\n  gains.cnftsm_sta.k4: !Uniform {min: -2.0, max: -1.0}\n",
        "sample 0 (draw 0): gains.cnftsm_sta.k4[0] = -1.",
    ),
    "unknown gain": (
        "vary:\n  gains.sm_sta.k4: !Uniform {min: 1.0, max: 2.0}\n",
        "vary.gains.sm_sta.k4: gains.sm_sta.k4 is not a key",
    ),
    "unknown controller": ("controllers: [pid]\n", "controllers[0]: controller = 'pid'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_campaign_files_are_refused_by_path(tmp_path, capsys, case):
    text, expected = BAD[case]
    base = (
        "scenario: paper-experiment-1\nset: {duration: 0.5}\nsamples: 2\nseed: 1\n"
        if not text.startswith("set")
        else "scenario: paper-experiment-1\nsamples: 1\n"
    )
    path = tmp_path / "bad.yaml"
    path.write_text(base + text)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert expected in err[0], err[0]
    assert not out.exists() or not os.listdir(out)


def test_builtin_campaigns_load():
    robustness = load_campaign("robustness")
    assert robustness.samples >= 64 and len(robustness.controllers) == 3
    assert set(robustness.vary) >= {
        "plant.motor.J",
        "plant.motor.Ks",
        "plant.motor.Ds",
        "plant.friction.Fv",
        "plant.friction.Fc",
        "plant.payload_mass",
    }
    sensing = load_campaign("sensing")
    assert set(sensing.grid) == {"sensor.velocity_cutoff_hz", "sensor.encoder_resolution_deg"}
    for i in range(robustness.num_samples):
        make_sample(robustness, i)  # every draw within the fields' ranges
    assert campaign_from_data({"samples": 2}).num_samples == 2


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_campaign_and_its_workers(tmp_path, capsys, signum):
    """A real process on 2 workers: stopped after its first rows, it exits within seconds
    with 128 + signum (130 for SIGINT), no worker left and no partial file; the re-run
    completes the table. Its controllers are sm_sta and the HELD plug-in
    (tests/data/held_controller.py), whose runs hold in the workers: the signal comes once
    both workers hold, so the work under way at the signal does not depend on the machine's
    speed."""
    spec = tmp_path / "held.yaml"
    spec.write_text(
        Path(write_spec(tmp_path, samples=2))
        .read_text()
        .replace("controllers: [cnftsm_sta, sm_sta]", f"controllers: [sm_sta, '{HELD_REF}']")
    )
    out, held = tmp_path / "c", tmp_path / "held"
    cmd = [
        sys.executable,
        "-m",
        "drake_cable_arm",
        "campaign",
        spec,
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-figures",
    ]
    with subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=holding_env(held)
    ) as proc:  # closes its pipe on the way out
        progress = Lines(proc.stderr)
        try:
            progress.wait_for(lambda line: line.startswith("[1/4] "), "the first row")
            # A worker that takes a HELD run holds: both do, once each took one.
            workers = wait_for(lambda: len(holders(held)) == 2 and holders(held), "two HELD runs")
            proc.send_signal(signum)
            proc.wait(timeout=15)
        finally:
            if proc.poll() is None:
                proc.kill()
        stderr = progress.text()
    assert proc.returncode in (130, 128 + signum), stderr
    wait_for(lambda: not [p for p in workers if running(p)], "the end of both workers")
    names = [p.name for p in Path(out).rglob("*")]
    assert not [n for n in names if n.startswith(".tmp")], names
    # The sm_sta rows finished before the signal (one at least was printed) are kept; no
    # HELD row is.
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert 1 <= len(table) <= 2 and {r["controller"] for r in table} == {"sm_sta"}
    # The same command again (in this process, on one worker) completes the table.
    assert main(["campaign", str(spec), "--out", str(out), "--workers", "1", "--no-figures"]) == 0
    assert "resuming" in capsys.readouterr().out
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert len({(r["sample"], r["controller"]) for r in table}) == len(table) == 4


def test_dotted_paths_read_and_write_scenario_fields():
    from drake_cable_arm.studies.campaign import get_path, set_path, with_values

    s = load_scenario("paper-experiment-1")
    assert get_path(s, "plant.motor.Ks[1]") == 1.0e4
    assert get_path(s, "simulator.max_step_size") == 2.5e-4
    t = with_values(
        s,
        {
            "plant.motor.Ks[1]": 9000,
            "metrics.windows[0]": [5, 10],
            "sensor.velocity_cutoff_hz": 20,
            "plant.payload_mass": 0.25,
        },
    )
    assert t.plant.motor.Ks == [2.0e4, 9000.0] and isinstance(t.plant.motor.Ks[1], float)
    assert t.metrics.windows == [[5.0, 10.0]]
    assert t.sensor.velocity_cutoff_hz == 20.0 and t.plant.payload_mass == 0.25
    assert s.plant.motor.Ks == [2.0e4, 1.0e4]  # the original is untouched
    set_path(t, "sensor.velocity_cutoff_hz", None)  # optional: null allowed
    # A path loads like the same value in a file: any list length, a scalar for every joint.
    set_path(t, "plant.motor.Ks", 3.0e4)
    set_path(t, "metrics.windows", [[0.5, 2.0]])
    assert t.plant.motor.Ks == [3.0e4] and t.metrics.windows == [[0.5, 2.0]]
    set_path(t, "plant.motor.Ks", [1.0, 2.0, 3.0])
    assert t.plant.motor.Ks == [1.0, 2.0, 3.0]
    assert t.sensor.velocity_cutoff_hz is None
    for path, value, message in [
        ("plant.motor.Ks[2]", 1.0, "index [2] is outside plant.motor.Ks, which has 2"),
        ("duration", None, "duration = null is not allowed"),
        ("plant.motor", 1.0, "plant.motor is a group of fields"),
        ("plant.payload_mass[0]", 1.0, "plant.payload_mass is not a list"),
    ]:
        with pytest.raises(ValueError, match=re.escape(message)):
            set_path(copy.deepcopy(s), path, value, "vary")


def test_rows_carry_the_verdict_and_a_part_written_before_verdicts_is_refused(tmp_path, capsys):
    """Every row has its verdict (reporting.stability); a stored part that lacks the verdict
    columns (a folder of an older version) is named, before anything runs: its rows cannot be
    judged, and a campaign's parts share one schema."""
    import pyarrow as pa

    out = tmp_path / "c"
    spec = write_spec(tmp_path, samples=1)
    assert main(["campaign", spec, "--out", str(out), "--workers", "1", "--no-figures"]) == 0
    (part,) = (out / "runs.parquet").glob("part-*.parquet")
    table = pq.read_table(part)
    rows = table.to_pylist()
    assert [r["verdict"] for r in rows] == ["bounded", "bounded"]
    assert all(r["verdict_evidence"].startswith("bounded: peak |e| ") for r in rows)
    old = [n for n in table.schema.names if not n.startswith("verdict")]
    pq.write_table(
        pa.Table.from_pylist(table.select(old).to_pylist()).replace_schema_metadata(
            table.schema.metadata
        ),
        part,
    )
    capsys.readouterr()
    assert main(["campaign", spec, "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"drake-cable-arm: error: --out {str(out)!r}: runs.parquet/{part.name} lacks the "
        "columns verdict, verdicts, verdict_evidence: remove it and run again to redo its "
        "records"
    ]
