"""A run as a self-contained Meshcat page: the arm from its logged angles q, and a translucent
green ghost of the reference q_r, drawn from the URDF's visual geometry.

    write_animation("run.html", logs, plant_config)

Drake's ``Meshcat`` records one frame per ``1 / fps`` s of the run (``MeshcatVisualizer``
recording), and ``Meshcat.StaticHtml()`` writes the page: scene, animation and player in one
file that opens without a network or a server. The run is replayed from its log, not
simulated again, so the page shows exactly the run that was saved.

The package's arms move with gravity along world -y; the page turns world +y up (Meshcat's
+z) so that the arm hangs as it does in the simulation.
"""

import math
import re

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ..errors import ConfigError
from ..files import atomic_write
from ..plant.arm_model import PAYLOAD_FRAME, default_urdf_path

DEFAULT_FPS = 30
GHOST_RGBA = "0.15 0.75 0.3 0.35"
PAYLOAD_RGBA = Rgba(0.55, 0.1, 0.1, 1.0)
LIFT = 0.7  # m, the base above the floor grid
MAX_FRAMES = 20_000  # ~11 min at 30 fps; a longer run is shown at a lower frame rate


def _ghost_urdf(text):
    """The URDF with every colour replaced by the ghost's translucent green, renamed."""
    text = re.sub(r'rgba="[^"]*"', f'rgba="{GHOST_RGBA}"', text)
    return re.sub(r'<robot name="([^"]*)"', r'<robot name="\1_reference"', text, count=1)


def build_viewer(urdf="", payload_mass=0.0, meshcat=None):
    """(diagram, plant, meshcat, visualizer, arm instance, ghost instance) of the scene."""
    urdf = urdf or default_urdf_path()
    with open(urdf) as f:
        text = f.read()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant, scene_graph)
    (arm,) = parser.AddModelsFromString(text, "urdf")
    (ghost,) = parser.AddModelsFromString(_ghost_urdf(text), "urdf")
    if payload_mass > 0.0 and plant.HasFrameNamed(PAYLOAD_FRAME, arm):
        body = plant.GetFrameByName(PAYLOAD_FRAME, arm).body()
        offset = plant.GetFrameByName(PAYLOAD_FRAME, arm).GetFixedPoseInBodyFrame()
        plant.RegisterVisualGeometry(body, offset, Sphere(0.02), "payload", PAYLOAD_RGBA)
    plant.Finalize()
    if meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1.0 / DEFAULT_FPS)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = builder.Build()
    return diagram, plant, meshcat, visualizer, arm, ghost


def animation_html(logs, urdf="", payload_mass=0.0, fps=DEFAULT_FPS, meshcat=None):
    """The page's HTML of ``logs`` (aligned logs with t, q, q_ref)."""
    t, q, q_ref = (np.asarray(logs[k]) for k in ("t", "q", "q_ref"))
    if q.ndim != 2 or q.shape != q_ref.shape or q.shape[0] != t.size or t.size < 1:
        raise ConfigError("logs must hold t (N,), q and q_ref (N x n) of one run", "logs")
    if not (np.isfinite(q).all() and np.isfinite(q_ref).all()):
        raise ConfigError("logs hold non-finite angles: there is no arm to draw", "logs")
    duration = float(t[-1] - t[0])
    fps = min(float(fps), MAX_FRAMES / max(duration, 1e-9))
    diagram, plant, meshcat, visualizer, arm, ghost = build_viewer(urdf, payload_mass, meshcat)
    if plant.num_positions(arm) != q.shape[1]:
        raise ConfigError(
            f"the log has {q.shape[1]} joints but the URDF's arm has {plant.num_positions(arm)}",
            "logs",
        )
    # World +y up, the base raised above Meshcat's floor grid by more than the arm's reach.
    up = RigidTransform(RotationMatrix.MakeXRotation(math.pi / 2), [0.0, 0.0, LIFT])
    meshcat.SetTransform("/drake", up)
    meshcat.SetCameraPose(camera_in_world=[0.15, -1.6, LIFT + 0.3], target_in_world=[0, 0, LIFT])
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    visualizer_context = visualizer.GetMyContextFromRoot(context)
    frames = np.arange(0.0, duration + 0.5 / fps, 1.0 / fps)
    rows = np.clip(np.searchsorted(t - t[0], frames - 1e-9), 0, t.size - 1)
    visualizer.StartRecording(set_transforms_while_recording=False)
    for when, k in zip(frames, rows, strict=True):
        context.SetTime(float(when))
        plant.SetPositions(plant_context, arm, q[k])
        plant.SetPositions(plant_context, ghost, q_ref[k])
        visualizer.ForcedPublish(visualizer_context)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    return meshcat.StaticHtml()


def write_animation(path, logs, plant_config=None, fps=DEFAULT_FPS):
    """Writes the page of one run's ``logs`` to ``path`` atomically; returns ``path``.
    ``plant_config``: the run's PlantConfig (its URDF and payload), None for the card's arm."""
    urdf = getattr(plant_config, "urdf", "") or ""
    payload = float(getattr(plant_config, "payload_mass", 0.0) or 0.0)
    html = animation_html(logs, urdf, payload, fps)
    atomic_write(path, lambda f: f.write(html))
    return path


def check_animation_path(path, field="--animation"):
    """ConfigError naming ``field`` unless ``path`` ends in .html and its folder can be written
    (it is created if missing); returns the path."""
    import os

    from ..files import writable_dir

    if not str(path).endswith(".html"):
        raise ConfigError(f"{field} {path}: the page must be a .html file", path=field)
    if os.path.isdir(path):
        raise ConfigError(f"{field} {path} is a folder: name a .html file", path=field)
    writable_dir(os.path.dirname(os.path.abspath(path)), field)
    return path
