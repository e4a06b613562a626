"""``drake-cable-arm simulate``: one controller on one scenario; metrics printed, log and
metrics saved under ``<out>/<scenario>/``."""

import os

from ..errors import ConfigError
from .arguments import add_duration
from .arguments import duration as duration_type

DEFAULT_OUT = "runs"  # not reproduce's "results": a single run never lands inside a study


def add_parser(sub, name, common):
    p = sub.add_parser(
        name, help="one controller on one scenario; metrics printed, log saved", **common
    )
    p.add_argument("--scenario", required=True, help="built-in name or a .yaml file")
    p.add_argument(
        "--controller",
        required=True,
        help="a built-in or installed name, package.module:NAME or file.py:NAME",
    )
    p.add_argument(
        "--gains",
        default=None,
        help="a preset name or a .yaml gains file (default: the scenario's)",
    )
    add_duration(p, "simulated time in s (default: the scenario's)")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default: {DEFAULT_OUT})")
    p.add_argument(
        "--animation",
        default=None,
        metavar="FILE.html",
        help="also write the run as a self-contained Meshcat page (the arm and a ghost of the "
        "reference; opens without a network); for a campaign's sample, simulate "
        "--scenario <campaign>/samples/N.yaml --animation FILE.html replays it",
    )
    p.add_argument(
        "--check-integrator",
        type=duration_type,
        nargs="?",
        const=2.0,
        default=None,
        metavar="SECONDS",
        help="then rerun the first SECONDS (default 2) with a tight integrator "
        "(error-controlled RK5, accuracy 1e-9) and print the largest deviation "
        "of q; exit 1 when it exceeds 1e-3 deg",
    )
    return p


def check_not_a_study(out, scenario):
    """Refuses an --out that is a study's folder (its store's manifest, ``studies.store``) or
    whose <scenario>/ folder holds a reproduce study: replacing one of its logs would leave its
    records, metrics.md and figures describing other data."""
    from ..studies.store import KINDS

    for kind in KINDS:
        if os.path.lexists(os.path.join(out, f"{kind}.json")):
            raise ConfigError(
                f"--out {out} holds a {kind} study ({kind}.json) that a single run must not "
                "write into: choose another --out",
                path="--out",
            )
    folder = os.path.join(out, scenario)
    if os.path.isfile(os.path.join(folder, "metrics.md")):
        raise ConfigError(
            f"--out {out}: {folder} holds a reproduce study (metrics.md, figures) "
            "that this run's log would no longer match: choose another --out, or "
            "re-run the study with reproduce --scenario ... --controllers ...",
            path="--out",
        )


def check_no_links(out, scenario):
    """Refuses, as the studies do (``files.refuse_links``), a ``<out>/<scenario>`` folder that
    is a symbolic link or holds one: a run writes only inside the folder it is given."""
    from ..files import refuse_links

    folder = os.path.join(out, scenario)
    if os.path.islink(folder):
        raise ConfigError(
            f"--out {out!r}: {scenario} is a symbolic link (to {os.readlink(folder)!r}): a run "
            "writes only inside its folder and never follows a link; remove it or choose "
            "another --out",
            path="--out",
        )
    if os.path.isdir(folder):
        refuse_links(folder, "--out")


def replay_note(scenario_ref):
    """The note of a replayed stored scenario (a campaign's ``samples/<i>.yaml``) whose input
    files changed since it was written, or None."""
    from ..studies.identity import changed_since

    if not str(scenario_ref).endswith((".yaml", ".yml")):
        return None
    changed = changed_since(scenario_ref)
    if not changed:
        return None
    files = ", ".join(repr(p) for p in changed[:3])
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return (
        f"{scenario_ref} was written by a study whose input {files}{more} changed since: this "
        "run is not a replay of its stored row (restore the file to replay it)"
    )


def run(args) -> int:
    from ..files import writable_dir
    from ..loop.simulate import run_scenario
    from ..reporting.report import write_run_tables
    from ..reporting.tables import metrics_rows, rows_to_markdown
    from ..scenario import load_scenario, resolve_run

    run_spec = resolve_run(load_scenario(args.scenario), args.controller, args.gains, args.duration)
    scenario, name, duration = run_spec.scenario, run_spec.name, run_spec.duration
    check_not_a_study(args.out, scenario.name)
    check_no_links(args.out, scenario.name)
    writable_dir(args.out, "--out")
    if args.animation is not None:
        from ..reporting.animation import check_animation_path

        check_animation_path(args.animation)
    print(
        f"simulating {scenario.name} / {name} (gains {run_spec.gains_source}) for {duration:g} s",
        flush=True,
    )
    replayed = replay_note(args.scenario)
    for note in [*run_spec.notes, *([replayed] if replayed else [])]:
        print(f"note: {note}", flush=True)
    if args.check_integrator is None:
        from ..loop.first_run import first_run_check

        first_run_check(run_spec)
    result = run_scenario(run_spec, out_dir=args.out, out_field="--out")
    titles = {name: run_spec.title}
    _, metrics = write_run_tables(scenario, result, args.out, titles)
    print(rows_to_markdown(metrics_rows(scenario.name, metrics, run_spec.metrics, titles)))
    table = os.path.join(args.out, scenario.name, f"{name}.metrics.md")
    print(
        f"built in {result.build_time:.2f} s, simulated in {result.wall_time:.2f} s "
        f"({duration / result.wall_time:.1f}x real time); saved "
        f"{', '.join(result.paths)} and {table}"
    )
    if args.animation is not None:
        from ..reporting.animation import write_animation

        kept = [*result.paths, table]
        write_animation(args.animation, result.logs, scenario.plant, kept=kept)
        print(f"animation (the arm and a ghost of the reference) saved as {args.animation}")
    if args.check_integrator is not None:
        from ..loop.integrator_check import check_integrator

        check = check_integrator(run_spec, args.check_integrator, result.logs)
        print(check.report())
        return 0 if check.trusted else 1
    return 0
