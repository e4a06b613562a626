"""Both URDFs complete for other tools: every link that is a joint's child carries an explicit
<inertial> (zero mass where massless: a tool that defaults a missing one, as PyBullet does
with 1 kg, would get gravity wrong), and every link with mass has visual geometry, which Drake
registers with a SceneGraph (the animation's scene)."""

import xml.etree.ElementTree as ET
from importlib import resources

import pytest
from pydrake.geometry import Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

URDFS = ("cable_arm_2dof.urdf", "cable_arm_3dof.urdf")
# The masses of docs/model.md and the 3-joint arm's comment: the files must say these.
MASSES = {
    "cable_arm_2dof.urdf": {"base": 0.0, "link1": 2.5, "link2": 1.2, "tip": 0.0},
    "cable_arm_3dof.urdf": {
        "base": 0.0,
        "turret": 3.0,
        "upper_arm": 2.5,
        "forearm": 1.2,
        "tip": 0.0,
    },
}


def _path(name):
    return str(resources.files("drake_cable_arm.models").joinpath(name))


@pytest.mark.parametrize("name", URDFS)
def test_every_child_link_has_an_explicit_inertial_and_massive_links_are_drawn(name):
    robot = ET.parse(_path(name)).getroot()
    links = {link.get("name"): link for link in robot.findall("link")}
    children = [j.find("child").get("link") for j in robot.findall("joint")]
    masses = {}
    for child in children:
        inertial = links[child].find("inertial")
        assert inertial is not None, f"{name}: link {child} has no <inertial>"
        masses[child] = float(inertial.find("mass").get("value"))
        inertia = inertial.find("inertia")
        assert inertia is not None, f"{name}: link {child}'s <inertial> has no <inertia>"
        if masses[child] > 0.0:
            assert links[child].findall("visual"), f"{name}: link {child} has mass, no visual"
        else:
            assert all(float(v) == 0.0 for v in inertia.attrib.values()), child
    assert masses == MASSES[name]
    # Nothing collides in this model: visual geometry only.
    assert not list(robot.iter("collision"))


@pytest.mark.parametrize("name", URDFS)
def test_drake_registers_the_visual_geometry_of_every_body_with_mass(name):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    Parser(plant, scene_graph).AddModels(_path(name))
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    for body_name, mass in MASSES[name].items():
        body = plant.GetBodyByName(body_name)
        frame = plant.GetBodyFrameIdIfExists(body.index())
        drawn = inspector.GetGeometries(frame, Role.kIllustration) if frame is not None else []
        if mass > 0.0:
            assert len(drawn) >= 1, body_name
        assert body.default_mass() == pytest.approx(mass, abs=0.0), body_name
