"""The files of ``identify``: identified.yaml, parameters.csv, validation.csv, the figure and
summary.md, written together (``files.write_together``; summary.md last: a folder holding it
is complete)."""

import csv
import io
import os

import numpy as np
import yaml

from ..reporting.summary import Summary
from ..reporting.summary import write_outputs as write_outputs_together
from .parameters import fitted_fields

NOT_IDENTIFIABLE = "not identifiable from this log"
TABLES = ("identified.yaml", "parameters.csv", "validation.csv")  # then the figure, the summary
SUMMARY = "summary.md"


def output_names(figures=True, fmt="png"):
    """The files an identify writes, in order: the tables, ``validation.<fmt>`` (unless
    ``figures`` is False), the summary."""
    return [*TABLES, *([f"validation.{fmt}"] if figures else []), SUMMARY]


OUTPUTS = tuple(output_names())  # with the default png figure


INTERVAL_METHOD = (
    "95 % intervals from the Jacobian at the optimum: cov = s^2 (J^T J)^-1 with the residual "
    "variance s^2 = SSR / (m - P), the segments' initial states profiled out (Schur "
    "complement), Student's t quantile"
)


def base_reference(scenario_ref, out_dir):
    """``base:`` of identified.yaml: a built-in name as it is, a file relative to ``out_dir``."""
    if not str(scenario_ref).endswith((".yaml", ".yml")):
        return str(scenario_ref)
    return os.path.relpath(os.path.abspath(scenario_ref), os.path.abspath(out_dir))


def identified_yaml(scenario, scenario_ref, out_dir, fit, num_joints) -> str:
    """A scenario file over ``scenario_ref`` with the fitted fields (a parameter the log does
    not determine keeps its start value, and a comment says so)."""
    values = [
        est if fit.identifiable(k) else p.start
        for k, (p, est) in enumerate(zip(fit.parameters, fit.estimate, strict=True))
    ]
    fields = fitted_fields(fit.parameters, values, scenario.plant, num_joints)
    plant: dict = {}
    for path, value in fields.items():
        keys = path.split(".")[1:]
        owner = plant
        for key in keys[:-1]:
            owner = owner.setdefault(key, {})
        owner[keys[-1]] = [float(x) for x in value] if isinstance(value, list) else float(value)
    kept = [p.label for k, p in enumerate(fit.parameters) if not fit.identifiable(k)]
    lines = [
        f"# Identified by drake-cable-arm identify from {os.path.basename(fit.log_path)}:",
        f"# the fitted fields over {scenario_ref}; see parameters.csv and summary.md.",
    ]
    if kept:
        lines.append(f"# {NOT_IDENTIFIABLE}, kept at the start value: {', '.join(kept)}")
    body = {
        "base": base_reference(scenario_ref, out_dir),
        "name": f"{scenario.name}-identified",
        "description": f"{scenario.name} with {', '.join(fields)} identified from a log",
        "plant": plant,
    }
    return "\n".join(lines) + "\n" + yaml.safe_dump(body, sort_keys=False)


def parameter_rows(fit):
    rows = []
    for k, p in enumerate(fit.parameters):
        joint = "" if p.joint is None else p.joint + 1
        if fit.identifiable(k):
            low, high = fit.interval(k)
            cells = [f"{fit.estimate[k]:.6g}", f"{low:.6g}", f"{high:.6g}"]
        else:
            cells = [NOT_IDENTIFIABLE, "", ""]
        rows.append([p.path, joint, f"{p.start:.6g}", *cells, p.unit])
    return rows


def validation_rows(predictions):
    rows = []
    for model, pred in predictions.items():
        for i, (rmse, nrmse) in enumerate(zip(pred.rmse, pred.nrmse, strict=True)):
            rows.append(
                [model, i + 1, f"{np.degrees(rmse):.6g}", f"{nrmse:.6g}", pred.measured.shape[0]]
            )
    return rows


def _csv(header, rows):
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def summary_markdown(context, fit, predictions, condition, timings) -> str:
    """summary.md: what was fitted on what, the table, identifiability, validation, the TDE
    condition, the method and the wall times."""
    c = context
    doc = Summary(f"Identification of {c['scenario']} from {os.path.basename(fit.log_path)}")
    doc.bullets(
        [
            f"log: `{fit.log_path}` ({c['columns']}), {c['samples']} samples at "
            f"{c['period'] * 1e3:g} ms, {c['duration']:g} s",
            f"fitted on {c['fit_span'][0]:g}-{c['fit_span'][1]:g} s: {fit.segments} segments "
            f"of {c['segment_s']:g} s (multiple shooting on the scenario's plant and "
            "integrator, driven by the logged torques); held out "
            f"{c['held_span'][0]:g}-{c['held_span'][1]:g} s",
            f"measurement noise: {c['noise']}",
            f"least_squares: {fit.nfev} evaluations, status {fit.status}, {fit.passes} "
            f"simulation passes; residual variance s^2 = {fit.residual_variance:.4g} (1 when "
            f"the stated noise explains the misfit) over {fit.samples} residuals, "
            f"{fit.unknowns} unknowns",
        ]
    )
    table = [
        [path, joint, start, est, f"[{low}, {high}]" if low else "", unit]
        for path, joint, start, est, low, high, unit in parameter_rows(fit)
    ]
    doc.section("Parameters")
    doc.grid(["parameter", "joint", "start", "estimate", "95 % interval", "unit"], table)
    doc.para(f"Intervals: {INTERVAL_METHOD}.")
    unknown = [(p, fit.reason(k)) for k, p in enumerate(fit.parameters) if not fit.identifiable(k)]
    doc.para("" if unknown else "Every fitted parameter is determined by this log.")
    doc.bullets(
        [f"{p.label}: {reason}" for p, reason in unknown],
        f"**{NOT_IDENTIFIABLE}** (kept at the start value in identified.yaml):",
    )
    doc.section(
        "Validation on the held-out log",
        "Each held-out segment is simulated open-loop from its own initial state (fitted with "
        "the parameters held, for both models alike) and compared with the measured q.",
    )
    doc.grid(
        ["model", "joint", "RMSE, deg", "NRMSE"], [r[:4] for r in validation_rows(predictions)]
    )
    ratios = [
        f"1/{s / d:.3g}" if d > 0 else ("equal (both exact)" if s == 0 else "0 (exact)")
        for s, d in zip(predictions["start"].rmse, predictions["identified"].rmse, strict=True)
    ]
    doc.para(
        f"The identified model's RMSE is {', '.join(ratios)} of the start model's (per joint)."
    )
    doc.section(
        "TDE condition 0 < Mbar < 2 M(q) on the identified arm",
        "M(q): the inertia the motor torque drives with the cable taut, the motor's J plus the "
        "links' M_ii(q), over the logged postures; the matrix form ||I - M(q)^-1 Mbar||_2 < 1 "
        "beside it.",
    )
    doc.grid(
        ["controller", "joint", "Mbar", "min M(q)", "max M(q)", "holds", "max norm"],
        [
            [r.controller, r.joint, f"{r.Mbar:.4g}", f"{r.min_M:.4g}", f"{r.max_M:.4g}"]
            + ["yes" if r.holds else "NO", f"{r.norm:.3g}"]
            for r in condition
        ],
    )
    doc.section("Wall time").bullets(f"{k}: {v:.1f} s" for k, v in timings.items())
    return doc.text()


def write_outputs(out_dir, yaml_text, fit, predictions, condition, summary, figure, fmt="png"):
    """Writes every file of ``output_names`` into ``out_dir`` as a unit, the figure as
    ``validation.<fmt>`` by ``figure(path)`` (its own atomic writer:
    ``reporting.identify_figure``); ``figure`` None: no figure. Returns the paths written."""
    params = _csv(
        ["parameter", "joint", "start", "estimate", "ci_low", "ci_high", "unit"],
        parameter_rows(fit),
    )
    validation = _csv(
        ["model", "joint", "rmse_deg", "nrmse", "segments"], validation_rows(predictions)
    )
    if figure is not None:
        figure(os.path.join(out_dir, f"validation.{fmt}"))
    names = [*TABLES, SUMMARY]
    write_outputs_together(out_dir, zip(names, [yaml_text, params, validation, summary]))
    return [os.path.join(out_dir, name) for name in output_names(figure is not None, fmt)]
