#!/usr/bin/env python
"""Bridge benchmark: 1 kHz deadline misses of the LCM bridge with and without ``--realtime``,
on an idle machine and under a bounded CPU load.

    .venv/bin/python benchmarks/bridge.py --out benchmarks/bridge.json      (make bench)
    .venv/bin/python benchmarks/bridge.py --duration 3                      (a quicker look)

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
holds), and the driver's real-time rate.
The load average before each row is recorded: the machine is shared.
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
                "realtime_rate",
                "watchdog_events",
            )
        },
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    args = ap.parse_args()
    rows = []
    for load in (False, True):
        for realtime in (False, True):
            rows.append(one_row(args.duration, realtime, load))
            time.sleep(2.0)  # let the load average settle a little between rows
    print(
        f"hardware-sim + controller, {SCENARIO} / {CONTROLLER}, {args.duration:g} s, "
        f"{os.cpu_count()} CPUs\n"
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
    loaded = rows[-1]["driver"]  # --realtime under the load
    late = loaded["samples_with_late_command"] / max(loaded["statuses"], 1)
    print(
        f"claim: with --realtime under a busy loop per CPU the loop meets its 1 kHz deadline in "
        f">= 99 % of samples: {100 * (1 - late):.1f} % -> {'MET' if late <= 0.01 else 'NOT MET'}"
    )
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"duration": args.duration, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
