"""A tune on disk, so that a re-run continues it: the study store (``studies.store``) of kind
``tune``: ``DIR/tune.json`` (the SPEC's hash: another SPEC into DIR is refused) and
``DIR/evaluations.parquet/`` (one part per generation, ``part-<g>``: every run's row, with the
candidate's normalised coordinates and objective; each part stamped with the SPEC's hash).

The parts are the whole state: the optimiser is a function of the seed and of the objectives
told (``optimizer.Optimizer.replay``), so a resumed tune rebuilds it by asking again and telling
the stored objectives, checking that it asks the stored points. Nothing is pickled or unpickled:
a file planted in DIR (a ``state.pkl`` of an older version included) is never executed.

Every part is written to a temporary name and renamed, so a kill leaves whole generations; the
generations stored are the parts 0, 1, ... present without a gap.
"""

import math
import os

from ...files import writable_dir
from ..store import StudyStore

EVALUATIONS = "evaluations.parquet"


def claim(out_dir, digest, what, inputs, field="--out"):
    """Makes ``out_dir`` this tune's (or tune study's) folder: creates it, or checks that it
    holds this one (the same ``digest``, the same content of every input file, ``inputs``
    {file: SHA-256}) and that every stored part is stamped with ``digest``; ConfigError if it
    holds anything else. Returns the TuneState of the folder."""
    writable_dir(out_dir, field)
    store = StudyStore(out_dir, "tune", digest, name=what, inputs=inputs, table=EVALUATIONS)
    if store.open(field):
        store.verify(field=field)  # every part, not only generations 0, 1, ...
    return TuneState(store)


class TuneState:
    """The generations of one tune stored in its store (0: the start; g: generation g)."""

    def __init__(self, store):
        self.store = store

    def part(self, generation):
        return self.store.part_path(f"part-{generation:05d}")

    def stored(self):
        """How many generations are stored (parts 0 .. stored - 1, no gap)."""
        g = 0
        while os.path.isfile(self.part(g)):
            g += 1
        return g

    def save(self, generation, rows):
        """Writes the generation's rows as its part (atomically, stamped with the SPEC's hash)."""
        self.store.write_part(rows, f"part-{generation:05d}")

    def generation_rows(self, generation):
        """The rows of one stored generation; ConfigError naming its part when it is damaged
        or of another SPEC."""
        path = self.part(generation)
        stamp, rows, _ = self.store.read_part(path)
        self.store.check_stamp(
            path,
            stamp,
            advice="remove it and run again to redo that generation and the ones after it",
        )
        return rows

    def rows(self, generations):
        """Every row of generations [0, generations), in order."""
        out = []
        for g in range(generations):
            out += self.generation_rows(g)
        return out


def gain_columns(mapping):
    """{``gains.K`` or ``gains.K[j]``: value} of a gains mapping (a part's gain columns)."""
    out = {}
    for k, v in mapping.items():
        if isinstance(v, list):
            for j, x in enumerate(v):
                out[f"gains.{k}[{j}]"] = float(x)
        else:
            out[f"gains.{k}"] = float(v)
    return out


def candidate_rows(generation, index, candidate, runs, objective, feasible, restart):
    """The stored rows of one candidate: one per run, or one (``sample`` -1) when it did not
    run (refused)."""
    base = {
        "restart": restart,
        "generation": generation,
        "candidate": index,
        "objective": objective,
        "feasible": feasible,
        "refused": candidate.refused,
        **{f"x{k}": float(v) for k, v in enumerate(candidate.x)},
        **gain_columns(candidate.mapping),
    }
    if not runs:
        return [{**base, "sample": -1}]
    return [{**base, **run} for run in runs]


def uniform(rows, keys=None):
    """Rows with one column set, ``keys`` or else every key met (missing values NaN), so that
    every part of the dataset has one schema."""
    if keys is None:
        keys = []
        for r in rows:
            keys += [k for k in r if k not in keys]
    return [{k: r.get(k, math.nan) for k in keys} for r in rows]
