"""A tune on disk (docs/tuning.md, "Output and resuming"): the study store (``studies.store``)
of kind ``tune``, ``DIR/tune.json`` and ``DIR/evaluations.parquet/part-<g>.parquet``, one part
per generation (0: the start), each written whole, atomically, stamped with the SPEC's hash:
every run's row with its candidate's normalised coordinates ``x<k>``, objective and gains. The
parts are the whole state (the optimiser is replayed from them, ``search.Optimizer.replay``):
nothing is pickled or unpickled; the generations stored are the parts 0, 1, ... without a gap.
"""

import math
import os

EVALUATIONS = "evaluations.parquet"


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
        self.store.write_part(rows, f"part-{generation:05d}")

    def generation_rows(self, generation):
        """The rows of one stored generation; ConfigError naming its part when it is damaged
        or of another SPEC."""
        path = self.part(generation)
        stamp, rows, _ = self.store.read_part(path)
        advice = "remove it and run again to redo that generation and the ones after it"
        self.store.check_stamp(path, stamp, advice=advice)
        return rows

    def rows(self, generations):
        """Every row of generations [0, generations), in order."""
        return [r for g in range(generations) for r in self.generation_rows(g)]


def candidate_rows(generation, index, candidate, runs, objective, feasible, restart):
    """The stored rows of one candidate: one per run, or one (``sample`` -1) when it did not
    run (refused); its gain columns ``gains.K`` or ``gains.K[j]``."""
    base = {
        "restart": restart,
        "generation": generation,
        "candidate": index,
        "objective": objective,
        "feasible": feasible,
        "refused": candidate.refused,
        **{f"x{k}": float(v) for k, v in enumerate(candidate.x)},
    }
    for k, v in candidate.mapping.items():
        if isinstance(v, list):
            base.update({f"gains.{k}[{j}]": float(x) for j, x in enumerate(v)})
        else:
            base[f"gains.{k}"] = float(v)
    return [{**base, **run} for run in runs] or [{**base, "sample": -1}]


def uniform(rows, keys=None):
    """Rows with one column set, ``keys`` or else every key met (missing values NaN), so that
    every part of the dataset has one schema."""
    keys = keys or list(dict.fromkeys(k for r in rows for k in r))
    return [{k: r.get(k, math.nan) for k in keys} for r in rows]
