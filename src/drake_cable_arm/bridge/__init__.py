"""Run the controllers against hardware: a real-time LCM bridge (docs/hardware.md). messages.py
holds the wire format, transport.py the LCM binding that keeps every message, hardware_sim.py
the simulated driver (the run's station, loop.station, its arm; watchdog.py its safe
behaviours, limits.py the limits both sides keep), controller_node.py the controller side
(blend.py its bumpless restart), peers.py whom each side follows, realtime.py what
``--realtime`` asks for."""
