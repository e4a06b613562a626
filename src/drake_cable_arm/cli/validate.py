"""``drake-cable-arm validate FILE_OR_NAME...``: each scenario resolved as a run would be, printed
as YAML (exit 0), or every error found, one line each (exit 2)."""

import sys

import yaml

from ..errors import ConfigError


def add_parser(sub, name, common):
    p = sub.add_parser(
        name,
        help="check scenarios and print each one resolved (joints, gains, windows) as YAML",
        **common,
    )
    p.add_argument("scenarios", nargs="+", metavar="FILE_OR_NAME", help="built-in names or .yaml")
    p.add_argument(
        "--controller",
        action="append",
        default=None,
        help="resolve for this controller (repeatable; default: every registered one)",
    )
    return p


def resolved_yaml(runs) -> str:
    """The YAML text of one scenario's resolved runs (their scenario is the same)."""
    from pydrake.common.yaml import yaml_dump_typed

    first = runs[0]
    head = {
        "name": first.scenario.name,
        "num_joints": first.num_joints,
        "urdf": first.scenario.plant.urdf or "(packaged cable_arm_2dof.urdf)",
        "duration": first.duration,
        "windows": [list(w) for w in first.windows],
    }
    body = {
        run.name: {
            "controller": run.controller,
            "title": run.title,
            "gains_source": run.gains_source,
            "gains": run.gains_mapping(),
            "notes": list(run.notes),
        }
        for run in runs
    }
    text = yaml.safe_dump(head, sort_keys=False)
    text += yaml.safe_dump({"runs": body}, sort_keys=False, default_flow_style=None)
    scenario = yaml_dump_typed(first.scenario)
    text += "scenario:\n" + "".join(f"  {line}\n" for line in scenario.splitlines())
    return text


def scenario_errors(ref, controllers):
    """(resolved runs, []) of scenario ``ref``, or (None, every ConfigError found): the
    loading's (the first, which stops it), else one per part of the scenario, then the
    controllers' gains for the arm."""
    from ..scenario import resolve_run
    from ..scenario.loading import load_unchecked

    try:
        scenario = load_unchecked(ref)
    except ConfigError as err:
        return None, [err]
    prefix, file = ("", None) if ref == scenario.name else (f"scenario file {ref!r}: ", ref)
    errors = [err.within(prefix, file=file) for err in scenario.errors()]
    if errors:
        return None, errors
    runs = []
    for controller in controllers:
        try:
            runs.append(resolve_run(scenario, controller))
        except ConfigError as err:
            errors.append(err.within(prefix, file=file))
    return (None if errors else runs), errors


def run(args) -> int:
    from ..controllers import controller_spec, registered

    for c in args.controller or ():
        controller_spec(c)
    controllers = args.controller or list(registered())
    status = 0
    out = []
    for ref in args.scenarios:
        runs, errors = scenario_errors(ref, controllers)
        for err in errors:
            print(f"drake-cable-arm: error: {' '.join(str(err).split())}", file=sys.stderr)
        if errors:
            status = 2
            continue
        out.append(resolved_yaml(runs))
    if out:
        print("---\n".join(out), end="")
    return status
