"""What the tests share: the model card's numbers and the closed-form planar 2-link arm.

Both are written here by hand from the model card, never taken from the package: they are the
oracle the link model, the plant and the benchmarks' hand-written loop are checked against.
Also the command-line helpers several test files use (``run_subprocess``, ``all_files``).
Test modules import them (``from conftest import ...``; pytest puts this folder on sys.path).
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# Model card, "Plant": links as uniform rods (mass kg, length m, centre of mass m from the
# joint, Izz about the centre of mass m l^2 / 12 kg m^2), gravity along -y.
M1, L1, LC1, I1 = 2.5, 0.30, 0.15, 0.01875
M2, L2, LC2, I2 = 1.2, 0.25, 0.125, 0.00625
GRAVITY = 9.81
# Motor and cable, eqs. (1), (3) (paper section V): J, Dm, Ks, Ds per joint.
J, DM, KS, DS = [0.5, 0.2], [0.1, 0.02], [2.0e4, 1.0e4], [50.0, 40.0]
# Link-side friction Fr = Fv q_d + Fc tanh(q_d / v_smooth).
FV, FC, V_SMOOTH = [0.5, 0.3], [0.3, 0.2], 0.01


def link2_bodies(payload_mass):
    """(mass, distance of the centre of mass from joint 2, Izz) of everything on link 2: the
    rod and, when payload_mass > 0, the payload as a point mass at the tip (l2)."""
    return [(M2, LC2, I2)] + ([(payload_mass, L2, 0.0)] if payload_mass > 0.0 else [])


def planar_2r(q, v, payload_mass=0.0, g=GRAVITY):
    """The planar 2-link arm of the card in closed form (q = 0 both links along +x, q2
    relative to link 1): M q_dd + C(q, v) v + G(q) = tau.

    Returns (M(q), C(q, v) v, G(q), the gravity potential V(q) (zero at y = 0), dM/dq2).
    """
    c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    c12, s12 = np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
    M = np.array([[I1 + M1 * LC1**2, 0.0], [0.0, 0.0]])
    dM = np.zeros((2, 2))
    Cv, G = np.zeros(2), np.array([M1 * g * LC1 * c1, 0.0])
    V = M1 * g * LC1 * s1
    for m, lc, inertia in link2_bodies(payload_mass):
        m12 = inertia + m * (lc**2 + L1 * lc * c2)
        M += [[inertia + m * (L1**2 + lc**2 + 2 * L1 * lc * c2), m12], [m12, inertia + m * lc**2]]
        dM += [[-2 * m * L1 * lc * s2, -m * L1 * lc * s2], [-m * L1 * lc * s2, 0.0]]
        h = -m * L1 * lc * s2
        Cv += [h * (2 * v[0] * v[1] + v[1] ** 2), -h * v[0] ** 2]
        G += m * g * np.array([L1 * c1 + lc * c12, lc * c12])
        V += m * g * (L1 * s1 + lc * s12)
    return M, Cv, G, V, dM


@pytest.fixture(scope="session", autouse=True)
def _integrator_check_cache(tmp_path_factory):
    """The first-run integrator checks (``loop.first_run``) cache into a folder of this test
    run, never the user's ~/.cache (subprocesses inherit it). Under xdist the workers share
    one, in the run's base folder (each worker's basetemp is a folder of it), so that a check
    is run once per run, not once per worker (an entry is written atomically); a test of the
    check itself points the variable at a folder of its own."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        folder = tmp_path_factory.getbasetemp().parent / "integrator-check-cache"
        folder.mkdir(exist_ok=True)
    else:
        folder = tmp_path_factory.mktemp("cache")
    os.environ["DRAKE_CABLE_ARM_CACHE"] = str(folder)


@pytest.fixture(scope="session")
def paper_logs():
    """``paper_logs(scenario, controller)``: the aligned logs of one whole built-in paper run
    (``run_scenario(resolve_run(...))``), computed once per test session and shared (the 15 s
    simulation study and the 40 s experiments are the suite's longest single runs). Treat
    the arrays as read-only."""
    from drake_cable_arm.loop.simulate import run_scenario
    from drake_cable_arm.scenario import load_scenario, resolve_run

    cache = {}

    def logs(scenario, controller):
        if (scenario, controller) not in cache:
            run = resolve_run(load_scenario(scenario), controller)
            result = run_scenario(run).logs
            for array in result.values():
                array.setflags(write=False)
            cache[scenario, controller] = (run, result)
        return cache[scenario, controller]

    return logs


# The dpi of the figures of the shared reproduced study (tests check a figure's size once at the
# default 300 dpi: tests/test_reproduce.py::test_a_figure_at_the_default_dpi_has_its_printed_size).
STUDY_DPI = 50


@pytest.fixture(scope="session")
def reproduced_study(tmp_path_factory):
    """``(folder, proc)``: the whole paper study reproduced once per test session, as a user
    runs it (a fresh interpreter, two worker processes, 0.2 s runs, figures at STUDY_DPI) into
    ``folder`` (``results`` alone in a folder of its own). Tests read it and never write into
    it: one that needs a folder of its own copies it (``shutil.copytree``). Tests using it
    share one xdist worker: mark them ``xdist_group("reproduced_study")``."""
    base = tmp_path_factory.mktemp("reproduced")
    folder = base / "results"
    proc = run_subprocess(
        "reproduce", "--out", folder, "--jobs", 2, "--duration", 0.2, "--dpi", STUDY_DPI, cwd=base
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return folder, proc


# The smallest valid study files and their command lines ({d}: the test's work folder), for the
# bad-input tables that make one of them wrong (tests/test_bad_input_study_files.py,
# tests/test_hostile_files.py, tests/test_hostile_messages.py).
CAMPAIGN = (
    "scenario: paper-experiment-1\n"
    "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
    "controllers: [sm_sta]\n"
)
MARGIN = "scenario: paper-simulation\ncontrollers: [sm_sta]\n"
TUNE = (
    "scenario: paper-experiment-1\n"
    "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
    "controller: cnftsm_sta\n"
    "search: {k1: [0.1, 10.0]}\n"
    "popsize: 3\n"
    "budget: 5\n"
)
CAMPAIGN_RUN = ["campaign", "{d}/c.yaml", "--out", "{d}/out", "--workers", "1", "--no-figures"]
MARGIN_RUN = ["margin", "{d}/m.yaml", "--out", "{d}/out", "--workers", "1", "--no-figures"]
TUNE_RUN = ["tune", "{d}/t.yaml", "--out", "{d}/out", "--workers", "1"]


def run_subprocess(*args, cwd):
    """The command as a user runs it: a fresh interpreter, its real exit code."""
    return subprocess.run(
        [sys.executable, "-m", "drake_cable_arm", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


class CommandHung(BaseException):
    """A command run by ``run_in_process`` still running at its timeout (a BaseException, so
    that no ``except Exception`` of the command swallows it): the test fails, as a hung
    subprocess fails ``run_subprocess`` by its timeout."""


# The modules of plug-in files (controllers/registry.py names them so): a fresh interpreter
# loads each file anew, and so does a command run in this process.
PLUGIN_MODULES = "_drake_cable_arm_plugin_"


def run_in_process(*args, cwd, timeout=300):
    """The command run by ``cli.main`` in this process, from the folder ``cwd``: what a test
    whose point is not the process boundary checks (its exit code, what it printed, its files)
    without the start of a fresh interpreter. Returns what ``run_subprocess`` does (returncode,
    stdout, stderr), and catches what a fresh interpreter would print or do:

    - stderr holds the warnings the command lets through (its DeprecationWarnings for a
      plug-in's old paths; every other warning is still an error, as everywhere in the suite)
      and what is logged at WARNING and above to the root logger (Drake's messages among
      them), as Python's last-resort handler prints them in a fresh interpreter;
    - a ``sys.exit`` gives its exit code; an uncaught exception propagates (the test fails
      with its traceback, where a subprocess would print it and exit 1);
    - plug-in files are loaded anew (their import-time warnings printed again), as each fresh
      interpreter does; what this process had loaded is back afterwards;
    - a command still running after ``timeout`` seconds raises CommandHung (the bound a
      subprocess gets from its timeout)."""
    import contextlib
    import io
    import logging
    import signal
    import threading
    import warnings
    from types import SimpleNamespace

    from drake_cable_arm.cli import main
    from drake_cable_arm.controllers import registry

    out, err = io.StringIO(), io.StringIO()

    def show(message, category, filename, lineno, file=None, line=None):
        err.write(warnings.formatwarning(message, category, filename, lineno, line))

    def hung(signum, frame):
        raise CommandHung(f"{' '.join(map(str, args))}: still running after {timeout} s")

    handler = logging.StreamHandler(err)
    handler.setLevel(logging.WARNING)
    loaded = {k: sys.modules.pop(k) for k in list(sys.modules) if k.startswith(PLUGIN_MODULES)}
    resolved = dict(registry._RESOLVED)
    registry._RESOLVED.clear()
    registry._resolve.cache_clear()
    alarm = timeout is not None and threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGALRM, hung) if alarm else None
    logging.getLogger().addHandler(handler)
    try:
        with contextlib.ExitStack() as stack:
            stack.enter_context(contextlib.chdir(cwd))
            stack.enter_context(contextlib.redirect_stdout(out))
            stack.enter_context(contextlib.redirect_stderr(err))
            stack.enter_context(warnings.catch_warnings())
            warnings.showwarning = show
            if alarm:
                signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                code = main([str(a) for a in args])
            except SystemExit as done:  # as the interpreter turns it into an exit code
                code = done.code if isinstance(done.code, int) else 0 if done.code is None else 1
                if not isinstance(done.code, int | None):
                    print(done.code, file=sys.stderr)
            finally:
                if alarm:
                    signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        if alarm:
            signal.signal(signal.SIGALRM, previous)
        logging.getLogger().removeHandler(handler)
        for name in [k for k in sys.modules if k.startswith(PLUGIN_MODULES)]:
            del sys.modules[name]
        sys.modules.update(loaded)
        registry._RESOLVED.clear()
        registry._RESOLVED.update(resolved)
        registry._resolve.cache_clear()
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def all_files(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*") if p.is_file())


def asymmetric_cnftsm_gains(L=1e-3):
    """Proposed-controller gains that differ per joint on purpose (a test that mixes up the
    joints cannot pass), TDE delay L in s: shared by the law, TDE-step and controller tests."""
    from drake_cable_arm.controllers.cnftsm_sta import CnftsmStaGains

    return CnftsmStaGains(
        eta1=[1.5, 0.7],
        eta2=[0.5, 2.0],
        alpha=[0.8, 0.6],
        mu=[0.1, 0.2],
        k1=[4.0, 1.2],
        k2=[0.1, 0.35],
        k3=[1.0, 0.2],
        k4=[2.0, 1.5],
        Mbar=[0.12, 0.011],
        L=L,
    )


def _chromium(page, width, height, *args, budget_ms=20000):
    """Headless Chromium (WebGL in software, a fresh profile, no network of its own) run on
    ``page`` (a file) at a ``width`` x ``height`` window with ``args``; the finished process.
    Skips the test, saying why, only when no Chromium can be had (``.ci/run`` installs it
    where missing)."""
    import shutil
    import tempfile

    import pytest

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("chromium is not installed (.ci/run installs it: apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        proc = subprocess.run(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--use-gl=swiftshader",
                "--enable-unsafe-swiftshader",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={profile}",
                f"--window-size={width},{height}",
                # A wall-clock cap on the page load: a virtual-time budget can wait for ever on
                # a page that keeps animating (measured: hung 600 s under a full test run).
                f"--timeout={budget_ms}",
                *args,
                Path(page).resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
    return proc


def chromium_screenshot(page, png, width=900, height=700, budget_ms=20000):
    """Renders ``page`` (a file) in headless Chromium into ``png`` and returns the image as an
    H x W x 3 float array."""
    import matplotlib.image

    proc = _chromium(page, width, height, f"--screenshot={png}", budget_ms=budget_ms)
    assert proc.returncode == 0 and Path(png).is_file(), proc.stderr[-2000:]
    return matplotlib.image.imread(str(png))[:, :, :3]


def chromium_measure(page, expression, width=1280, height=900):
    """The value of the JavaScript ``expression`` on ``page`` (a static file: no animation)
    once it has loaded, in headless Chromium at a ``width`` x ``height`` window, as a string.

    The page is copied beside itself (its relative links still resolve) with a script that
    writes the value into the document's title when the page has loaded; Chromium's
    ``--dump-dom`` prints the document after the load."""
    import html
    import re

    page = Path(page)
    probe = page.with_name(f".measure-{page.name}")
    script = (
        "<script>window.addEventListener('load', function () { document.title = "
        f"'measured:' + String({expression}); }});</script>"
    )
    probe.write_text(page.read_text().replace("</body>", script + "</body>", 1))
    try:
        proc = _chromium(probe, width, height, "--dump-dom", "--virtual-time-budget=5000")
    finally:
        probe.unlink()
    found = re.search(r"<title>measured:([^<]*)</title>", proc.stdout)
    assert proc.returncode == 0 and found, proc.stderr[-2000:]
    return html.unescape(found.group(1))


def one_error_line(capsys):
    """The one line a refused command printed on stderr (no traceback)."""
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    return lines[0]


def files_under(folder):
    """Every file below ``folder``, as sorted relative paths."""
    return sorted(
        os.path.relpath(os.path.join(d, f), folder)
        for d, _, names in os.walk(folder)
        for f in names
    )


def substitute(text, subs):
    """``text`` with each key of ``subs`` replaced by its value."""
    for key, value in subs.items():
        text = text.replace(key, value)
    return text


# Real-time bridge processes (deadlines on the wall clock): `make test` runs them alone, after
# the rest has run on two xdist workers.
SERIAL_FILES = {"test_bridge_realtime.py"}
# `make quick` leaves these out (marked slow): whole studies, commands in fresh interpreters,
# pools, Chromium, the long paper runs. What is left checks the systems, laws, schemas and
# bad input in this process.
SLOW_FILES = {
    "test_animation.py",
    "test_bad_input_studies.py",
    "test_bad_input_study_files.py",
    "test_campaign.py",
    "test_campaign_figures.py",
    "test_cli.py",
    "test_closed_loop.py",
    "test_controller_titles.py",
    "test_docs_outputs.py",
    "test_drake_ports.py",
    "test_every_study_kind.py",
    "test_failure_cause.py",
    "test_figures.py",
    "test_first_run.py",
    "test_hostile_files.py",
    "test_hostile_signals.py",
    "test_identify.py",
    "test_margin.py",
    "test_margin_verdicts.py",
    "test_one_run.py",
    "test_paper_results_kept.py",
    "test_plugin_api.py",
    "test_plugins.py",
    "test_realistic_loop.py",
    "test_reproduce.py",
    "test_reproduce_replicates.py",
    "test_signals.py",
    "test_statistics.py",
    "test_study_pages.py",
    "test_three_joint_arm.py",
    "test_tune.py",
    "test_tune_convergence.py",
}


def pytest_ignore_collect(collection_path, config):
    """``-m serial`` (make test's second step) imports only the files of SERIAL_FILES: the
    serial mark is theirs alone (pytest_collection_modifyitems refuses it elsewhere), and
    importing the other modules to find no serial test in them took 27 s of the step's 41 on a
    loaded machine. Other runs collect as pytest does (None)."""
    name = collection_path.name
    serial_step = config.getoption("markexpr") == "serial"
    if serial_step and name.startswith("test_") and name.endswith(".py"):
        if name not in SERIAL_FILES:
            return True
    return None


@pytest.hookimpl(tryfirst=True)  # before xdist's loadgroup reads the groups
def pytest_collection_modifyitems(config, items):
    """Marks the real-time tests serial, the files of SLOW_FILES slow, and keeps on one xdist
    worker the tests of a module that share a module- or class-scoped fixture (else each
    worker that gets one of them computes the fixture again).

    Then orders the tests the longest work first: the slow groups (one unit of xdist's work
    each, sent to one worker whole), the other slow tests, then the many fast ones. xdist
    hands the units out in this order (``make test`` passes ``--no-loadscope-reorder``) as
    the workers ask for more, so the fast tests at the end fill whichever worker is ahead and
    the two end together; a long group sent last would keep one worker busy alone."""
    for item in items:
        if item.path.name in SERIAL_FILES:
            item.add_marker(pytest.mark.serial)
        elif item.get_closest_marker("serial") is not None:  # `-m serial` would not see it
            raise pytest.UsageError(f"{item.nodeid}: list its file in SERIAL_FILES instead")
        if item.path.name in SLOW_FILES | SERIAL_FILES:
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("xdist_group") is None and _shares_a_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    items.sort(key=_longest_first)  # stable: within a rank, the collection's order


def _longest_first(item):
    slow = item.get_closest_marker("slow") is not None
    grouped = item.get_closest_marker("xdist_group") is not None
    return (not slow, not grouped)


def _shares_a_fixture(item):
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(
        d.scope in ("module", "class", "package")
        for defs in info.name2fixturedefs.values()
        for d in defs
    )
