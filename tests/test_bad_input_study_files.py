"""Bad study input, table-driven: campaign and tune files, plug-ins and gains files checked by
the same strict loader as scenario files. Every row is a set of files, a command line, the exit
code and a fragment of the one line it must print; every row is refused before anything runs
(``--out`` stays empty). Each row runs in this process (``conftest.run_in_process``: stderr as a
fresh interpreter's, under a timeout)."""

import pytest

from conftest import CAMPAIGN, CAMPAIGN_RUN, TUNE, TUNE_RUN, files_under, run_in_process, substitute

# --- The study engines, plug-ins and gains files (issue 22), in this process -------------
# (id, {file name: text} written into the work folder, argv ({d}: that folder), exit code,
# fragment of the one line). Every row is refused before anything runs: --out stays empty.

BOMB = "".join(
    [f"x0: &x0 [{', '.join(['1.0'] * 9)}]\n"]
    + [f"x{i + 1}: &x{i + 1} [{', '.join([f'*x{i}'] * 9)}]\n" for i in range(8)]
)
DUCK = (
    "class Spec:\n    law = None\n    gains_type = dict\n    presets = {}\n    title = 't'\n"
    "X = Spec()\n"
)
SIM = ["simulate", "--scenario", "paper-simulation", "--duration", "0.05", "--out", "{d}/out"]

STUDY_ROWS = [
    # Specs checked like scenarios: the same loader, duplicate keys, tabs, numbers, aliases.
    (
        "campaign-duplicate-key",
        {"c.yaml": CAMPAIGN + "samples: 2\nsamples: 3\n"},
        CAMPAIGN_RUN,
        2,
        "line 5, column 1: duplicate key 'samples' (also on line 4)",
    ),
    ("campaign-tab", {"c.yaml": CAMPAIGN + "seed:\t3\n"}, CAMPAIGN_RUN, 2, "a tab character"),
    (
        "campaign-syntax",
        {"c.yaml": CAMPAIGN + "grid: {a: [1\n"},
        CAMPAIGN_RUN,
        2,
        "campaign file '{d}/c.yaml': line 5, column 1",
    ),
    (
        "tune-duplicate-key",
        {"t.yaml": TUNE + "budget: 7\n"},
        TUNE_RUN,
        2,
        "duplicate key 'budget' (also on line 6)",
    ),
    ("tune-tab", {"t.yaml": TUNE + "seed:\t3\n"}, TUNE_RUN, 2, "a tab character"),
    (
        "margin-duplicate-key",
        {"m.yaml": "scenario: paper-simulation\nscenario: paper-simulation\n"},
        ["margin", "{d}/m.yaml", "--out", "{d}/out"],
        2,
        "margin file '{d}/m.yaml': line 2, column 1: duplicate key 'scenario' (also on line 1)",
    ),
    (
        "gains-duplicate-key",
        {"g.yaml": "k1: 1.0\nk1: 2.0\n"},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml': line 2, column 1: duplicate key 'k1'",
    ),
    (
        "number-spellings",  # 1e9 is a number (then out of bounds), not "must be a number"
        {"c.yaml": CAMPAIGN + "samples: 1e9\n"},
        CAMPAIGN_RUN,
        2,
        "samples = 1000000000 must be a whole number in [1, 100000]",
    ),
    (
        "alias-bomb-campaign-samples",
        {"c.yaml": CAMPAIGN + BOMB + "samples: *x8\n"},
        CAMPAIGN_RUN,
        2,
        "aliases expand to more than 100000 values",
    ),
    (
        "alias-bomb-gains-k1",
        {"g.yaml": BOMB + "k1: *x8\n"},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml': line 6: its aliases expand to more than 100000 values",
    ),
    (
        "alias-bomb-scenario-duration",
        {"s.yaml": BOMB.replace("x", "d") + "duration: *d8\n"},
        ["simulate", "--scenario", "{d}/s.yaml", "--controller", "sm_sta", "--out", "{d}/out"],
        2,
        "scenario file '{d}/s.yaml': line 6: its aliases expand",
    ),
    (
        "gains-file-too-large",
        {"g.yaml": "k1: 1.0\n" + "# padding\n" * 120_000},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml' is 1.2 MB: at most 1 MB is read",
    ),
    # Every size field bounded by a stated limit.
    (
        "samples-1e9",
        {"c.yaml": CAMPAIGN + "samples: 1000000000\n"},
        CAMPAIGN_RUN,
        2,
        "samples = 1000000000 must be a whole number in [1, 100000]",
    ),
    (
        "grid-too-large",
        {"c.yaml": CAMPAIGN + "grid: {seed: [" + ", ".join(map(str, range(20_000))) + "]}\n"},
        CAMPAIGN_RUN,
        2,
        "grid has more than 10000 points",
    ),
    (
        "runs-too-many",
        {"c.yaml": CAMPAIGN + "samples: 100000\ngrid: {seed: [1, 2]}\n"},
        CAMPAIGN_RUN,
        2,
        "= 200000 runs is too many: at most 100000",
    ),
    (
        "robust-samples-1e8",
        {"t.yaml": TUNE + "robust: {samples: 100000000}\n"},
        TUNE_RUN,
        2,
        "robust.samples = 100000000 must be a whole number in [0, 10000]",
    ),
    (
        "held-out-samples-1e8",
        {
            "t.yaml": TUNE
            + "robust: {samples: 1, vary: {plant.payload_mass: !Uniform {min: 0, max: 1}}}\n"
            + "held_out: {samples: 100000000, seed: 9}\n"
        },
        TUNE_RUN,
        2,
        "held_out.samples = 100000000 must be a whole number in [1, 10000]",
    ),
    (
        "max-tries-1e9",
        {"t.yaml": TUNE + "max_tries: 1e9\n"},
        TUNE_RUN,
        2,
        "max_tries = 1000000000 must be a whole number in [1, 10000]",
    ),
    (
        "budget-1e9",
        {"t.yaml": TUNE.replace("budget: 5", "budget: 1e9")},
        TUNE_RUN,
        2,
        "[1, 100000]",
    ),
    (
        "popsize-2",  # pycma's tell needs three candidates: refused before anything runs
        {"t.yaml": TUNE.replace("popsize: 3", "popsize: 2")},
        TUNE_RUN,
        2,
        "popsize = 2 must be a whole number in [3, 1000]",
    ),
    (
        "budget-option",
        {"t.yaml": TUNE},
        TUNE_RUN + ["--budget", "1000000000"],
        2,
        "--budget 1000000000 is not allowed: at most 100000 simulations",
    ),
    # Overlapping paths: one would silently replace the other.
    (
        "grid-over-vary",
        {
            "c.yaml": CAMPAIGN
            + "vary: {plant.motor.Ks: !UniformVector {min: [1.0e4, 1.0e4], max: [2.0e4, 2.0e4]}}\n"
            + "grid:\n  plant.motor.Ks[0]: [1.5e4, 2.5e4]\n"
        },
        CAMPAIGN_RUN,
        2,
        "vary.plant.motor.Ks overlaps grid.plant.motor.Ks[0]",
    ),
    (
        "set-under-grid",
        {"c.yaml": CAMPAIGN + "grid: {duration: [0.05, 0.1]}\n"},
        CAMPAIGN_RUN,
        2,
        "grid.duration overlaps set.duration",
    ),
    # Plug-ins contained: every exception at import is one line naming the file.
    *[
        (
            f"plugin-{kind}",
            {"p.py": code},
            SIM + ["--controller", "{d}/p.py:X"],
            2,
            f"the plug-in file '{{d}}/p.py' fails to load: {fragment}",
        )
        for kind, code, fragment in [
            ("raises", "raise RuntimeError('no robot here')\n", "RuntimeError: no robot here"),
            ("syntax-error", "def f(:\n", "SyntaxError: invalid syntax"),
            ("sys-exit", "import sys\nsys.exit(0)\n", "it calls sys.exit(0) at import"),
            ("keyboard-interrupt", "raise KeyboardInterrupt\n", "KeyboardInterrupt (line 1"),
            ("divides-by-zero", "x = 1 / 0\n", "ZeroDivisionError: division by zero"),
        ]
    ],
    (
        "plugin-in-campaign",
        {"p.py": "raise RuntimeError('boom')\n", "c.yaml": CAMPAIGN.replace("sm_sta", "p.py:X")},
        CAMPAIGN_RUN,
        2,
        "controllers[0]: controller = 'p.py:X': the plug-in file",
    ),
    (
        "plugin-duck-typed",
        {"p.py": DUCK},
        SIM + ["--controller", "{d}/p.py:X"],
        2,
        "presets = {} must be a non-empty mapping",
    ),
    # Nothing outside --out.
    (
        "figure-prefix-escapes",
        {"s.yaml": "base: paper-simulation\nfigure_prefix: ../../fig_escape\n"},
        ["reproduce", "--scenario", "{d}/s.yaml", "--controller", "sm_sta", "--out", "{d}/out"],
        2,
        "figure_prefix = '../../fig_escape' is not allowed: it names the figure files",
    ),
    # Honest outcomes and option errors by the option's name and units.
    (
        "search-outside-limits",
        {"t.yaml": TUNE.replace("k1: [0.1, 10.0]", "k1: [-10.0, -1.0]")},
        TUNE_RUN,
        2,
        "search.k1 = [-10, -1]: no value of the range is allowed",
    ),
    (
        "watchdog-ms",
        {},
        ["hardware-sim", "--scenario", "paper-simulation", "--watchdog-ms", "0.5"],
        2,
        "--watchdog-ms 0.5 is not allowed: at least one controller period, 1 ms",
    ),
    (
        "scheduler-timeout",
        {"c.yaml": CAMPAIGN},
        CAMPAIGN_RUN + ["--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "0"],
        2,
        "--scheduler-timeout 0.0 is not allowed",
    ),
]


@pytest.mark.parametrize(
    "files, argv, code, fragment",
    [pytest.param(f, a, c, m, id=i) for i, f, a, c, m in STUDY_ROWS],
)
def test_bad_study_input(tmp_path, files, argv, code, fragment):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    subs = {"{d}": str(tmp_path)}
    done = run_in_process(*[substitute(a, subs) for a in argv], cwd=tmp_path, timeout=120)
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert substitute(fragment, subs) in line, line
    out = tmp_path / "out"
    assert not out.exists() or files_under(out) == [], files_under(out)
