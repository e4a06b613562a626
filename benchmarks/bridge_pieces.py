#!/usr/bin/env python
"""The bridge's round trip taken apart: what each piece of one 1 kHz sample costs on this
machine, measured in one process (``benchmarks/bridge.py`` prints it before its rows).

    .venv/bin/python benchmarks/bridge_pieces.py                 (as the process is)
    .venv/bin/python benchmarks/bridge_pieces.py --realtime      (SCHED_FIFO, pinned, locked)

Per piece, median / p99 / max in us over SAMPLES repetitions:

* the driver's own work per sample: reading the sensors and the arm's state (the diagram's
  output ports), advancing the plant one period (``Simulator.AdvanceTo``), encoding a status;
* the controller's work per status: decoding it, the reference and ``TdeStep`` (the run's
  controller), encoding the command;
* waking up: the overshoot of ``time.sleep`` to a deadline 0.5 ms ahead (how the driver waits
  for its next sample) and of ``select`` with a 0.5 ms timeout (how a node waits on a socket);
* the loopback delivery: a message published on an ``LcmBus`` (UDP multicast, ttl=0) to its
  receipt by the same bus (the datagram through the kernel, the LCM receive thread, the pipe
  to the node's thread): half of it is what a status or command costs one way, plus the wait
  for the receiving process to run.

The sum of the driver's work and the controller's with two deliveries is the round trip a
sample needs; the budget is one period (the status of t_k goes out before the plant is
advanced, so the plant step overlaps the controller's answer, not the budget).
"""

import argparse
import json
import os
import random
import select
import socket
import time

import numpy as np

SAMPLES = 2000
SCENARIO, CONTROLLER = "paper-simulation", "cnftsm_sta"


def _stats(seconds):
    us = np.asarray(seconds) * 1e6
    return [float(np.median(us)), float(np.percentile(us, 99)), float(us.max())]


def pieces(samples=SAMPLES):
    """{piece: [median, p99, max] us} (see the module docstring)."""
    from drake_cable_arm.bridge.controller_node import TdeStep
    from drake_cable_arm.bridge.hardware_sim import HardwareSim
    from drake_cable_arm.bridge.messages import (
        decode_status,
        encode_command,
        encode_status,
    )
    from drake_cable_arm.bridge.runtime import ReferenceSampler, no_collector_pauses
    from drake_cable_arm.bridge.transport import LcmBus
    from drake_cable_arm.loop.closed_loop import MakeController
    from drake_cable_arm.scenario import load_scenario, resolve_run

    run = resolve_run(load_scenario(SCENARIO), CONTROLLER, None)
    sc, n = run.scenario, run.num_joints
    sim = HardwareSim(run, LcmBus("memq://"), tau_max=[50.0] * n)
    sim.simulator.Initialize()
    step, reference = TdeStep(MakeController(run)), ReferenceSampler(sc.reference, n)
    times = {k: [] for k in ("sensors", "plant step", "encode status")}
    times.update({k: [] for k in ("decode status", "reference + TDE step", "encode command")})
    tau, clock = np.zeros(n), time.perf_counter
    with no_collector_pauses():
        for k in range(1, samples + 1):
            t = k * sc.period
            a = clock()
            values = sim._values()
            sim.guard.violation(values)
            b = clock()
            sim._tau_port.FixValue(sim.context, tau)
            sim.simulator.AdvanceTo(t)
            c = clock()
            data = encode_status(k * 1000, values["q_meas"], values["v_est"], tau, tau, 1)
            d = clock()
            status = decode_status(data, n)
            e = clock()
            tau, _ = step(t, status.q, status.v, np.array(reference(t)), tau)
            f = clock()
            encode_command(status.utime, tau, 1, 2)
            g = clock()
            for name, dt in zip(times, (b - a, c - b, d - c, e - d, f - e, g - f)):
                times[name].append(dt)
        times["sleep 0.5 ms: overshoot"] = _overshoot(lambda: time.sleep(5e-4), samples)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
            quiet.bind(("127.0.0.1", 0))
            times["select 0.5 ms: overshoot"] = _overshoot(
                lambda: select.select([quiet], [], [], 5e-4), samples
            )
        times["loopback delivery"] = _delivery(samples)
    return {name: _stats(x) for name, x in times.items()}


def _overshoot(wait, samples):
    out = []
    for _ in range(samples):
        begin = time.perf_counter()
        wait()
        out.append(time.perf_counter() - begin - 5e-4)
    return out


def _delivery(samples):
    from drake_cable_arm.bridge.transport import LcmBus

    bus = LcmBus(f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0")
    channel = f"PIECES_{os.getpid()}"
    inbox, out = bus.subscribe(channel), []
    payload = bytes(200)  # about a status's size
    for _ in range(samples):
        sent = time.perf_counter()
        bus.publish(channel, payload)
        got = []
        while not got and time.perf_counter() - sent < 0.1:
            bus.poll(0.01)
            got = inbox.take()
        if got:
            out.append(got[0][0] - sent)
    return out


def format_pieces(result):
    lines = ["| piece | median / p99 / max us |", "|---|---|"]
    lines += [f"| {k} | {m:.0f} / {p:.0f} / {x:.0f} |" for k, (m, p, x) in result.items()]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realtime", action="store_true", help="measure as a --realtime node")
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    args = ap.parse_args()
    granted = None
    if args.realtime:
        from drake_cable_arm.bridge.realtime import describe, request_realtime

        granted = describe(request_realtime(-1))
        print(granted)
    load = os.getloadavg()[0]
    result = pieces()
    print(f"one sample's pieces, load average {load:.1f}:\n{format_pieces(result)}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"load_average": load, "granted": granted, "pieces_us": result}, f, indent=1)


if __name__ == "__main__":
    main()
