"""Every gain preset of every controller is the paper's printed set.

These tests guard against a preset that drifts from the paper: a changed, swapped or missing
value, a per-joint value applied to the wrong joint, or a field of the gains dataclass that
the paper does not print. The expected numbers are copied here from the paper, as printed
(section V-B for the simulation, section VI-A for the experiments, per joint as diag(j1, j2)),
never from the package. The paper does not print Mbar and L for Controller 3; the model card
gives it the proposed set's Mbar and L, and "Controller 2 uses the proposed set's eta1, k1, k3,
Mbar, L" (paper: "selected exactly the same as ours").
"""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from drake_cable_arm.controllers import CONTROLLERS, load_gains

# {controller: {preset: {field: (joint 1, joint 2)}}}; L in seconds.
PAPER = {
    "cnftsm_sta": {
        # Section V-B: eta1 = eta2 = diag(1, 1), alpha = diag(0.8, 0.8), mu = diag(0.1, 0.1),
        # k1 = diag(4, 4), k2 = diag(0.1, 0.1), k3 = diag(1, 1), k4 = diag(2, 2),
        # Mbar = diag(0.12, 0.12), L = 1 ms.
        "paper-simulation": dict(
            eta1=(1.0, 1.0),
            eta2=(1.0, 1.0),
            alpha=(0.8, 0.8),
            mu=(0.1, 0.1),
            k1=(4.0, 4.0),
            k2=(0.1, 0.1),
            k3=(1.0, 1.0),
            k4=(2.0, 2.0),
            Mbar=(0.12, 0.12),
            L=1e-3,
        ),
        # Section VI-A: eta1 = diag(3, 3), eta2 = diag(2, 2), alpha = diag(0.8, 0.8),
        # mu = diag(0.2, 0.1), k1 = diag(1.2, 1.2), k2 = diag(0.35, 0.35),
        # k3 = diag(0.15, 0.2), k4 = diag(1.5, 1.5), Mbar = diag(0.011, 0.012), L = 2 ms.
        "paper-experiment": dict(
            eta1=(3.0, 3.0),
            eta2=(2.0, 2.0),
            alpha=(0.8, 0.8),
            mu=(0.2, 0.1),
            k1=(1.2, 1.2),
            k2=(0.35, 0.35),
            k3=(0.15, 0.2),
            k4=(1.5, 1.5),
            Mbar=(0.011, 0.012),
            L=2e-3,
        ),
    },
    "sm_sta": {
        # "exactly the same as ours": the proposed set's eta1, k1, k3, Mbar, L.
        "paper-simulation": dict(
            eta1=(1.0, 1.0), k1=(4.0, 4.0), k3=(1.0, 1.0), Mbar=(0.12, 0.12), L=1e-3
        ),
        "paper-experiment": dict(
            eta1=(3.0, 3.0), k1=(1.2, 1.2), k3=(0.15, 0.2), Mbar=(0.011, 0.012), L=2e-3
        ),
    },
    "nftsm_fast": {
        # Section V-B: c1 = c2 = diag(1, 1), psi = diag(1.3, 1.3), gamma = diag(1.25, 1.25),
        # K1 = diag(4, 4), K2 = diag(1, 1), beta = diag(0.5, 0.5).
        "paper-simulation": dict(
            c1=(1.0, 1.0),
            c2=(1.0, 1.0),
            psi=(1.3, 1.3),
            gamma=(1.25, 1.25),
            K1=(4.0, 4.0),
            K2=(1.0, 1.0),
            beta=(0.5, 0.5),
            Mbar=(0.12, 0.12),
            L=1e-3,
        ),
        # Section VI-A: c1 = diag(1.7, 1.7), c2 = diag(0.5, 0.5), psi = diag(1.8, 1.8),
        # gamma = diag(1.25, 1.25), K1 = diag(4, 4), K2 = diag(1, 1), beta = 0.5.
        "paper-experiment": dict(
            c1=(1.7, 1.7),
            c2=(0.5, 0.5),
            psi=(1.8, 1.8),
            gamma=(1.25, 1.25),
            K1=(4.0, 4.0),
            K2=(1.0, 1.0),
            beta=(0.5, 0.5),
            Mbar=(0.011, 0.012),
            L=2e-3,
        ),
    },
}

CASES = [(c, p) for c, sets in PAPER.items() for p in sets]


def test_every_controller_and_preset_is_pinned():
    assert {c: list(spec.presets) for c, spec in CONTROLLERS.items()} == {
        c: list(sets) for c, sets in PAPER.items()
    }


@pytest.mark.parametrize("controller, preset", CASES, ids=[f"{c}-{p}" for c, p in CASES])
def test_preset_is_the_paper_set(controller, preset):
    expected = PAPER[controller][preset]
    gains = load_gains(controller, preset)
    # The dataclass has exactly the paper's fields, nothing the paper does not print.
    assert sorted(f.name for f in dataclasses.fields(gains)) == sorted(expected)
    validated = gains.validated(2)
    for name, value in expected.items():
        if name == "L":
            assert validated.L == value
        else:
            assert_array_equal(np.asarray(getattr(validated, name)), value, err_msg=name)
