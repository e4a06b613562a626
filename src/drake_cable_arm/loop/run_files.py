"""The files of one saved run: ``<controller>.npz`` (the record: every signal in float64,
compressed, with the gains and the run key) and, on request, ``<controller>.csv`` (the same
numbers to 10 significant digits, a header with units: ``t_s,q_ref_1_rad,...``).

Both are written as a unit (``files.write_together``), the .npz last: a folder never holds a
CSV without its .npz, and a run whose .npz is there is complete.
"""

import io

import numpy as np

from ..files import check_outputs, write_together
from .signals import csv_header


def run_file_names(controller: str, csv: bool = True) -> tuple[str, ...]:
    """The files of one run in its scenario's folder, in the order they are committed."""
    return ((f"{controller}.csv",) if csv else ()) + (f"{controller}.npz",)


def write_run_files(
    folder, controller, arrays, recorded, *, csv=True, sliding_unit="rad/s", field="out_dir"
):
    """Writes ``arrays`` ({"t": (N,), signal: (N, n)}, in column order) and ``recorded``
    (0-d arrays: gains, run key) into ``folder``; returns the paths (npz, csv or None)."""
    paths = check_outputs(folder, run_file_names(controller, csv), field)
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
