"""A run as a self-contained Meshcat page: the arm from its logged angles q, and a translucent
green ghost of the reference q_r, drawn from the URDF's visual geometry.

    write_animation("run.html", logs, plant_config)

The run is replayed from its log (``MeshcatVisualizer`` recording, one frame per ``1 / fps``
s; ``Meshcat.StaticHtml()``: one file that opens without a network). The page turns world +y
up (the arms hang along world -y); the camera frames the run's box (``FILL``, ``MARGIN``,
``FLOOR_GAP``); the ghost's shapes are ``GHOST_PAD`` larger than the arm's; Drake's Meshcat
server is bound to localhost and silent.
"""

import logging
import math
import xml.etree.ElementTree as ET

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ..errors import ConfigError, OutputError
from ..files import atomic_write
from ..plant.arm_model import PAYLOAD_FRAME, default_urdf_path

DEFAULT_FPS = 30
GHOST_RGBA = (0.1, 0.8, 0.25, 0.3)
GHOST_PAD = 0.006  # m, the ghost's shapes are this much larger than the arm's on every side
PAYLOAD_RGBA = np.array([0.55, 0.1, 0.1, 1.0])
MAX_FRAMES = 20_000  # ~11 min at 30 fps; a longer run is shown at a lower frame rate
FOV_DEG = 75.0  # the page camera's vertical field of view (Meshcat's default, set explicitly)
ASPECT = 1.25  # the narrowest window (width / height) the run is framed for: 5:4
FILL = 0.75  # of the view the run's box fills
MARGIN = 0.02  # m of air around the shapes' box
FLOOR_GAP = 0.05  # m between the run's lowest point and the floor grid
VIEW = np.array([0.12, -1.0, 0.18])  # from the target towards the camera (Meshcat's frame)
BOUND_FRAMES = 400  # frames of the run the camera's box is measured on


def _world_fixed(root):
    """Names of the links welded to the world (through fixed joints only): they do not move."""
    fixed, grown = {"world"}, True
    while grown:
        grown = False
        for joint in root.findall("joint"):
            parent, child = joint.find("parent"), joint.find("child")
            if joint.get("type") != "fixed" or parent is None or child is None:
                continue
            if parent.get("link") in fixed and child.get("link") not in fixed:
                fixed.add(child.get("link"))
                grown = True
    return fixed


def _inflate(geometry, pad):
    """Makes the URDF shape ``geometry`` ``pad`` larger on every side (boxes, cylinders,
    spheres; a mesh is left as it is)."""
    for shape in geometry if geometry is not None else ():
        if shape.tag == "box":
            size = [float(v) + 2 * pad for v in shape.get("size").split()]
            shape.set("size", " ".join(f"{v:.6g}" for v in size))
        elif shape.tag in ("cylinder", "sphere"):
            shape.set("radius", f"{float(shape.get('radius')) + pad:.6g}")
            if shape.tag == "cylinder":
                shape.set("length", f"{float(shape.get('length')) + 2 * pad:.6g}")


def _ghost_urdf(text):
    """The URDF as the reference's ghost: renamed, the links that never move (welded to the
    world) without visuals, every other shape ``GHOST_PAD`` larger and ``GHOST_RGBA``."""
    root = ET.fromstring(text)
    root.set("name", f"{root.get('name', 'arm')}_reference")
    fixed = _world_fixed(root)
    rgba = " ".join(f"{v:g}" for v in GHOST_RGBA)
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            if link.get("name") in fixed:
                link.remove(visual)
                continue
            _inflate(visual.find("geometry"), GHOST_PAD)
            for material in visual.findall("material"):
                visual.remove(material)
            material = ET.SubElement(visual, "material", name="reference_ghost")
            ET.SubElement(material, "color", rgba=rgba)
    for material in root.findall("material"):  # the robot's named colours: unused now
        root.remove(material)
    return ET.tostring(root, encoding="unicode")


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
        frame = plant.GetFrameByName(PAYLOAD_FRAME, arm)
        offset = frame.GetFixedPoseInBodyFrame()
        plant.RegisterVisualGeometry(frame.body(), offset, Sphere(0.03), "payload", PAYLOAD_RGBA)
    plant.Finalize()
    if meshcat is None:  # bound to localhost, no stats plot, its "listening" line unsaid
        logger = logging.getLogger("drake")  # (pydrake forwards Drake's log to it)
        level = logger.level
        logger.setLevel(max(logging.WARNING, logger.getEffectiveLevel()))
        try:
            meshcat = Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
        finally:
            logger.setLevel(level)
    params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1.0 / DEFAULT_FPS)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = builder.Build()
    return diagram, plant, meshcat, visualizer, arm, ghost


def _shape_corners(shape):
    """The 8 corners of ``shape``'s bounding box in its own frame (boxes, cylinders along z,
    spheres; another shape as a 5 cm ball)."""
    if isinstance(shape, Box):
        half = np.asarray(shape.size()) / 2
    elif isinstance(shape, Cylinder):
        half = np.array([shape.radius(), shape.radius(), shape.length() / 2])
    else:
        half = np.full(3, shape.radius() if isinstance(shape, Sphere) else 0.05)
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


def run_box(plant, inspector, plant_context, q_of, rows):
    """(low, high) corners, world frame, of the box holding every visual shape of the model
    instances ``q_of`` ({instance: angles per row of the log}) over ``rows`` of the run (a
    body without one: its origin), ``MARGIN`` added on every side."""
    corners = []  # (body, the corners of its shapes in its frame, 3 x k)
    for instance in q_of:
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            points = [
                inspector.GetPoseInFrame(g).multiply(_shape_corners(inspector.GetShape(g)).T)
                for g in plant.GetVisualGeometriesForBody(body)
            ]
            corners.append((body, np.hstack(points) if points else np.zeros((3, 1))))
    found = []
    for k in rows:
        for instance, q in q_of.items():
            plant.SetPositions(plant_context, instance, q[k])
        for body, points in corners:
            found.append(plant.EvalBodyPoseInWorld(plant_context, body).multiply(points).T)
    found = np.vstack(found)
    return found.min(axis=0) - MARGIN, found.max(axis=0) + MARGIN


def camera_pose(low, high):
    """(lift, camera, target) in Meshcat's frame for the world box ``low``-``high``: the base
    raised by ``lift`` so that the box's bottom is ``FLOOR_GAP`` above the floor grid, the
    camera along ``VIEW`` at the distance where the box's near face fills ``FILL`` of the
    view."""
    lift = FLOOR_GAP - low[1]
    centre = (low + high) / 2
    half = (high - low) / 2
    target = np.array([centre[0], -centre[2], centre[1] + lift])
    tan = math.tan(math.radians(FOV_DEG) / 2)
    # From the box's near face (world +z, towards the camera; a spatial arm's sweep is deep).
    distance = max(half[1] / tan, half[0] / (tan * ASPECT)) / FILL + half[2]
    return lift, target + distance * VIEW / np.linalg.norm(VIEW), target


def animation_html(logs, urdf="", payload_mass=0.0, fps=DEFAULT_FPS, meshcat=None):
    """The page's HTML of ``logs`` (aligned logs with t, q, q_ref)."""
    t, q, q_ref = (np.asarray(logs[k]) for k in ("t", "q", "q_ref"))
    if q.ndim != 2 or q.shape != q_ref.shape or q.shape[0] != t.size or t.size < 1:
        raise ConfigError("logs must hold t (N,), q and q_ref (N x n) of one run", path="logs")
    if not (np.isfinite(q).all() and np.isfinite(q_ref).all()):
        raise ConfigError("logs hold non-finite angles: there is no arm to draw", path="logs")
    duration = float(t[-1] - t[0])
    fps = min(float(fps), MAX_FRAMES / max(duration, 1e-9))
    diagram, plant, meshcat, visualizer, arm, ghost = build_viewer(urdf, payload_mass, meshcat)
    if plant.num_positions(arm) != q.shape[1]:
        raise ConfigError(
            f"the log has {q.shape[1]} joints but the URDF's arm has {plant.num_positions(arm)}",
            path="logs",
        )
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    visualizer_context = visualizer.GetMyContextFromRoot(context)
    sampled = np.unique(np.linspace(0, t.size - 1, min(t.size, BOUND_FRAMES)).astype(int))
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    low, high = run_box(plant, inspector, plant_context, {arm: q, ghost: q_ref}, sampled)
    lift, camera, target = camera_pose(low, high)
    # World +y up, the run's lowest point just above Meshcat's floor grid.
    up = RigidTransform(RotationMatrix.MakeXRotation(math.pi / 2), [0.0, 0.0, lift])
    meshcat.SetTransform("/drake", up)
    meshcat.SetProperty("/Axes", "visible", False)
    lens = Meshcat.PerspectiveCamera(fov=FOV_DEG, aspect=ASPECT)
    meshcat.SetCamera(lens)
    meshcat.SetCameraPose(camera_in_world=camera, target_in_world=target)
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


def write_animation(path, logs, plant_config=None, fps=DEFAULT_FPS, kept=()):
    """Writes the page of one run's ``logs`` to ``path`` atomically; returns ``path``.
    ``plant_config``: the run's PlantConfig (its URDF and payload), None for the card's arm.

    Any failure is an OutputError of one line naming the page and the cause, and saying that
    the files ``kept`` (the run's logs, written before) are kept."""
    urdf = getattr(plant_config, "urdf", "") or ""
    payload = float(getattr(plant_config, "payload_mass", 0.0) or 0.0)
    try:
        html = animation_html(logs, urdf, payload, fps)
        atomic_write(path, lambda f: f.write(html))
    except Exception as err:  # noqa: BLE001 - after the run: said in one line, logs kept
        cause = (str(err).strip().splitlines() or [""])[0][:300]
        saved = f"; the run's files are kept: {', '.join(map(str, kept))}" if kept else ""
        raise OutputError(
            f"--animation {path}: the page was not written ({type(err).__name__}: {cause})" + saved
        ) from err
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
