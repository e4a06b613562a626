"""A study's folder under faults and races, and engines that never wait for ever (issue 22).

Folder rows run campaigns of one 0.05 s run in this process (``conftest.run_in_process``): a
second run into a held folder, a stale lock, a planted link, an edited input, a damaged or
foreign part, a damaged ``samples/<i>.yaml`` or ``campaign.json``. Process rows run the command
as a user does, each under a ``timeout`` that is its bound (a hang fails the test): two
campaigns started into one folder at once, a killed pool worker, a signal while the workers
spawn, the only Dask worker lost mid-run. In this process under the same bound, the scheduler
and the worker in processes of their own: a scheduler without workers (the command), a result
lost with its worker while fetched (the pool); each leaves no client open.
(A Dask address that never answers: tests/test_hostile_messages.py, in this process too.)
"""

import contextlib
import gc
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import threading
from pathlib import Path
from types import SimpleNamespace

import pyarrow.parquet as pq
import pytest

from conftest import all_files, run_in_process
from drake_cable_arm.errors import RunStopped
from drake_cable_arm.files import FolderLock, inside
from held import HELD_REF, holders, holding_env
from waiting import Lines, running, wait_for

ONE_RUN = (
    "scenario: paper-experiment-1\n"
    "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
    "controllers: [sm_sta]\n"
)
RUN = ["--workers", "1", "--no-figures"]


def campaign(folder, text=ONE_RUN, name="c.yaml"):
    path = Path(folder) / name
    path.write_text(text)
    return str(path)


def run(spec, out):
    """The campaign in this process (conftest.run_in_process), from the spec's folder: its exit
    code and what it printed (stdout, stderr)."""
    done = run_in_process("campaign", spec, "--out", out, *RUN, cwd=Path(spec).parent)
    return done.returncode, done


def error_line(captured):
    lines = captured.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.stderr, captured.stderr
    return lines[0]


# --- one folder, one study ---------------------------------------------------------------


def test_a_held_folder_refuses_a_second_run_and_a_stale_lock_is_taken_over(tmp_path):
    spec, out = campaign(tmp_path), tmp_path / "out"
    with FolderLock(out):
        code, captured = run(spec, out)
        assert code == 2
        line = error_line(captured)
        assert f"--out '{out}' is in use by another run (pid {os.getpid()} since" in line
    assert all_files(out) == [".lock"]  # the refused run wrote nothing
    # A killed run leaves its .lock (pid and time) but no kernel lock: the next run goes on.
    (out / ".lock").write_text("pid 999999 since 00:00:00")
    code, captured = run(spec, out)
    assert code == 0, captured.stderr
    assert pq.read_table(out / "runs.parquet").num_rows == 1


def test_a_planted_link_inside_out_is_refused_not_followed(tmp_path):
    spec, out, elsewhere = campaign(tmp_path), tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    os.symlink(elsewhere, out / "samples")
    code, captured = run(spec, out)
    assert code == 2
    assert "holds a symbolic link 'samples'" in error_line(captured)
    assert list(elsewhere.iterdir()) == []


def test_study_folder_names_stay_inside_out(tmp_path):
    assert inside(str(tmp_path), "tde_pd") == os.path.join(str(tmp_path), "tde_pd")
    for name in ("/abs/plugin.py:X", "../escape", "a/../../b"):
        with pytest.raises(ValueError, match="would be written outside"):
            inside(str(tmp_path), name)


@pytest.mark.parametrize("edited", ["gains file", "plug-in"])
def test_an_edited_input_refuses_to_resume(tmp_path, edited):
    """The study's identity holds the content of the files it reads: resuming after an edit
    would mix rows of two inputs."""
    gains = tmp_path / "g.yaml"
    gains.write_text("preset: paper-experiment\nk1: [2.0]\n")
    plugin = tmp_path / "tde_pd.py"
    shutil.copy(Path(__file__).parents[1] / "examples" / "tde_pd.py", plugin)
    if edited == "gains file":
        text = ONE_RUN.replace("sm_sta", "cnftsm_sta") + "samples: 2\n"
        text = text.replace("metrics.windows", "gains: g.yaml, metrics.windows")
    else:
        text = ONE_RUN.replace("sm_sta", f"{plugin}:TDE_PD") + "samples: 2\n"
    spec, out = campaign(tmp_path, text), tmp_path / "out"
    code, captured = run(spec, out)
    assert code == 0, captured.stderr
    if edited == "gains file":
        gains.write_text("preset: paper-experiment\nk1: [3.0]\n")
    else:
        plugin.write_text(plugin.read_text() + "\n# edited\n")
    code, captured = run(spec, out)
    assert code == 2
    line = error_line(captured)
    edited_path = gains if edited == "gains file" else plugin
    assert f"holds campaign c run with other content of '{edited_path}' (edited since)" in line


def test_resume_refuses_foreign_damaged_and_incomplete_parts_by_name(tmp_path):
    spec_a = campaign(tmp_path, ONE_RUN + "seed: 1\n", "a.yaml")
    spec_b = campaign(tmp_path, ONE_RUN + "seed: 2\n", "b.yaml")
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    for spec, out in ((spec_a, out_a), (spec_b, out_b)):
        assert run(spec, out)[0] == 0
    (part_a,) = (out_a / "runs.parquet").iterdir()
    (part_b,) = (out_b / "runs.parquet").iterdir()
    good = part_a.read_bytes()

    foreign = out_a / "runs.parquet" / "part-foreign.parquet"
    shutil.copy(part_b, foreign)
    code, captured = run(spec_a, out_a)
    assert code == 2
    assert "runs.parquet/part-foreign.parquet is not a part of this campaign" in error_line(
        captured
    )
    foreign.unlink()

    table = pq.read_table(part_a)
    pq.write_table(table.drop_columns(["rmse_deg_w0_j1"]), part_a)  # keeps the metadata
    code, captured = run(spec_a, out_a)
    assert code == 2
    assert "runs.parquet/part-all.parquet lacks the columns rmse_deg_w0_j1" in error_line(captured)

    part_a.write_bytes(good[: len(good) // 2])
    code, captured = run(spec_a, out_a)
    assert code == 2
    assert "runs.parquet/part-all.parquet is damaged" in error_line(captured)

    part_a.write_bytes(good)
    (out_a / "campaign.json").write_text("{")
    code, captured = run(spec_a, out_a)
    assert code == 2
    assert "campaign.json is damaged" in error_line(captured)


def test_a_damaged_sample_file_is_rewritten_from_the_plan(tmp_path):
    spec, out = campaign(tmp_path, ONE_RUN + "samples: 2\n"), tmp_path / "out"
    assert run(spec, out)[0] == 0
    sample = out / "samples" / "1.yaml"
    good = sample.read_text()
    sample.write_text("duration: [broken\n")
    code, captured = run(spec, out)
    assert code == 0, captured.stderr
    assert "rewrote samples/1.yaml: it differed from this campaign's plan" in captured.stdout
    assert sample.read_text() == good


def test_a_tune_with_no_feasible_candidate_or_no_move_has_no_answer():
    from drake_cable_arm.studies.tune.run import check_outcome

    class Problem:
        class spec:
            controller = "cnftsm_sta"

        start = {}

        def refusal(self, mapping):
            return "gain condition fails"

    def rows(start_ok):
        head = [{"generation": 0, "candidate": 0, "feasible": start_ok, "refused": ""}]
        return head + [
            {"generation": 1, "candidate": k, "feasible": False, "refused": "outside the range"}
            for k in (1, 2, 3)
        ]

    with pytest.raises(RunStopped, match="no candidate is feasible, the start neither"):
        check_outcome(Problem(), rows(False))
    with pytest.raises(RunStopped, match="the search could not move: all 3 candidates"):
        check_outcome(Problem(), rows(True))
    ok = rows(True)
    ok[1]["feasible"] = True
    check_outcome(Problem(), ok)  # one feasible candidate: an answer


# --- races and engines, through processes ------------------------------------------------


def command(*args):
    return [sys.executable, "-m", "drake_cable_arm", *map(str, args)]


def test_two_campaigns_started_into_one_folder_at_once_leave_one_study(tmp_path):
    specs = [campaign(tmp_path, ONE_RUN + f"samples: 2\nseed: {s}\n", f"c{s}.yaml") for s in (1, 2)]
    out = tmp_path / "out"
    procs = [
        subprocess.Popen(
            command("campaign", s, "--out", out, *RUN),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for s in specs
    ]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "is in use by another run" in loser or "holds a different campaign" in loser, loser
    held = json.loads((out / "campaign.json").read_text())["hash"]
    for part in (out / "runs.parquet").iterdir():
        assert pq.read_schema(part).metadata[b"study"].decode() == held
    assert pq.read_table(out / "runs.parquet").num_rows == 2  # exactly one study's rows


@pytest.mark.slow
def test_a_killed_pool_worker_is_reported_and_resumable(tmp_path):
    # The HELD runs hold in their workers (tests/held.py, HELD_REF): the worker killed is
    # one running a task, whatever the machine's speed; the same command again runs them out.
    text = (
        "scenario: paper-experiment-1\nset: {duration: 0.2, metrics.windows: [[0.0, 0.2]]}\n"
        f"controllers: [sm_sta, '{HELD_REF}']\nsamples: 2\n"
    )
    spec, out, held = campaign(tmp_path, text), tmp_path / "out", tmp_path / "held"
    cmd = command("campaign", spec, "--out", out, "--workers", "2", "--no-figures")
    with subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=holding_env(held)
    ) as proc:
        progress = Lines(proc.stderr)
        try:
            progress.wait_for(lambda line: line.startswith("[1/4] "), "the first row")  # kept
            worker = wait_for(lambda: holders(held), "a worker running a HELD task")[0]
            os.kill(worker, signal.SIGKILL)
            code = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        err = progress.text()
    assert code == 3, err
    assert f"a worker process (pid {worker}) was killed by SIGKILL while running" in err
    # The same command again (here, on one worker: what resumes is the folder, not the pool).
    code, captured = run(spec, out)
    assert code == 0, captured.stderr
    assert "already in" in captured.stdout and "resuming" in captured.stdout
    assert pq.read_table(out / "runs.parquet").num_rows == 4


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_workers_spawn_stops_the_job(tmp_path, signum):
    # Each spawned worker holds while it prepares (it runs the script as __mp_main__ before
    # the pool's initializer): the signal comes while the pool is starting, for certain.
    held = tmp_path / "held"
    script = tmp_path / "spawn.py"
    script.write_text(
        textwrap.dedent(
            f"""\
            if __name__ == "__mp_main__":  # first: a worker holds before any slow import
                from held import hold
                hold({str(held)!r})
            import os, signal, sys, time
            from drake_cable_arm.studies.execution import Interrupted, TaskPool, interrupt_signals
            if __name__ == "__main__":
                try:
                    with interrupt_signals():
                        with TaskPool(8) as pool:
                            print("started", flush=True)
                            pool.map(time.sleep, [(0.01,)] * 8)
                except Interrupted as err:
                    print("interrupted", err.signame, flush=True)
                    sys.exit(err.exit_code)
            """
        )
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=holding_env(held),
    )
    try:
        spawning = wait_for(lambda: holders(held), "a pool worker being spawned")
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + signum, (out, err)
    assert f"interrupted {signal.Signals(signum).name}" in out
    assert "started" not in out  # it came before the pool was up
    # The workers being spawned are ended with the pool (init reaps them: not at once).
    wait_for(lambda: not [p for p in spawning + holders(held) if running(p)], "the workers' end")


@pytest.fixture
def scheduler(tmp_path):
    """A Dask scheduler of our own on 127.0.0.1 (no workers), ended afterwards."""
    log = open(tmp_path / "scheduler.log", "w")  # noqa: SIM115 - closed below
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", str(port), "--no-dashboard"],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=holding_env(tmp_path / "held"),  # it unpickles the tasks too (tests/held.py)
    )  # fmt: skip
    address = f"tcp://127.0.0.1:{port}"
    wait_for(lambda: _listening(port), f"the scheduler listening on {port}")
    yield address
    proc.terminate()
    proc.wait(timeout=30)
    log.close()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port):
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_a_scheduler_without_workers_is_refused_saying_how_many_arrived(tmp_path, scheduler):
    # The command in this process (its client is what waits; the scheduler is a process of
    # its own), under the same bound as a subprocess: run_in_process's timeout.
    done = run_in_process(
        "campaign", campaign(tmp_path), "--out", tmp_path / "out", "--no-figures",
        "--scheduler", scheduler, "--scheduler-timeout", "2", cwd=tmp_path, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "no worker joined the scheduler within 2 s (0 arrived)" in done.stderr
    assert "Traceback" not in done.stderr
    assert open_clients() == []


def lose_the_worker(scheduler, held, what, run):
    """Calls ``run()`` (a process or this one's pool using ``scheduler``) with a worker
    process of its own, killed from a thread of this process once a task holds on it in
    ``held`` (``what``: which); returns what ``run()`` returned."""
    with dask_worker(scheduler, held) as worker:

        def kill_it():
            wait_for(lambda: holders(held), what)
            worker.kill()

        killer = threading.Thread(target=kill_it, daemon=True)
        killer.start()
        try:
            result = run()
        finally:
            killer.join(timeout=60)
        assert holders(held) == [worker.pid], result
    assert open_clients() == []
    return result


def in_a_process(args, held):
    """A ``run`` for lose_the_worker: ``args`` as a process whose HELD runs hold in ``held``;
    its exit code and stderr, the exit bounded by a timeout."""

    def run():
        with subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            env=holding_env(held),
        ) as proc:  # fmt: skip
            try:
                _, err = proc.communicate(timeout=120)
            finally:
                if proc.poll() is None:
                    proc.kill()
        return SimpleNamespace(returncode=proc.returncode, stderr=err)

    return run


def open_clients():
    """The Dask clients of this process not closed: none once a run has ended (a client left
    open retries a lost scheduler, and logs so, for as long as the process lives). Collects
    first: a client's abandoned gather task says "never retrieved" here, not in another test."""
    from distributed import Client

    gc.collect()
    return [c for c in gc.get_objects() if isinstance(c, Client) and c.status != "closed"]


@contextlib.contextmanager
def dask_worker(scheduler, held):
    """A Dask worker process of ``scheduler``'s, joined (its tasks hold in ``held``); ended
    afterwards."""
    worker = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", scheduler, "--nthreads", "1",
         "--no-nanny"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=holding_env(held),
    )  # fmt: skip
    said = Lines(worker.stderr)
    try:
        said.wait_for(lambda line: "Registered to" in line, "the worker joining the scheduler")
        yield worker
    finally:
        if worker.poll() is None:
            worker.kill()
        worker.wait(timeout=30)
        said.text()  # its reader is done before the pipe is closed
        worker.stderr.close()


@pytest.mark.slow
def test_the_only_dask_worker_lost_mid_run_stops_the_run_in_bounded_time(tmp_path, scheduler):
    # The worker is killed while it runs the one task, a HELD run (tests/held.py, HELD_REF),
    # not after a guess; and with no result of another task being fetched from it at that
    # moment (a lost result is a case of its own: it is computed again, elsewhere). The
    # command as a user runs it, in a fresh interpreter: it ends, exit 3, once the run stopped
    # (no thread of the client's keeps it alive).
    text = (
        "scenario: paper-experiment-1\nset: {duration: 0.2, metrics.windows: [[0.0, 0.2]]}\n"
        f"controllers: ['{HELD_REF}']\n"
    )
    spec, out = campaign(tmp_path, text), tmp_path / "out"
    args = command("campaign", spec, "--out", out, "--no-figures", "--scheduler", scheduler,
                   "--scheduler-timeout", "2")  # fmt: skip
    # The timeout runs from the loss (the worker joined before the command started): what the
    # test waits out after the kill, whatever the machine's speed.
    held = tmp_path / "held"
    done = lose_the_worker(scheduler, held, "a HELD run", in_a_process(args, held))
    assert done.returncode == 3, done.stderr
    assert "every worker left and none joined within 2 s; 0 of 1 tasks had finished" in (
        done.stderr
    )
    assert "Traceback" not in done.stderr


def test_a_result_lost_with_its_worker_while_fetched_is_not_waited_for_for_ever(
    tmp_path, scheduler
):
    """A task finished, its result being fetched when its only worker is lost: Dask computes
    it again when a worker comes; none does, and the run stops in bounded time (it used to
    wait in the fetch for ever). The pool runs in this process."""
    from drake_cable_arm.studies.execution_dask import DaskPool, Scheduler
    from held import held_in_transit

    held = tmp_path / "held"

    def fetch():
        with DaskPool(Scheduler(scheduler, 2)) as pool:
            with pytest.raises(RunStopped) as stopped:
                pool.map(held_in_transit, [(str(held),)])
        return str(stopped.value)

    said = lose_the_worker(scheduler, held, "a result sent", fetch)
    assert "every worker left and none joined within 2 s; 0 of 1 tasks had finished" in said
