"""``identify``: the cable-driven arm's parameters from a log of it (docs/identify.md).

``run_identify`` reads the log and the starting scenario, fits the named scenario fields by
multiple shooting on the scenario's own Drake plant (``fit``, ``shooting``), validates the
result on a held-out part of the log against the start model, checks the TDE condition on the
identified arm (``validation``) and writes the folder (``report``).
"""

import math
import os
import time

import numpy as np

from ..errors import ConfigError
from ..files import FolderLock, check_outputs
from ..studies.execution import TaskPool
from .logs import read_log
from .parameters import parse_fit, with_values

DEFAULT_SEGMENT_S = 0.25
DEFAULT_VALIDATION_SEGMENT_S = 0.5
DEFAULT_HOLDOUT = 0.25


def run_identify(
    log_path,
    scenario_ref,
    fit,
    out_dir,
    *,
    workers=1,
    segment_s=DEFAULT_SEGMENT_S,
    holdout=DEFAULT_HOLDOUT,
    validation_segment_s=DEFAULT_VALIDATION_SEGMENT_S,
    report=None,
    figures=True,
    figure_format="png",
    dpi=None,
):
    """Identifies the fields ``fit`` (``PATH[,PATH...]``) of ``scenario_ref`` from the log at
    ``log_path`` and writes ``out_dir``; returns {"fit", "predictions", "condition", "paths"}.
    ``figures``: draw ``validation.<figure_format>`` (png, svg or pdf; a png at ``dpi``,
    None: 300). Every input is checked before anything runs (ConfigError naming it)."""
    # The fit's modules (SciPy's optimiser, signal and sparse: about 1 s to import) load here,
    # not when the command line is built (--help).
    from ..plant.arm_model import count_joints
    from ..scenario import load_scenario
    from .fit import Engine, Model, Noise, Shooting
    from .report import identified_yaml, output_names, summary_markdown, write_outputs
    from .shooting import ModelSpec
    from .validation import predict_held_out, tde_condition

    report = report or (lambda line: print(line, flush=True))
    if figures:  # (matplotlib loads only for a figure)
        from ..reporting.figure_style import DEFAULT_DPI, check_format

        dpi = DEFAULT_DPI if dpi is None else dpi
        check_format(figure_format, dpi)
    scenario = load_scenario(scenario_ref)
    n = count_joints(scenario.plant.urdf)
    scenario.plant.motor.validated(n)  # list lengths against the arm, named
    scenario.plant.friction.validated(n)
    parameters = parse_fit(fit, scenario.plant, n)
    if not 0.0 < holdout < 1.0:
        raise ConfigError(
            f"--holdout = {holdout:g} is outside the allowed range (0, 1)", path="--holdout"
        )
    for name, value in (("--segment", segment_s), ("--validation-segment", validation_segment_s)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(
                f"{name} = {value:g} is outside the allowed range (0, inf) s", path=name
            )
    log = read_log(log_path, n, min_samples=2)
    h = log.period
    length = max(1, int(round(segment_s / h)))
    val_length = max(1, int(round(validation_segment_s / h)))
    n_fit = int(round((1.0 - holdout) * len(log.t)))
    if n_fit <= length or len(log.t) - n_fit <= val_length:
        raise ConfigError(
            f"--log {log.path!r} holds {len(log.t)} samples ({log.t[-1] - log.t[0]:g} s): shorter "
            f"than one segment of the fit ({segment_s:g} s) plus one held-out segment "
            f"({validation_segment_s:g} s) after holding out {holdout:g} of it",
            path="--log",
            file=log.path,
        )
    check_outputs(out_dir, output_names(figures, figure_format), "--out")
    noise = Noise.of(scenario.sensor)
    spec = ModelSpec.of(
        scenario.plant, scenario.disturbance, scenario.simulator, scenario.plant.tau_max
    )
    model = Model(spec, parameters, n)
    fit_log, held_log = log.window(0, n_fit), log.window(n_fit, len(log.t))
    timings = {}
    with FolderLock(out_dir, "--out"), TaskPool(workers) as pool:
        engine = Engine(pool if workers > 1 else None)
        start = time.perf_counter()
        shooting = Shooting(fit_log, length, model, noise, engine)
        report(
            f"identify: {len(parameters)} parameters from {fit_log.t[-1] - fit_log.t[0]:.3g} s of "
            f"{os.path.basename(log.path)} ({shooting.S} segments of {length * h:g} s, "
            f"{workers} worker{'s' if workers > 1 else ''})",
        )
        result = shooting.solve()
        result.log_path = log.path
        timings["fit"] = time.perf_counter() - start
        start = time.perf_counter()
        held = Shooting(held_log, val_length, model, noise, engine)
        predictions = {
            "start": predict_held_out(held, [p.start for p in parameters]),
            "identified": predict_held_out(held, result.estimate),
        }
        timings["validation"] = time.perf_counter() - start
    kept = [est if result.identifiable(k) else p.start for k, (p, est) in
            enumerate(zip(parameters, result.estimate, strict=True))]  # fmt: skip
    identified_plant = with_values(scenario.plant, parameters, kept, n)  # identified.yaml's
    identified = load_scenario(scenario_ref)
    identified.plant = identified_plant
    condition = tde_condition(identified, identified_plant, log.q)
    timings["total"] = sum(timings.values())
    context = dict(
        scenario=scenario.name,
        columns=log.columns,
        samples=len(log.t),
        period=h,
        duration=float(log.t[-1] - log.t[0]),
        fit_span=(float(fit_log.t[0]), float(fit_log.t[-1])),
        held_span=(float(held_log.t[0]), float(held_log.t[-1])),
        segment_s=length * h,
        noise=_describe_noise(scenario.sensor, noise),
    )
    summary = summary_markdown(context, result, predictions, condition, timings)
    yaml_text = identified_yaml(scenario, scenario_ref, out_dir, result, n)

    def figure(path):
        from ..reporting.identify_figure import plot_validation

        flat = {k: _joined(p.t, p.predicted) for k, p in predictions.items()}
        t, measured = _joined(predictions["start"].t, predictions["start"].measured)
        plot_validation(t, measured, {k: v[1] for k, v in flat.items()}, path, dpi, figure_format)

    paths = write_outputs(
        out_dir,
        yaml_text,
        result,
        predictions,
        condition,
        summary,
        figure if figures else None,
        figure_format,
    )
    return dict(
        fit=result, predictions=predictions, condition=condition, paths=paths, timings=timings
    )


def _joined(t, x):
    """Segments (S, L + 1, ...) as one series with a NaN row between segments."""
    S = t.shape[0]
    gap_t = np.full((S, 1), np.nan)
    gap_x = np.full((S, 1) + x.shape[2:], np.nan)
    return (
        np.concatenate([t, gap_t], axis=1).reshape(-1),
        np.concatenate([x, gap_x], axis=1).reshape((-1,) + x.shape[2:]),
    )


def _describe_noise(sensor, noise):
    if not noise.stated:
        return "none stated by the scenario: residuals in rad, unweighted"
    parts = []
    if sensor.encoder_resolution_deg:
        parts.append(
            f"encoders of {sensor.encoder_resolution_deg:g} deg (uniform: step / sqrt(12); "
            "readings truncate, so half a step below q on average)"
        )
    if sensor.noise_std_deg:
        parts.append(f"Gaussian noise of {max(sensor.noise_std_deg):g} deg")
    return f"{' and '.join(parts)}: sigma = {np.degrees(noise.sigma):.4g} deg per sample"
