"""A run's record: its aligned logs, the gains it used and its key (``RunResult``), saved as
``<out>/<scenario>/<controller>.npz`` (and, on request, ``.csv``) as a unit and loaded back.

The npz is the record (arrays ``t`` and SIGNALS, N x n, every signal in float64, compressed;
the gains as JSON, their source and the run's key); the csv holds the same arrays to 10
significant digits for a spreadsheet, a header with a unit in each column's name
(``t_s,q_ref_1_rad,...``). Both are written as a unit (``files.write_together``), the .npz
last: a folder never holds a CSV without its .npz, and a run whose .npz is there is complete.
"""

import io
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ..controllers import find_spec
from ..files import check_outputs, open_regular, write_together
from .signals import csv_header

# The arrays of every saved run, N x n (units: loop.signals.SIGNAL_UNITS). The plant's v and
# qdd are in a run's logs but not saved (the default study stays under 40 MB): qdd is
# (tau_applied - H_true) / Mbar.
SIGNALS = (
    "q_ref", "q", "q_meas", "v_hat", "theta",
    "tau_m", "tau_applied", "s", "H_hat", "H_true",
)  # fmt: skip


def output_names(controller: str, csv: bool = True) -> tuple[str, ...]:
    """The files of one run in its scenario's folder, in the order they are committed (the
    .csv only with ``csv``)."""
    return ((f"{controller}.csv",) if csv else ()) + (f"{controller}.npz",)


def load_saved_run(out_dir, scenario_name, controller, key, csv=False):
    """The RunResult (``skipped``) of a run saved in ``out_dir`` with the same ``run_key``
    (and its .csv, with ``csv``), else None."""
    folder = os.path.join(out_dir, scenario_name)
    paths = tuple(os.path.join(folder, n) for n in output_names(controller, csv))
    if not all(os.path.isfile(p) for p in paths):
        return None
    try:
        with open_regular(paths[-1], "saved log") as f, np.load(f) as data:
            if "run_key" not in data.files or str(data["run_key"]) != key:
                return None
            if "q_meas" not in data.files:  # saved before the signals of loop.signals
                return None
            logs = {name: data[name] for name in ("t",) + SIGNALS if name in data.files}
            gains, source = json.loads(str(data["gains"])), str(data["gains_source"])
    except (OSError, ValueError, KeyError):
        return None
    return RunResult(
        scenario_name, controller, logs, 0.0, 0.0, paths[::-1], gains, source, key, True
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

    def save(self, out_dir, field="out_dir", csv=True):
        """Writes ``<out_dir>/<scenario>/<controller>.npz`` (compressed) and, with ``csv``,
        ``.csv`` (a header with units) as a unit (both or neither; the .npz, which holds
        ``run_key``, last); returns their paths (npz first). The npz also holds ``gains``
        (JSON of the gains mapping, see ``saved_gains``) and ``gains_source``."""
        arrays = {"t": self.logs["t"], **{k: self.logs[k] for k in SIGNALS if k in self.logs}}
        recorded = {
            "gains": np.array(json.dumps(self.gains)),
            "gains_source": np.array(self.gains_source),
            "run_key": np.array(self.key),
        }
        spec = find_spec(self.controller)
        npz, csv_path = write_run_files(
            os.path.join(out_dir, self.scenario),
            self.controller,
            arrays,
            recorded,
            csv=csv,
            sliding_unit=getattr(spec, "sliding_unit", "rad/s"),
            field=field,
        )
        return (npz, csv_path) if csv else (npz,)


def saved_gains(npz_path):
    """The gains mapping a saved run recorded ({field: list | float}; ``load_gains`` reads it)."""
    with open_regular(npz_path, "saved log") as f, np.load(f) as data:
        return json.loads(str(data["gains"]))


def write_run_files(
    folder, controller, arrays, recorded, *, csv=True, sliding_unit="rad/s", field="out_dir"
):
    """Writes ``arrays`` ({"t": (N,), signal: (N, n)}, in column order) and ``recorded``
    (0-d arrays: gains, run key) into ``folder``; returns the paths (npz, csv or None)."""
    paths = check_outputs(folder, output_names(controller, csv), field)
    npz = paths[-1]
    buffer = io.BytesIO()  # np.savez seeks, so it writes to memory first
    np.savez_compressed(buffer, **arrays, **recorded)
    items = []
    if csv:
        signals = [k for k in arrays if k != "t"]
        n = arrays[signals[0]].shape[1]
        header = csv_header(signals, n, sliding_unit)
        table = np.column_stack([arrays["t"]] + [arrays[k] for k in signals])
        items.append(
            (
                paths[0],
                lambda f: np.savetxt(
                    f, table, delimiter=",", header=header, comments="", fmt="%.10g"
                ),
                False,
            )
        )
    items.append((npz, lambda f: f.write(buffer.getbuffer()), True))
    write_together(items)
    return npz, paths[0] if csv else None
