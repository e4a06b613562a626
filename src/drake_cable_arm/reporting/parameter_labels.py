"""Axis names for scenario parameters and metric columns: words and units, not YAML paths.

parameter_label("plant.payload_mass")    -> "payload mass (kg)"
parameter_label("plant.motor.Ks[1]")     -> "cable stiffness K_s, joint 2 (N m/rad)"
metric_label("rmse_deg_w0_j1", [20, 40]) -> "RMSE, joint 1, 20-40 s (deg)"
"""

import re

# The last field of a path -> (words, unit); the unit None for counts and ratios.
PARAMETERS = {
    "payload_mass": ("payload mass", "kg"),
    "gravity": ("gravity", "m/s^2"),
    "J": ("motor inertia J", "kg m^2"),
    "Dm": ("motor damping D_m", "N m s/rad"),
    "Ks": ("cable stiffness K_s", "N m/rad"),
    "Ds": ("cable damping D_s", "N m s/rad"),
    "Fv": ("viscous friction F_v", "N m s/rad"),
    "Fc": ("Coulomb friction F_c", "N m"),
    "v_smooth": ("friction smoothing speed", "rad/s"),
    "tau_max": ("torque limit", "N m"),
    "encoder_resolution_deg": ("encoder resolution", "deg"),
    "velocity_cutoff_hz": ("velocity filter cut-off", "Hz"),
    "noise_std_deg": ("angle noise sigma", "deg"),
    "delay_samples": ("loop delay", "samples"),
    "period": ("controller period h", "s"),
    "tde_qdd_cutoff_hz": ("TDE acceleration filter cut-off", "Hz"),
    "amplitude": ("disturbance amplitude", "N m"),
    "frequency_hz": ("disturbance frequency", "Hz"),
    "duration": ("duration", "s"),
    "Mbar": ("Mbar", "kg m^2"),
    "L": ("TDE delay L", "s"),
    "max_step_size": ("integrator step", "s"),
}
_INDEX = re.compile(r"^(.*)\[(\d+)\]$")


def parameter_label(path: str) -> str:
    """Words and unit of a campaign parameter path (a gain: "gain k1 of cnftsm_sta")."""
    index = None
    m = _INDEX.match(path)
    if m:
        path, index = m.group(1), int(m.group(2))
    parts = path.split(".")
    last = parts[-1]
    joint = f", joint {index + 1}" if index is not None else ""
    if parts[0] == "gains" and len(parts) >= 3 and last not in ("Mbar", "L"):
        return f"gain {last} of {parts[1]}{joint}"
    words, unit = PARAMETERS.get(last, (last.replace("_", " "), None))
    if parts[0] == "gains" and len(parts) >= 3:
        words = f"{words} of {parts[1]}"
    return f"{words}{joint}" + (f" ({unit})" if unit else "")


def metric_label(column: str, windows=None) -> str:
    """Words and unit of a metric column ``rmse_deg_w<i>_j<j>`` / ``max_deg_w<i>_j<j>``."""
    m = re.match(r"^(rmse|max)_deg_w(\d+)_j(\d+)$", column)
    if not m:
        return column
    kind, w, j = m.group(1), int(m.group(2)), int(m.group(3))
    what = "RMSE" if kind == "rmse" else "max |e|"
    span = ""
    if windows is not None and w < len(windows):
        span = f", {windows[w][0]:g}-{windows[w][1]:g} s"
    return f"{what}, joint {j}{span} (deg)"
