"""Stability margins as a study: for each controller, where one parameter of a scenario stops
being stable, by bisection on the campaign engine (``drake-cable-arm margin``)."""

from .run import run_margin
from .spec import BUILTIN, MarginSpec, load_margin, margin_from_data

__all__ = ["BUILTIN", "MarginSpec", "load_margin", "margin_from_data", "run_margin"]
