"""A tune on disk, so that a re-run continues it: ``DIR/tune.json`` (the SPEC's hash: another
SPEC into DIR is refused), ``DIR/state.pkl`` (the optimiser and the generation reached, pickled
after each generation) and ``DIR/evaluations.parquet/`` (a Parquet dataset folder, one part per
generation: every run's row, written before the state that counts it).

Every file is written to a temporary name and renamed, so a kill leaves the last whole
generation; a part written after the last saved state is rewritten, with the same bits, by the
re-run.
"""

import json
import os
import pickle

import pyarrow as pa
import pyarrow.parquet as pq

from ...errors import ConfigError
from ...files import atomic_write, writable_dir

EVALUATIONS = "evaluations.parquet"


def claim(out_dir, digest, what, field="--out"):
    """Makes ``out_dir`` this tune's folder: creates it, or checks that it holds this tune (the
    same ``digest``); ValueError if it holds anything else."""
    writable_dir(out_dir, field)
    marker = os.path.join(out_dir, "tune.json")
    if os.path.exists(marker):
        with open(marker) as f:
            stored = json.load(f).get("digest")
        if stored != digest:
            raise ConfigError(
                f"{field} {out_dir} holds another tune (SPEC hash {stored[:12]}, "
                f"this SPEC {digest[:12]}): give another folder or empty it"
            )
        return
    if any(not name.startswith(".") for name in os.listdir(out_dir)):
        raise ConfigError(
            f"{field} {out_dir} is not empty and holds no tune: give a new or empty folder"
        )
    atomic_write(marker, lambda f: json.dump({"digest": digest, "what": what}, f, indent=1))


class TuneState:
    """The optimiser, the generation reached (0: nothing yet; 1: the start evaluated; g + 1:
    generation g told) and the tune's rows."""

    def __init__(self, out_dir):
        self.out_dir = out_dir
        self.path = os.path.join(out_dir, "state.pkl")
        self.parts = os.path.join(out_dir, EVALUATIONS)

    def load(self):
        """(optimizer, generation) saved last, or (None, 0)."""
        if not os.path.exists(self.path):
            return None, 0
        with open(self.path, "rb") as f:
            saved = pickle.load(f)
        return saved["optimizer"], saved["generation"]

    def save(self, optimizer, generation, rows):
        """Writes the generation's rows, then the state that counts them."""
        os.makedirs(self.parts, exist_ok=True)
        part = os.path.join(self.parts, f"part-{generation:05d}.parquet")
        table = pa.Table.from_pylist(rows)
        atomic_write(part, lambda f: pq.write_table(table, f), binary=True)
        blob = pickle.dumps({"optimizer": optimizer, "generation": generation + 1})
        atomic_write(self.path, lambda f: f.write(blob), binary=True)

    def rows(self, generations):
        """Every row of generations [0, generations), in order."""
        out = []
        for g in range(generations):
            part = os.path.join(self.parts, f"part-{g:05d}.parquet")
            out += pq.read_table(part).to_pylist()
        return out
