"""``simulate --animation FILE.html``: a self-contained Meshcat page of the run (the arm from
its log and a translucent ghost of the reference), opened in headless Chromium to check that
the camera frames the arm and that the ghost shows beside it; a run with a payload draws it;
no server line is printed; a failure of the page after the run keeps the logs and says so in
one line; bad paths refused before anything runs."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import chromium_screenshot, one_error_line, run_in_process, run_subprocess
from drake_cable_arm import cli
from drake_cable_arm.plant.arm_model import default_urdf_path
from drake_cable_arm.reporting import animation

# The arm held slanted (q1 = -51.6 deg, the reference a constant) with experiment two's 0.5 kg
# payload: a pose that spans the view's height and width, the same in every frame.
SLANTED = """\
base: paper-simulation
name: slanted-payload
duration: 0.3
paper_table: null
plant: {payload_mass: 0.5, q0: [-0.9, 0.0], theta0: [-0.9, 0.0]}
reference: !StepReference {initial_deg: [-51.566, 0.0], final_deg: [-51.566, 0.0],
                           start_s: [0.0], rise_time_s: 0.1}
"""


# The URDFs' link colour (0.25, 0.45, 0.75) lit by Meshcat, seen through the green ghost:
# blue well above red. The background and the floor grid are grey; the motors near black.
def _arm(image):
    return image[..., 2] > image[..., 0] + 0.15


def _ghost(image):  # the ghost's green where it shows beside the arm
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (g > r + 0.12) & (g > b + 0.05)


def _payload(image):  # the payload's dark red
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > g + 0.15) & (r > b + 0.15)


@pytest.fixture(scope="module")
def slanted(tmp_path_factory):
    """(process, page, screenshot) of ``simulate --animation`` of the slanted payload run."""
    tmp = tmp_path_factory.mktemp("animation")
    (tmp / "slanted.yaml").write_text(SLANTED)
    page = tmp / "pages" / "run.html"
    proc = run_subprocess(
        "simulate",
        "--scenario",
        tmp / "slanted.yaml",
        "--controller",
        "cnftsm_sta",
        "--out",
        tmp / "out",
        "--animation",
        page,
        cwd=tmp,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc, page, chromium_screenshot(page, tmp / "shot.png")


def test_payload_run_page_frames_the_arm_and_its_ghost(slanted):
    proc, page, image = slanted
    assert f"saved as {page}" in proc.stdout
    assert (page.parent.parent / "out" / "slanted-payload" / "cnftsm_sta.npz").is_file()
    # The output is a file: Meshcat's server says nothing (no "listening ... :7000" line).
    assert "listening" not in proc.stdout + proc.stderr
    assert "http://" not in proc.stdout + proc.stderr
    html = page.read_text()
    # Self-contained: no script or stylesheet fetched from anywhere.
    assert "<script src=" not in html and '<link rel="stylesheet" href="http' not in html
    assert len(html) > 100_000  # the viewer, the scene and the recording in the file
    height, width = image.shape[:2]
    arm = _arm(image)
    rows, cols = np.nonzero(arm)
    # The camera frames the arm: its pixels fill at least a third of the height (measured
    # here: 62 % of the rows and 38 % of the columns of 900 x 700; 15 % with the old camera).
    assert arm.any(axis=1).sum() >= height / 3, arm.any(axis=1).sum()
    assert arm.any(axis=0).sum() >= width / 4, arm.any(axis=0).sum()
    assert 0.2 * width < cols.mean() < 0.8 * width and 0.2 * height < rows.mean() < 0.8 * height
    # The ghost coincides with the arm (tracking is good) and still shows: a green rim.
    ghost = _ghost(image)
    assert ghost.sum() > 0.2 * arm.sum(), (ghost.sum(), arm.sum())
    # The payload is drawn at the tip, the lowest end of the arm.
    red_rows, _ = np.nonzero(_payload(image))
    assert red_rows.size > 20 and red_rows.mean() > rows.mean(), red_rows.size


def test_ghost_is_the_moving_links_larger_and_translucent():
    with open(default_urdf_path()) as f:
        text = f.read()
    arm, ghost = ET.fromstring(text), ET.fromstring(animation._ghost_urdf(text))
    assert ghost.get("name") == arm.get("name") + "_reference"
    pad = animation.GHOST_PAD
    for link in arm.findall("link"):
        mine = ghost.find(f"link[@name='{link.get('name')}']")
        visuals, shown = link.findall("visual"), mine.findall("visual")
        if link.get("name") in ("world", "base"):  # welded to the world: never moves
            assert not shown
            continue
        assert len(shown) == len(visuals)
        for a, g in zip(visuals, shown, strict=True):
            (colour,) = g.findall("material/color")
            rgba = [float(v) for v in colour.get("rgba").split()]
            assert rgba[1] > rgba[0] + 0.3 and rgba[1] > rgba[2] + 0.3 and 0 < rgba[3] < 0.5
            (shape,), (bigger,) = list(a.find("geometry")), list(g.find("geometry"))
            if shape.tag == "box":
                sizes = [float(v) for v in shape.get("size").split()]
                assert [float(v) for v in bigger.get("size").split()] == pytest.approx(
                    [s + 2 * pad for s in sizes]
                )
            else:
                assert float(bigger.get("radius")) == pytest.approx(
                    float(shape.get("radius")) + pad
                )


@pytest.mark.parametrize(
    "low, high",
    [
        ([-0.1, -0.1, -0.1], [0.6, 0.05, 0.02]),  # the planar arm held level
        ([-0.1, -0.65, -0.1], [0.1, 0.1, 0.02]),  # hanging
        ([-0.2, -0.5, -0.2], [0.5, 0.3, 0.2]),  # a spatial arm's sweep
    ],
)
def test_camera_sees_the_whole_box_and_is_filled_by_it(low, high):
    """The box projected through a pinhole camera (look-at, Meshcat's z up) at the pose
    ``camera_pose`` gives: inside the view of a 5:4 window, filling most of its height or
    width; the box's bottom ``FLOOR_GAP`` above the floor."""
    low, high = np.array(low), np.array(high)
    lift, camera, target = animation.camera_pose(low, high)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    world = low + corners * (high - low)
    points = np.column_stack([world[:, 0], -world[:, 2], world[:, 1] + lift])  # +y up
    assert points[:, 2].min() == pytest.approx(animation.FLOOR_GAP)
    forward = (target - camera) / np.linalg.norm(target - camera)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = points - camera
    tan = np.tan(np.radians(animation.FOV_DEG) / 2)
    x = (d @ right) / ((d @ forward) * tan * 1.25)
    y = (d @ up) / ((d @ forward) * tan)
    assert np.abs(x).max() <= 1.0 and np.abs(y).max() <= 1.0, (x, y)
    assert max(np.ptp(x), np.ptp(y)) / 2 >= 0.6, (np.ptp(x), np.ptp(y))


def test_a_failed_page_after_the_run_keeps_the_logs(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise TypeError("incompatible function arguments.\nInvoked with: ...")

    monkeypatch.setattr(animation, "animation_html", broken)
    out, page = tmp_path / "out", tmp_path / "run.html"
    argv = ["simulate", "--scenario", "paper-simulation", "--controller", "cnftsm_sta"]
    argv += ["--duration", "0.05", "--out", str(out), "--animation", str(page)]
    assert cli.main(argv) == 2
    line = one_error_line(capsys)
    log = out / "paper-simulation" / "cnftsm_sta.npz"
    assert line.startswith(f"drake-cable-arm: error: --animation {page}: the page was not")
    assert "TypeError: incompatible function arguments." in line and str(log) in line
    assert log.is_file() and not page.exists()


def test_bad_animation_path_is_refused_before_the_run(tmp_path):
    proc = run_in_process(
        "simulate",
        "--scenario",
        "paper-simulation",
        "--controller",
        "cnftsm_sta",
        "--out",
        tmp_path / "out",
        "--animation",
        tmp_path / "run.txt",
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].endswith("run.txt: the page must be a .html file")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.npz"))
