"""The statistics of many-run answers: seeded bootstrap intervals, paired Wilcoxon tests, Holm.

These tests guard against intervals that change from run to run or with the order they are
computed in, a paired.csv that is not scipy's test on the stored rows, a Holm adjustment or
verdict that a hand computation contradicts, and a diverged run that silently drops out of a
comparison instead of ranking worst."""

import csv
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from numpy.testing import assert_allclose
from scipy.stats import wilcoxon

from drake_cable_arm.reporting.statistics import (
    bootstrap_ci,
    describe,
    holm,
    paired_comparisons,
)
from drake_cable_arm.studies.campaign import load_campaign, run_campaign


def test_the_bootstrap_is_reproducible_by_seed_and_covers_the_estimate():
    x = np.random.default_rng(5).lognormal(size=40)
    a, b = describe(x, seed=11), describe(list(x), seed=11)
    assert a == b  # same seed, same bits
    other = describe(x, seed=12)
    assert other["mean_ci_low"] != a["mean_ci_low"]  # the seed is used
    assert a["n"] == 40 and a["median"] == np.median(x) and a["mean"] == np.mean(x)
    assert a["median_ci_low"] < a["median"] < a["median_ci_high"]
    assert a["mean_ci_low"] < a["mean"] < a["mean_ci_high"]
    assert a["worst"] == x.max() and a["p5"] == np.percentile(x, 5)
    # The percentile interval, recomputed by hand from the same resamples.
    rng = np.random.default_rng(11)
    idx = rng.integers(0, 40, size=(2000, 40))
    medians = np.median(x[idx], axis=1)
    assert_allclose(
        bootstrap_ci(x, np.median, 11), np.percentile(medians, [2.5, 97.5]), rtol=0, atol=0
    )
    # The 95 % interval of the mean of a normal sample covers the true mean about 95 % of
    # the time (200 samples of 30: between 180 and 198 covers).
    rng = np.random.default_rng(3)
    covers = sum(
        lo <= 0.0 <= hi
        for lo, hi in (bootstrap_ci(rng.normal(size=30), np.mean, s) for s in range(200))
    )
    assert 176 <= covers <= 199


def test_one_value_has_no_interval_and_nan_is_not_a_value():
    one = describe([1.21], seed=1)
    assert one["n"] == 1 and one["median"] == 1.21
    assert math.isnan(one["median_ci_low"]) and math.isnan(one["mean_ci_high"])
    some = describe([1.0, None, math.nan, 3.0], seed=1, diverged=2)
    assert some["n"] == 2 and some["diverged"] == 2 and some["median"] == 2.0


def test_holm_on_a_constructed_case():
    # Sorted: 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06), 0.04 (x1, running max 0.06).
    assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02], rtol=1e-12)
    assert_allclose(holm([0.5, 0.9]), [1.0, 1.0])  # capped at 1
    out = holm([0.01, math.nan, 0.02])  # NaN (no test) is not counted: m = 2
    assert math.isnan(out[1])
    assert_allclose([out[0], out[2]], [0.02, 0.02], rtol=1e-12)


def _rows(values):
    """Run rows of {controller: [value per sample]} (None: diverged)."""
    out = []
    for c, xs in values.items():
        for i, x in enumerate(xs):
            out.append({"controller": c, "sample": i, "diverged": x is None, "m": x})
    return out


def test_verdicts_on_a_constructed_case():
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 2.0, size=20)
    values = {
        "a": list(base),
        "b": list(base + 0.3 + rng.uniform(-0.05, 0.05, size=20)),  # b worse, every sample
        "c": list(base + rng.normal(0.0, 0.2, size=20)),  # no systematic difference
    }
    table = {(r["a"], r["b"]): r for r in paired_comparisons(_rows(values), ["m"], seed=1)}
    assert list(table) == [("a", "b"), ("a", "c"), ("b", "c")]
    ab, ac, bc = table[("a", "b")], table[("a", "c")], table[("b", "c")]
    assert ab["verdict"] == "a" and ab["median_diff"] < 0 and ab["ci_high"] < 0
    assert_allclose(ab["p_value"], wilcoxon(values["a"], values["b"]).pvalue, rtol=1e-12)
    assert ac["verdict"] == "none" and ac["p_holm"] >= 0.05
    assert bc["verdict"] == "c"
    ps = [ab["p_value"], ac["p_value"], bc["p_value"]]
    assert_allclose([ab["p_holm"], ac["p_holm"], bc["p_holm"]], holm(ps))


def test_a_diverged_run_ranks_worst():
    a = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7]
    b = [x + 0.5 for x in a]
    (plain,) = paired_comparisons(_rows({"a": a, "b": b}), ["m"], seed=1)
    # a diverges on sample 0: that sample now counts against a with the largest rank.
    (worse,) = paired_comparisons(_rows({"a": [None] + a[1:], "b": b}), ["m"], seed=1)
    assert worse["n"] == 8  # the diverged sample stays in the comparison
    d = np.array(a) - np.array(b)
    d[0] = np.inf
    assert_allclose(worse["p_value"], wilcoxon(d).pvalue)
    assert worse["p_value"] > plain["p_value"]
    # Both diverged on a sample: a tie (difference 0), dropped by the signed-rank test.
    (tie,) = paired_comparisons(_rows({"a": [None] + a[1:], "b": [None] + b[1:]}), ["m"], 1)
    assert_allclose(tie["p_value"], wilcoxon(np.array(a[1:]), np.array(b[1:])).pvalue)


# 0.25 s runs: the statistics of the stored rows are under test, not how long the runs are.
CAMPAIGN = """\
scenario: paper-experiment-1
set: {duration: 0.25, metrics.windows: [[0.125, 0.25]]}
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
samples: 7
seed: 3
vary:
  plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
  plant.friction.Fc: !UniformVector {min: [0.21, 0.14], max: [0.39, 0.26]}
"""


@pytest.mark.slow
def test_paired_csv_is_scipy_on_runs_parquet(tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text(CAMPAIGN)
    out = tmp_path / "out"
    # In this process and without figures: the statistics are under test, not the pool (rows
    # on one and two workers are equal: tests/test_campaign.py).
    campaign = load_campaign(str(spec))
    run_campaign(campaign, str(out), workers=1, figures=False, log=lambda *a, **k: None)
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    with open(out / "paired.csv") as f:
        paired = list(csv.DictReader(f))
    metrics = ["rmse_deg_w0_j1", "rmse_deg_w0_j2", "rmse_deg_w0_sum"]
    metrics += ["max_deg_w0_j1", "max_deg_w0_j2", "max_deg_w0_sum"]
    pairs = [("cnftsm_sta", "sm_sta"), ("cnftsm_sta", "nftsm_fast"), ("sm_sta", "nftsm_fast")]
    assert [(r["metric"], r["a"], r["b"]) for r in paired] == [
        (m, a, b) for m in metrics for a, b in pairs
    ]

    def column(c, m):
        mine = sorted((r for r in rows if r["controller"] == c), key=lambda r: r["sample"])
        if m.endswith("_sum"):
            return np.array([r[m[:-3] + "j1"] + r[m[:-3] + "j2"] for r in mine])
        return np.array([r[m] for r in mine])

    p = []
    for r in paired:
        a, b = column(r["a"], r["metric"]), column(r["b"], r["metric"])
        assert int(r["n"]) == 7
        assert_allclose(float(r["median_diff"]), np.median(a - b), rtol=1e-9)
        assert_allclose(float(r["p_value"]), wilcoxon(a, b).pvalue, rtol=1e-9)
        assert float(r["ci_low"]) <= float(r["median_diff"]) <= float(r["ci_high"])
        p.append(wilcoxon(a, b).pvalue)
    # Holm by hand over the 18 rows: sorted p times (m - rank), running maximum, capped at 1.
    order = np.argsort(p, kind="stable")
    expected, running = np.empty(len(p)), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        expected[i] = running
    assert_allclose([float(r["p_holm"]) for r in paired], expected, rtol=1e-9)
    for r, ph in zip(paired, expected):
        lower = r["a"] if float(r["median_diff"]) < 0 else r["b"]
        assert r["verdict"] == (lower if ph < 0.05 else "none")
    # summary.csv: n, median, worst of every controller and metric, from the same rows.
    with open(out / "summary.csv") as f:
        summary = list(csv.DictReader(f))
    for s in summary:
        x = column(s["controller"], s["metric"])
        assert int(s["n"]) == 7 and int(s["diverged"]) == 0
        assert_allclose(float(s["median"]), np.median(x), rtol=1e-9)
        assert_allclose(float(s["worst"]), x.max(), rtol=1e-9)
        assert float(s["median_ci_low"]) <= float(s["median"]) <= float(s["median_ci_high"])
    # Seven samples: the smallest p is 2 / 128; Holm over 18 rows cannot go below 0.05.
    text = Path(out, "summary.md").read_text()
    assert "Too few samples to decide" in text and "no significant difference" in text
    assert "significant" not in text.replace("no significant difference", "")
