"""A run's record: its aligned logs, the gains it used and its key (``RunResult``), saved as
``<out>/<scenario>/<controller>.npz`` and ``.csv`` as a unit and loaded back.

The npz is the record (arrays ``t`` and SIGNALS, N x n; the gains as JSON, their source and the
run's key); the csv holds the same arrays for a spreadsheet.
"""

import io
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..files import check_outputs, write_together

# The arrays of every saved run, N x n.
SIGNALS = ("q_ref", "q", "tau_m", "s", "H_hat", "theta", "tau_applied")


def output_names(controller):
    """The files of one run in its scenario's folder, in the order they are committed."""
    return (f"{controller}.csv", f"{controller}.npz")


def load_saved_run(out_dir, scenario_name, controller, key):
    """The RunResult (``skipped``) of a run saved in ``out_dir`` with the same ``run_key``,
    else None."""
    csv, npz = (os.path.join(out_dir, scenario_name, n) for n in output_names(controller))
    if not (os.path.isfile(csv) and os.path.isfile(npz)):
        return None
    try:
        with np.load(npz) as data:
            if "run_key" not in data.files or str(data["run_key"]) != key:
                return None
            logs = {name: data[name] for name in ("t",) + SIGNALS}
            gains, source = json.loads(str(data["gains"])), str(data["gains_source"])
    except (OSError, ValueError, KeyError):
        return None
    return RunResult(
        scenario_name, controller, logs, 0.0, 0.0, (npz, csv), gains, source, key, True
    )


@dataclass
class RunResult:
    """One controller on one scenario: the aligned logs and how long it took."""

    scenario: str
    controller: str
    logs: dict
    wall_time: float
    build_time: float
    paths: tuple = ()  # the saved .npz and .csv, once saved
    # The gains the run used (validated, per joint) as {field: list | float}, and where they
    # came from (a preset name, a file, "defaults", ...).
    gains: dict = field(default_factory=dict)
    gains_source: str = ""
    key: str = ""  # run_key, saved in the .npz
    skipped: bool = False  # True: found already saved by an earlier run, not simulated

    def save(self, out_dir, field="out_dir"):
        """Writes ``<out_dir>/<scenario>/<controller>.npz`` and ``.csv`` as a unit (both or
        neither; the .npz, which holds ``run_key``, last); returns their paths. The npz also
        holds ``gains`` (JSON of the gains mapping, see ``saved_gains``) and
        ``gains_source``."""
        folder = os.path.join(out_dir, self.scenario)
        csv, npz = check_outputs(folder, output_names(self.controller), field)
        arrays = {"t": self.logs["t"], **{k: self.logs[k] for k in SIGNALS}}
        recorded = {
            "gains": np.array(json.dumps(self.gains)),
            "gains_source": np.array(self.gains_source),
            "run_key": np.array(self.key),
        }
        n = arrays["q"].shape[1]
        header = ["t"] + [f"{k}_{i + 1}" for k in SIGNALS for i in range(n)]
        table = np.column_stack([arrays["t"]] + [arrays[k] for k in SIGNALS])
        buffer = io.BytesIO()  # np.savez seeks, so it writes to memory first
        np.savez(buffer, **arrays, **recorded)
        write_together(
            [
                (
                    csv,
                    lambda f: np.savetxt(
                        f, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g"
                    ),
                    False,
                ),
                (npz, lambda f: f.write(buffer.getbuffer()), True),
            ]
        )
        return npz, csv


def saved_gains(npz_path):
    """The gains mapping a saved run recorded ({field: list | float}; ``load_gains`` reads it)."""
    with np.load(npz_path) as data:
        return json.loads(str(data["gains"]))
