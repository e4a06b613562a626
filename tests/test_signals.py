"""SIGINT and SIGTERM stop ``reproduce`` within seconds (10 s allowed, for a loaded CI
machine), end its workers, leave no partial or hidden file, say what was and was not finished;
running it again completes the study with the same bits as an uninterrupted run."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.loop.records import SIGNALS
from drake_cable_arm.loop.simulate import run_scenario
from drake_cable_arm.scenario import PAPER_SCENARIOS, load_scenario, resolve_run

CONTROLLERS = ("cnftsm_sta", "sm_sta", "nftsm_fast")
DURATION = "2"
ARGS = ["reproduce", "--duration", DURATION, "--no-figures", "--controllers", ",".join(CONTROLLERS)]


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
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_cable_arm", *ARGS, "--jobs", "2", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        for line in proc.stdout:  # the signal comes once a run is saved, others in flight
            if line.startswith("[1/9]"):
                break
        else:
            pytest.fail(f"reproduce ended early: {proc.stderr.read()}")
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
        proc.stdout.close()
        proc.stderr.close()
    assert code == 128 + signum
    assert len(stderr) == 1, stderr
    name = signal.Signals(signum).name
    assert stderr[0].startswith(f"drake-cable-arm: interrupted by {name}: ")
    assert "runs finished and saved in" in stderr[0] and "not finished: " in stderr[0]
    # The workers are gone with the parent (allow init a moment to reap them).
    for _ in range(50):
        if not alive_in_group(proc.pid):
            break
        time.sleep(0.1)
    assert not alive_in_group(proc.pid)
    assert_no_partial_file(out)
    # A run is saved when the store records it (after its files); a worker killed between
    # its npz and the parent's record leaves an npz that the re-run makes again.
    saved = len(list((out / "runs.parquet").glob("part-*.parquet")))
    assert 1 <= saved <= len(list(out.rglob("*.npz"))) < 9

    # The same command again loads what was saved and runs the rest.
    assert main([*ARGS, "--jobs", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count(": already saved, loaded") == saved
    assert "9 runs in" in printed and f"({saved} already saved, loaded)" in printed
    assert_no_partial_file(out)
    assert len(list(out.rglob("*.npz"))) == 9 and (out / "tables.md").is_file()
    # Bit for bit what one uninterrupted run gives, for a run saved before the signal and one
    # made by the re-run alike.
    for scenario in ("paper-experiment-1", "paper-simulation"):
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
