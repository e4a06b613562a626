"""Drawing a campaign's samples with common random numbers (docs/campaigns.md): global sample
``s`` is draw ``s // G`` at grid point ``s % G``; each varied path of draw ``i`` is sampled by
``schema.Sample`` from its own ``RandomGenerator`` seeded by ``path_seed(seed, i, path)``. The
scenario's own ``seed`` (its sensor noise) is ``sample_seed(seed, i)`` unless the campaign
sets, varies or grids it, or has one draw (``samples: 1``). Generators are made where the
draw is made, from integers (a RandomGenerator cannot be pickled).
"""

import zlib
from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomGenerator

from ...errors import ConfigError
from . import paths


def sample_seed(seed, index):
    """The seed of draw ``index``: a function of (seed, index) only (uint32)."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def path_seed(seed, index, path):
    """The seed of ``path`` in draw ``index`` (uint32)."""
    key = zlib.crc32(path.encode())
    return int(np.random.SeedSequence([int(seed), int(index), key]).generate_state(1)[0])


def draw(vary, seed, index):
    """{path: value} of draw ``index``: floats, or lists of floats for vector distributions."""
    out = {}
    for path, distribution in vary.items():
        value = distribution.Sample(RandomGenerator(path_seed(seed, index, path)))
        out[path] = np.asarray(value, dtype=float).tolist() if np.ndim(value) else float(value)
    return out


@dataclass
class Sample:
    """One global sample: its index, draw, grid point, the values it sets, its scenario and
    the run of each controller on it (resolved once, here: what a worker gets)."""

    index: int
    draw: int
    grid_point: int
    values: dict  # {path: value}: the grid point's and the draw's
    scenario: object  # the Scenario
    runs: dict  # {controller: RunSpec}


def make_sample(campaign, index, num_joints=None):
    """Global sample ``index`` of ``campaign``, checked: ValueError naming the sample and the
    path when a draw puts a field outside its allowed range."""
    points = campaign.grid_points
    i, g = divmod(index, len(points))
    values = dict(points[g])
    given = {"seed"} & (set(campaign.set) | set(campaign.grid) | set(campaign.vary))
    if campaign.samples > 1 and not given:
        values["seed"] = sample_seed(campaign.seed, i)  # the run's own draws (sensor noise)
    values.update(draw(campaign.vary, campaign.seed, i))
    try:
        scenario = paths.with_values(campaign.scenario, values, "vary")
        runs = check_scenario(scenario, num_joints, campaign.controllers)
    except ValueError as err:
        raise ConfigError(
            f"sample {index} (draw {i}{f', grid point {g}' if campaign.grid else ''}): {err}",
            path=getattr(err, "path", None),
        ) from None
    return Sample(index, i, g, values, scenario, runs)


def check_scenario(scenario, num_joints=None, controllers=()):
    """Every range the scenario's own loading, the plant's construction and the gains of
    ``controllers`` check, named by its YAML path (``plant.motor.J[0]``,
    ``gains.cnftsm_sta.k4[0]``), without building anything; returns {controller: RunSpec}
    (``resolve_run`` validates the scenario and reads the arm's joints, which must be
    ``num_joints`` when given)."""
    from ...scenario.run_spec import resolve_run

    runs = {controller: resolve_run(scenario, controller) for controller in controllers}
    for run in runs.values():
        if num_joints is not None and run.num_joints != num_joints:
            raise ConfigError(
                f"plant.urdf = {scenario.plant.urdf!r} has {run.num_joints} joints, not "
                f"{num_joints}",
                path="plant.urdf",
            )
    return runs


def columns(values):
    """{column: value} of {path: value}: vectors as ``path[0]``, ``path[1]``, ..."""
    out = {}
    for path, value in values.items():
        if isinstance(value, (list, tuple)):
            for k, v in enumerate(value):
                out[f"{path}[{k}]"] = v
        else:
            out[path] = value
    return out
