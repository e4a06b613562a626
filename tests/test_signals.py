"""SIGINT and SIGTERM stop ``reproduce`` within seconds (10 s allowed, for a loaded CI
machine), end its workers, leave no partial or hidden file, say what was and was not finished;
running it again completes the study with the same bits as an uninterrupted run (after the
signal to the parent alone: the harder case, its workers not signalled; the group's leaves the
same two saved runs, checked).

The study is sm_sta and the HELD plug-in (tests/data/held_controller.py) on the three paper
scenarios: the signal comes once two sm_sta runs are saved and both workers hold in a HELD
run, so what is finished at the signal does not depend on the machine's speed."""

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.loop.records import SIGNALS
from drake_cable_arm.loop.simulate import run_scenario
from drake_cable_arm.scenario import PAPER_SCENARIOS, load_scenario, resolve_run
from held import HELD_REF, holders, holding_env
from waiting import Lines, wait_for

CONTROLLERS = ("sm_sta", "held")  # the names their outputs are filed under
DURATION = "0.5"
ARGS = ["reproduce", "--duration", DURATION, "--no-figures", "--controllers", f"sm_sta,{HELD_REF}"]
RUNS = len(PAPER_SCENARIOS) * len(CONTROLLERS)


def alive_in_group(pgid):
    """Processes of the group that are still running (zombies, already ended, waiting for
    init to reap them, are not)."""
    out = subprocess.run(
        ["ps", "-o", "pid=,stat=", "-g", str(pgid)], capture_output=True, text=True
    ).stdout
    return [line.split()[0] for line in out.splitlines() if not line.split()[1].startswith("Z")]


def assert_no_partial_file(out):
    # Nothing hidden but the folder's lock, empty: its kernel lock went with the process.
    hidden = [p for p in out.rglob(".*") if p != out / ".lock"]
    assert not hidden, hidden
    assert (out / ".lock").read_text() == ""
    for name in PAPER_SCENARIOS:
        folder = out / name
        for c in CONTROLLERS:  # reproduce writes no CSV unless asked (--csv)
            assert not (folder / f"{c}.csv").exists()


@pytest.mark.parametrize(
    "signum, to_group",
    [(signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["SIGINT-to-the-group", "SIGTERM-to-the-parent"],
)
def test_signal_stops_reproduce_and_a_rerun_completes_it(tmp_path, capsys, signum, to_group):
    out, held = tmp_path / "out", tmp_path / "held"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_cable_arm", *ARGS, "--jobs", "2", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=holding_env(held),
    )
    printed = Lines(proc.stdout)
    try:
        # The runs go to the two workers in order, scenario by scenario (sm_sta, then HELD):
        # a worker that takes a HELD run holds, so both hold once the first two scenarios'
        # sm_sta runs are done, and the third's is never started.
        wait_for(lambda: len(holders(held)) == 2, "both workers in a HELD run")
        printed.wait_for(lambda line: line.startswith(f"[2/{RUNS}] "), "the second run saved")
        if to_group:
            os.killpg(proc.pid, signum)  # what Ctrl-C does
        else:
            os.kill(proc.pid, signum)  # a job scheduler stopping the parent only
        try:
            code = proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail(f"reproduce did not stop within 10 s of {signum!r}: {proc.stderr.read()}")
        stderr = proc.stderr.read().strip().splitlines()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        printed.text()  # its reader is done before the pipe is closed
        proc.stdout.close()
        proc.stderr.close()
    assert code == 128 + signum
    assert len(stderr) == 1, stderr
    name = signal.Signals(signum).name
    assert stderr[0].startswith(f"drake-cable-arm: interrupted by {name}: ")
    assert "runs finished and saved in" in stderr[0] and "not finished: " in stderr[0]
    # The workers are gone with the parent (init reaps them: not at once).
    wait_for(lambda: not alive_in_group(proc.pid), "the end of every worker")
    assert_no_partial_file(out)
    # A run is saved when the store records it (after its files): the two sm_sta runs.
    saved = len(list((out / "runs.parquet").glob("part-*.parquet")))
    assert saved == len(list(out.rglob("*.npz"))) == 2
    if to_group:
        return  # what is saved is the same either way: the parent-only case re-runs it

    # The same command again loads what was saved and runs the rest.
    assert main([*ARGS, "--jobs", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count(": already saved, loaded") == saved
    assert f"{RUNS} runs in" in printed and f"({saved} already saved, loaded)" in printed
    assert_no_partial_file(out)
    assert len(list(out.rglob("*.npz"))) == RUNS and (out / "tables.md").is_file()
    # Bit for bit what one uninterrupted run gives, for a run saved before the signal and one
    # made by the re-run alike.
    for scenario in (PAPER_SCENARIOS[0], PAPER_SCENARIOS[2]):
        fresh = run_scenario(
            resolve_run(load_scenario(scenario), "sm_sta", duration=float(DURATION))
        ).logs
        with np.load(out / scenario / "sm_sta.npz") as data:
            for key in ("t",) + SIGNALS:
                assert np.array_equal(data[key], fresh[key]), (scenario, key)


def test_a_signal_within_signals_held_is_handled_when_the_block_ends():
    """A signal that comes while a block holds them (a record written, a future's lock taken)
    is handled after the block, not inside it: not when the kernel blocks it for the main
    thread, and not when another thread took it and the main thread would run the Python
    handler at its next bytecode (simulated by calling the handler directly)."""
    from drake_cable_arm.files import signals_held
    from drake_cable_arm.studies.execution import Interrupted, interrupt_signals

    order = []
    with pytest.raises(Interrupted) as info:
        with interrupt_signals():
            with signals_held():
                os.kill(os.getpid(), signal.SIGTERM)  # blocked: pending for the main thread
                signal.getsignal(signal.SIGTERM)(signal.SIGTERM, None)  # deferred, returns
                order.append("block finished")
            order.append("after the block")  # the deferred signal raises before this
    assert order == ["block finished"]
    assert info.value.signum == signal.SIGTERM
    # Nothing is left deferred for a later block (it would stop the next job).
    from drake_cable_arm import files

    assert files._HOLD == {"depth": 0, "pending": []}
    with signals_held():
        pass
    # Outside a held block the handler raises at once.
    with pytest.raises(Interrupted):
        with interrupt_signals():
            signal.getsignal(signal.SIGINT)(signal.SIGINT, None)
