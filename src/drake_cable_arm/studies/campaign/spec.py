"""Campaign files as data: which scenario, which controllers, how many samples, what is set,
varied (a ``pydrake.common.schema`` distribution per dotted path) and gridded; the format is
in docs/campaigns.md ("The campaign file").

The file's keys and defaults are ``CampaignFile``, loaded as a scenario is (``specs``: the
strict loader, then ``yaml_load_typed``); ``vary`` holds typed distributions
(``specs.load_vary``); ``set`` and ``grid`` hold plain values whose types the scenario's
fields decide (``paths.coerce``). Every check names the key by its YAML path.
"""

import os
import re
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from ...controllers import CONTROLLERS
from ...errors import ConfigError
from ...scenario.schema import Scenario
from .. import specs
from ..identity import input_digests, input_files
from . import paths
from .builtin import NAMES

# The stated limits of a campaign's size (a larger one is refused before anything runs).
MAX_SAMPLES = 100_000  # samples per grid point
MAX_RUNS = 100_000  # samples x grid points x controllers

BUILTIN = NAMES  # builtin/NAME.yaml
_METRIC = re.compile(r"^(rmse|max)_deg_w(\d+)_(j[1-9]\d*|sum)$")


@dataclass
class CampaignFile:
    """The keys of a campaign file, with their defaults (``name``: the file's stem)."""

    name: str = ""
    description: str = ""
    scenario: str = "paper-experiment-1"
    set: dict = field(default_factory=dict)
    controllers: list = field(default_factory=lambda: list(CONTROLLERS))
    samples: int = field(default=1, metadata=specs.whole(1, MAX_SAMPLES))
    seed: int = field(default=0, metadata=specs.whole(0, specs.MAX_SEED))
    vary: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    paired_metrics: list = None  # None: every metric


KEYS = tuple(f for f in CampaignFile.__dataclass_fields__)


@dataclass
class Campaign(CampaignFile, specs.GridStudy):
    """One campaign. ``scenario`` is the base scenario after ``set`` (a Scenario);
    ``scenario_ref`` is what the file named; ``vary`` {path: schema distribution}."""

    scenario: Scenario = None
    paired_metrics: list = field(default_factory=list)  # summary only: not in the hash
    scenario_ref: str = CampaignFile.scenario
    inputs: dict = field(default_factory=dict)  # {file: SHA-256}: every file it reads

    @property
    def num_samples(self):
        """Samples over all grid points (global indices 0 .. num_samples - 1)."""
        return self.samples * len(self.grid_points)

    def decides(self):
        vary = yaml_dump_typed(specs.Vary(vary=self.vary)) if self.vary else ""
        return {"samples": self.samples, "seed": self.seed, "vary": vary}


def load_campaign(name_or_path) -> Campaign:
    """A built-in campaign by name, or a YAML file; ConfigError naming the first bad key."""
    return specs.load_spec(
        name_or_path, BUILTIN, f"{__package__}.builtin", "campaign", campaign_from_data
    )


def campaign_from_data(raw, path="<campaign>") -> Campaign:
    """The Campaign of ``raw`` (a mapping, as ``yaml_files.load_file`` returns it) read from
    ``path``: the file's keys and value types checked here, the rest by ``make_campaign``."""
    specs.check_keys(raw, KEYS, "campaign")
    f = specs.typed(CampaignFile, raw)
    fields = {k: getattr(f, k) for k in KEYS if k != "scenario"}
    fields.update(vary=specs.load_vary(f.vary), folder=os.path.dirname(os.path.abspath(path)))
    fields["name"] = f.name or os.path.splitext(os.path.basename(path))[0]
    return make_campaign(f.scenario, **fields)


def make_campaign(
    scenario: str,
    *,
    set: dict | None = None,
    controllers: list,
    samples: int = 1,
    seed: int = 0,
    vary: dict | None = None,
    grid: dict | None = None,
    name: str = "",
    description: str = "",
    paired_metrics: list | None = None,
    folder: str = ".",
) -> Campaign:
    """A checked Campaign from typed parts (the fields of a campaign file; ``vary`` as
    ``specs.load_vary`` returns it): the one constructor of campaign files and of a tune's
    robust and held-out samples. Relative files of ``scenario``, ``set`` and ``grid`` are
    found in ``folder``. ConfigError names the key by its path (``set.x``, ``grid.x[i]``)."""
    folder = os.path.abspath(folder)
    c = Campaign(name=name, description=description, samples=samples, seed=seed)
    c.scenario_ref = ref = specs.relative(scenario, folder)
    c.controllers = specs.controller_list(controllers)
    c.vary = dict(vary or {})
    c.set = specs.dotted_mapping("set", set, folder)
    c.grid = specs.dotted_mapping("grid", grid, folder)
    specs.check_overlaps({"set": c.set, "grid": c.grid, "vary": c.vary})
    c.scenario, named = specs.study_scenario(ref, c.set, c.controllers, [*c.set, *c.grid, *c.vary])
    c.grid, points = specs.check_grid(c.scenario, c.grid)
    runs = c.samples * points * len(c.controllers)
    if runs > MAX_RUNS:
        raise ConfigError(
            f"samples = {c.samples} x {points} grid points x {len(c.controllers)} controllers "
            f"= {runs} runs is too many: at most {MAX_RUNS} in one campaign",
            path="samples",
        )
    c.paired_metrics = _paired_metrics(paired_metrics, len(c.scenario.metrics.windows))
    for p, dist in c.vary.items():  # a ...Vector fills a list field (of any length: as in a
        field = paths.get_path(c.scenario, p, "vary")  # file; the sample's check counts joints)
        if np.ndim(dist.Mean()) and not isinstance(field, list):
            raise ConfigError(
                f"vary.{p}: a ...Vector distribution ({np.size(dist.Mean())} values) cannot "
                "fill a single number: use a scalar one",
                path=f"vary.{p}",
            )
    c.inputs = input_digests(input_files(ref, c.scenario, c.controllers, [named, c.grid, c.set]))
    return c


def _paired_metrics(value, windows):
    """The metric names of ``paired_metrics`` (each ``rmse_deg_w{w}_j{j}``,
    ``rmse_deg_w{w}_sum`` or the same of ``max_deg``, w below the number of windows)."""
    if value is None:
        return []
    if not isinstance(value, list) or not value:
        raise ConfigError(
            f"paired_metrics = {value!r} must be a non-empty list of metric names such as "
            "rmse_deg_w0_sum",
            path="paired_metrics",
        )
    for i, name in enumerate(value):
        match = _METRIC.match(name) if isinstance(name, str) else None
        if match is None or int(match.group(2)) >= windows:
            raise ConfigError(
                f"paired_metrics[{i}] = {name!r} is not a metric: use rmse_deg_w{{w}}_j{{j}}, "
                f"rmse_deg_w{{w}}_sum or the same with max_deg, w in [0, {windows - 1}]",
                path=f"paired_metrics[{i}]",
            )
    return list(value)
