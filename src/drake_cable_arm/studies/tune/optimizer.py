"""CMA-ES (pycma) driven ask/tell over the normalised search space.

Each generation asks ``popsize`` candidates; one outside [0, 1]^n (a field's search range),
refused by its gains dataclass (a field's limits) or failing the gain condition is never
simulated: it is redrawn, up to ``max_tries`` times, and else kept with REFUSED_COST, told to
CMA-ES without a run. pycma draws its samples from a generator of its own (``random``, seeded
from the tune's seed) and anything else from NumPy's global one, whose state is kept with the
optimiser (``rng``) and swapped in only while asking and telling. The optimiser is therefore a
function of (seed, the objectives told): a resumed tune rebuilds it by asking again and telling
the stored objectives (``replay``), nothing of it is ever saved or unpickled, and it is the same
bits whether it ran through or was resumed, whatever else uses NumPy meanwhile.
"""

from dataclasses import dataclass

import cma
import numpy as np

from ...errors import ConfigError


@dataclass
class Candidate:
    x: np.ndarray
    mapping: dict  # the gains mapping
    refused: str = ""  # why it is not simulated ("" when it runs)


class Optimizer:
    """CMA-ES from x0 with step ``sigma0`` (both normalised) and ``popsize`` candidates."""

    def __init__(self, x0, sigma0, popsize, seed):
        saved = np.random.get_state()
        self.random = np.random.RandomState(int(seed))
        opts = {
            "seed": int(seed) + 1,
            "randn": self.random.randn,
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "verb_filenameprefix": "",
            "CMA_mirrors": 0,
        }
        if popsize is not None:
            opts["popsize"] = int(popsize)
        try:
            self.es = cma.CMAEvolutionStrategy(np.asarray(x0, dtype=float), float(sigma0), opts)
            self.rng = np.random.get_state()
        finally:
            np.random.set_state(saved)

    @staticmethod
    def default_popsize(dimension):
        return int(4 + 3 * np.log(dimension))

    @property
    def popsize(self):
        return self.es.popsize

    def ask(self, make, max_tries):
        """``popsize`` Candidates; ``make(x) -> Candidate`` says whether x is refused."""
        saved = np.random.get_state()
        np.random.set_state(self.rng)
        try:
            out = []
            while len(out) < self.es.popsize:
                for _ in range(max_tries):
                    candidate = make(self.es.ask(1)[0])
                    if not candidate.refused:
                        break
                out.append(candidate)
            self.rng = np.random.get_state()
        finally:
            np.random.set_state(saved)
        return out

    @property
    def sigma(self):
        """The overall step size (normalised coordinates)."""
        return float(self.es.sigma)

    def stop_reasons(self):
        """pycma's termination criteria met now, as {name: value} (empty: go on)."""
        return {str(k): v for k, v in self.es.stop().items()}

    def replay(self, make, max_tries, xs, objectives, where):
        """Asks again and tells the stored ``objectives``: the asked points must be ``xs``,
        bit for bit (ValueError naming ``where`` otherwise); returns the Candidates."""
        candidates = self.ask(make, max_tries)
        asked = np.array([c.x for c in candidates])
        stored = np.asarray(xs, dtype=float)
        if asked.shape != stored.shape or not np.array_equal(asked, stored):
            raise ConfigError(
                f"{where} does not replay: its candidates are not the ones the SPEC's seed "
                "draws (the folder was changed, or written by another version): empty it",
                path=None,
                file=where,
            )
        self.tell(candidates, objectives)
        return candidates

    def tell(self, candidates, objectives):
        saved = np.random.get_state()
        np.random.set_state(self.rng)
        try:
            self.es.tell([c.x for c in candidates], list(objectives))
            self.rng = np.random.get_state()
        finally:
            np.random.set_state(saved)
