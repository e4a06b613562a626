"""A tune on disk, so that a re-run continues it: ``DIR/tune.json`` (the SPEC's hash: another
SPEC into DIR is refused) and ``DIR/evaluations.parquet/`` (a Parquet dataset folder, one part
per generation: every run's row, with the candidate's normalised coordinates and objective).

The parts are the whole state: the optimiser is a function of the seed and of the objectives
told (``optimizer.Optimizer.replay``), so a resumed tune rebuilds it by asking again and telling
the stored objectives, checking that it asks the stored points. Nothing is pickled or unpickled:
a file planted in DIR (a ``state.pkl`` of an older version included) is never executed.

Every part is written to a temporary name and renamed, so a kill leaves whole generations; the
generations stored are the parts 0, 1, ... present without a gap.
"""

import json
import os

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
        try:
            with open(marker) as f:
                stored = json.load(f).get("digest")
        except (OSError, ValueError, AttributeError) as err:
            raise ConfigError(
                f"{field} {out_dir}: tune.json is damaged ({' '.join(str(err).split())[:80]}): "
                "the folder's tune is unknown; empty the folder or choose another"
            ) from None
        if stored is None:
            raise ConfigError(
                f"{field} {out_dir}: tune.json holds no SPEC digest: the folder's tune is "
                "unknown; empty the folder or choose another"
            )
        if stored != digest:
            raise ConfigError(
                f"{field} {out_dir} holds another tune (SPEC hash {str(stored)[:12]}, "
                f"this SPEC {digest[:12]}): give another folder or empty it"
            )
        return
    if any(not name.startswith(".") for name in os.listdir(out_dir)):
        raise ConfigError(
            f"{field} {out_dir} is not empty and holds no tune: give a new or empty folder"
        )
    atomic_write(marker, lambda f: json.dump({"digest": digest, "what": what}, f, indent=1))


class TuneState:
    """The generations of one tune stored in ``out_dir`` (0: the start; g: generation g)."""

    def __init__(self, out_dir):
        self.out_dir = out_dir
        self.parts = os.path.join(out_dir, EVALUATIONS)

    def part(self, generation):
        return os.path.join(self.parts, f"part-{generation:05d}.parquet")

    def stored(self):
        """How many generations are stored (parts 0 .. stored - 1, no gap)."""
        g = 0
        while os.path.isfile(self.part(g)):
            g += 1
        return g

    def save(self, generation, rows):
        """Writes the generation's rows as its part (atomically)."""
        os.makedirs(self.parts, exist_ok=True)
        table = pa.Table.from_pylist(rows)
        atomic_write(self.part(generation), lambda f: pq.write_table(table, f), binary=True)

    def generation_rows(self, generation):
        path = self.part(generation)
        try:
            return pq.read_table(path).to_pylist()
        except (OSError, pa.ArrowException) as err:  # truncated, not Parquet, unreadable
            folder = os.path.dirname(self.parts)
            raise ConfigError(
                f"--out {folder!r}: {os.path.relpath(path, folder)} "
                f"is damaged ({' '.join(str(err).split())[:120]}): remove it and run again to "
                "redo that generation and the ones after it",
                "--out",
            ) from None

    def rows(self, generations):
        """Every row of generations [0, generations), in order."""
        out = []
        for g in range(generations):
            out += self.generation_rows(g)
        return out
