#!/usr/bin/env python
"""Bridge benchmark: 1 kHz deadline misses of the LCM bridge with and without ``--realtime``,
on an idle machine and under a bounded CPU load.

    .venv/bin/python benchmarks/bridge.py --out benchmarks/bridge.json      (make bench)
    .venv/bin/python benchmarks/bridge.py --duration 3                      (a quicker look)
    .venv/bin/python benchmarks/bridge.py --rows idle --modes normal        (one row)

The claim measured: what SCHED_FIFO priority, locked memory and a pinned CPU (``--realtime`` on
both commands, each reporting what it was granted) buy the loop's deadline. For each row
``hardware-sim`` (strict real time, ``--wait-ms 0``) and ``controller`` (cnftsm_sta on the
paper's simulation study) run DURATION s as two processes over loopback multicast, on a port
of their own; the load, where there is one, is one busy-loop process per CPU at normal
priority for a fixed time (killed after the row in any case). Reported per row: the
controller's own misses (a command out more than 1 ms after its status arrived, or a status
never answered) and its latency (median / p99 / max); a status's transit from the driver's
publish to the controller's receipt; the driver's samples begun more than a period late,
samples applying a command older than one period (the loop's own deadline miss: the round
trip took more than 1 ms), samples on the watchdog (a command more than 5 ms old: the brake
holds), and the driver's real-time rate; and per node the jitter of its period, the applied
command's age, and for each late sample the side that made it late (``timing``).
The load average before each row is recorded: the machine is shared. Before the rows, each
piece of one sample is timed alone (``bridge_pieces.py``: the driver's and the controller's
work, the wake-up of sleep and select, the loopback delivery), with and without --realtime.

Re-measuring on an idle machine (nothing else running; ``uptime`` below 0.5 first), the
figures docs/hardware.md quotes:

    .venv/bin/python benchmarks/bridge.py --duration 10 --out benchmarks/bridge.json
"""

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time

import numpy as np

from bridge_pieces import format_pieces

SCENARIO, CONTROLLER = "paper-simulation", "cnftsm_sta"
CLI = [sys.executable, "-m", "drake_cable_arm"]
BUSY = "import time\nend = time.time() + {t}\nwhile time.time() < end:\n    pass\n"


def read(path):
    with open(path) as f:
        return f.read()


def start_load(seconds):
    """One busy loop per CPU, each ending by itself after ``seconds``."""
    return [
        subprocess.Popen([sys.executable, "-c", BUSY.format(t=seconds)])
        for _ in range(os.cpu_count() or 1)
    ]


def timing(out, h=1e-3):
    """Per node and for the loop, from both logs (one machine: one monotonic clock):

    * driver: the jitter of its status period (|interval - h|, p99 and max, us), samples begun
      more than a period late are the summary's ``late_samples``;
    * controller: the jitter of its command period (same), its misses are the summary's;
    * loop: the age of the applied command (median, p99 ms; share no older than h), and for
      every sample that applied an older one, the side that made it late: the status's
      transit, the controller's answer, the command's transit back (each by its excess over
      its own median), the driver's schedule (its interval shorter than h by more), or the
      answer never sent (controller); an answer never applied (superseded by the next one, or
      lost) that went out in time for a typical transit back is the transit's.
    """
    d, c = (np.load(os.path.join(out, f"{n}.npz")) for n in ("hardware_sim", "controller"))
    wall, age, receipt = d["status_wall"], d["command_age"], d["command_receipt"]

    def jitter(x):
        dev = np.abs(np.diff(x) - h) * 1e6
        return [float(np.percentile(dev, 99)), float(dev.max())] if dev.size else [None, None]

    row_of = {int(round(t / h)): i for i, t in enumerate(c["latency_t"])}  # utime/h -> row
    arrived = {}
    for r in range(age.size):
        arrived.setdefault(int(round((d["t"][r] - age[r]) / h)), receipt[r])
    k_of = {i: int(round(d["t"][i] / h)) for i in range(age.size)}
    ts = np.array(
        [c["latency_receipt"][row_of[k]] - wall[i] for i, k in k_of.items() if k in row_of]
    )
    cl = c["latency_publish"] - c["latency_receipt"]
    ct = np.array([arrived[k] - c["latency_publish"][j] for k, j in row_of.items() if k in arrived])
    med = [np.median(x) if x.size else 0.0 for x in (ts, cl, ct)]
    blame = dict.fromkeys(
        ("status transit", "controller", "command transit", "driver schedule", "never answered"),
        0,
    )
    for i in np.flatnonzero(age > 1.001 * h):
        k = k_of[i] - 1  # the status whose answer was due at this sample
        if i == 0 or k not in row_of:
            blame["never answered"] += 1
            continue
        j = row_of[k]
        excess = {
            "status transit": c["latency_receipt"][j] - wall[i - 1] - med[0],
            "controller": cl[j] - med[1],
            "driver schedule": h - (wall[i] - wall[i - 1]),
        }
        if k in arrived:
            excess["command transit"] = arrived[k] - c["latency_publish"][j] - med[2]
        elif c["latency_publish"][j] + med[2] <= wall[i]:  # out in time, applied never: the
            excess["command transit"] = np.inf  # transit back (superseded by the next, or lost)
        blame[max(excess, key=excess.get)] += 1
    return {
        "driver_period_jitter_us": jitter(wall),
        "controller_period_jitter_us": jitter(c["latency_publish"]),
        "command_age_ms": [float(np.median(age) * 1e3), float(np.percentile(age, 99) * 1e3)],
        "on_time": float(np.mean(age <= 1.001 * h)),
        "late_because": blame,
    }


WINDOW = (1.0, 3.0)  # s of the run over which the tracking RMSE is taken


def tracking_rmse(logs):
    """RMSE per joint of q_ref - q over WINDOW, deg (rounded to 4 digits)."""
    t = logs["t"]
    w = (t >= WINDOW[0]) & (t <= WINDOW[1])
    e = np.rad2deg(logs["q_ref"][w] - logs["q"][w])
    return [round(float(x), 4) for x in np.sqrt(np.mean(e**2, axis=0))]


def in_process_rmse():
    """The same over the in-process loop with one sample of delay (the bridge's own)."""
    from drake_cable_arm.loop.simulate import run_scenario
    from drake_cable_arm.scenario import load_scenario, resolve_run

    scenario = load_scenario(SCENARIO)
    scenario.delay_samples = 1
    return tracking_rmse(run_scenario(resolve_run(scenario, CONTROLLER, duration=WINDOW[1])).logs)


IN_PROCESS_RMSE = None


def status_transit(out, h=1e-3):
    """Median and p99 (us) of a status's trip from the driver's publish to the controller's
    receipt (one machine: both logs on the same monotonic clock)."""
    d, c = (np.load(os.path.join(out, f"{n}.npz")) for n in ("hardware_sim", "controller"))
    k = np.rint(c["latency_t"] / h).astype(int) - 1  # the driver's rows start at t_1
    ok = (k >= 0) & (k < d["status_wall"].size)
    trip = (c["latency_receipt"][ok] - d["status_wall"][k[ok]]) * 1e6
    return [float(np.median(trip)), float(np.percentile(trip, 99))]


def one_row(duration, realtime, load):
    url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
    tag = f"B{os.getpid()}_{random.randint(0, 10**6)}"
    common = ["--scenario", SCENARIO, "--lcm", url, "--status-channel", f"{tag}_S"]
    common += ["--command-channel", f"{tag}_C"] + (["--realtime"] if realtime else [])
    loadavg = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:
        log = open(os.path.join(out, "controller.out"), "w+")  # a pipe unread would block it
        ctrl = subprocess.Popen(
            CLI + ["controller", "--controller", CONTROLLER, *common, "--out", out],
            stdout=log,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        busy = []
        try:
            while "waiting for statuses" not in read(log.name):
                if ctrl.poll() is not None:
                    raise RuntimeError(read(log.name))
                time.sleep(0.05)
            busy = start_load(duration + 20) if load else []
            sim = subprocess.run(
                CLI + ["hardware-sim", *common, "--duration", str(duration), "--out", out],
                capture_output=True,
                text=True,
                timeout=20 * duration + 120,
            )
            ctrl.send_signal(2)
            ctrl.wait(timeout=60)
            ctrl_lines = read(log.name).strip().splitlines()
        finally:
            log.close()
            for p in busy:
                p.kill()
                p.wait()
            if ctrl.poll() is None:
                os.killpg(ctrl.pid, 9)
                ctrl.wait()
        transit = status_transit(out)
        times = timing(out)
        rmse = tracking_rmse(np.load(os.path.join(out, "hardware_sim.npz")))
        with open(os.path.join(out, "hardware_sim.json")) as f:
            driver = json.load(f)
        with open(os.path.join(out, "controller.json")) as f:
            controller = json.load(f)
    granted = {
        "hardware-sim": [x for x in sim.stdout.splitlines() if x.startswith("realtime:")],
        "controller": [x for x in ctrl_lines if x.startswith("realtime:")],
    }
    return {
        "realtime": realtime,
        "load": load,
        "load_average_before": loadavg,
        "granted": granted,
        "sim_exit": sim.returncode,
        "status_transit_us": transit,
        "timing": times,
        "tracking_rmse_deg": rmse,
        "controller": {
            k: controller[k]
            for k in (
                "commands",
                "skipped",
                "missed_deadlines",
                "median_us",
                "p99_us",
                "max_us",
                "rate_hz",
                "reinits",
            )
        },
        "driver": {
            k: driver[k]
            for k in (
                "statuses",
                "late_samples",
                "samples_with_late_command",
                "samples_on_watchdog",
                "superseded",
                "stale",
                "realtime_rate",
                "watchdog_events",
            )
        },
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument(
        "--rows", default="all", choices=("all", "idle", "load"), help="which load rows to run"
    )
    ap.add_argument(
        "--modes",
        default="all",
        choices=("all", "normal", "realtime"),
        help="rows without --realtime, with it, or both",
    )
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    args = ap.parse_args()
    global IN_PROCESS_RMSE
    IN_PROCESS_RMSE = in_process_rmse()
    pieces = {}
    for realtime in (False, True):  # each in a process of its own (--realtime is per process)
        with tempfile.TemporaryDirectory() as out:
            path = os.path.join(out, "pieces.json")
            here = os.path.dirname(os.path.abspath(__file__))
            option = ["--realtime"] if realtime else []
            subprocess.run(
                [sys.executable, os.path.join(here, "bridge_pieces.py"), "--out", path, *option],
                check=True,
                capture_output=True,
            )
            with open(path) as f:
                pieces["realtime" if realtime else "normal"] = json.load(f)
    rows = []
    for load in {"all": (False, True), "idle": (False,), "load": (True,)}[args.rows]:
        for realtime in {"all": (False, True), "normal": (False,), "realtime": (True,)}[args.modes]:
            rows.append(one_row(args.duration, realtime, load))
            time.sleep(2.0)  # let the load average settle a little between rows
    print(
        f"hardware-sim + controller, {SCENARIO} / {CONTROLLER}, {args.duration:g} s, "
        f"{os.cpu_count()} CPUs\n"
    )
    for kind, p in pieces.items():
        print(
            f"One sample's pieces ({kind} scheduling, load average {p['load_average']:.1f}):\n"
            + format_pieces(p["pieces_us"])
            + "\n"
        )
    print(
        "| load | --realtime | load avg | controller over 1 ms | latency median / p99 / max us "
        "| status transit median / p99 us | samples begun late | command older than 1 ms | on "
        "watchdog | real-time rate |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        c, d = r["controller"], r["driver"]
        samples = c["commands"] + c["skipped"]
        print(
            f"| {'busy loop per CPU' if r['load'] else 'none'} | {'yes' if r['realtime'] else 'no'}"
            f" | {r['load_average_before']:.1f} | {c['missed_deadlines']} of {samples} | "
            f"{c['median_us']:.0f} / {c['p99_us']:.0f} / {c['max_us']:.0f} | "
            "{:.0f} / {:.0f} | ".format(*r["status_transit_us"])
            + f"{d['late_samples']} | {d['samples_with_late_command']} of {d['statuses']} | "
            f"{d['samples_on_watchdog']} | {d['realtime_rate']:.3f} |"
        )
    for r in rows:
        if r["realtime"]:
            print(f"granted ({'load' if r['load'] else 'idle'}): {r['granted']}")
    print(
        "\nPer side: | load | --realtime | load avg | driver period jitter p99 / max us | "
        "driver samples begun late | controller period jitter p99 / max us | controller "
        "answers over 1 ms or never | applied command age median / p99 ms | no older than 1 ms "
        "| late because (status transit, controller, command transit, driver schedule, never "
        f"answered) | tracking RMSE 1-3 s deg (in process: {IN_PROCESS_RMSE}) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        m, c, d = r["timing"], r["controller"], r["driver"]
        print(
            f"| {'busy loop per CPU' if r['load'] else 'none'} | {'yes' if r['realtime'] else 'no'}"
            f" | {r['load_average_before']:.1f} | "
            "{:.0f} / {:.0f} | {} | {:.0f} / {:.0f} | {} of {} | ".format(
                *m["driver_period_jitter_us"],
                d["late_samples"],
                *m["controller_period_jitter_us"],
                c["missed_deadlines"],
                c["commands"] + c["skipped"],
            )
            + "{:.2f} / {:.2f} | ".format(*m["command_age_ms"])
            + f"{100 * m['on_time']:.1f} % | "
            + ", ".join(str(v) for v in m["late_because"].values())
            + f" | {r['tracking_rmse_deg']} |"
        )
    for r in rows:
        if not (r["load"] and r["realtime"]):
            continue
        late = r["driver"]["samples_with_late_command"] / max(r["driver"]["statuses"], 1)
        print(
            "claim: with --realtime under a busy loop per CPU the loop meets its 1 kHz deadline "
            f"in >= 99 % of samples: {100 * (1 - late):.1f} % -> "
            + ("MET" if late <= 0.01 else "NOT MET")
        )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(
                {
                    "duration": args.duration,
                    "in_process_rmse_deg": IN_PROCESS_RMSE,
                    "pieces": pieces,
                    "rows": rows,
                },
                f,
                indent=1,
            )


if __name__ == "__main__":
    main()
