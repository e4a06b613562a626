"""``simulate --animation FILE.html``: a self-contained Meshcat page of the run (the arm from
its log and a translucent ghost of the reference), opened in headless Chromium to check that
the arm is drawn; bad paths refused before anything runs."""

import numpy as np

from conftest import chromium_screenshot, run_subprocess


# The URDFs' link colour (0.25, 0.45, 0.75) lit by Meshcat: clearly blue; the ghost green.
def _blue(image):
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (b > r + 0.15) & (b > g + 0.08)


def _green(image):
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (g > r + 0.12) & (g > b + 0.05)


def test_simulate_writes_a_page_that_draws_the_arm_and_its_ghost(tmp_path):
    page = tmp_path / "pages" / "run.html"
    proc = run_subprocess(
        "simulate",
        "--scenario",
        "paper-simulation",
        "--controller",
        "cnftsm_sta",
        "--duration",
        0.5,
        "--out",
        tmp_path / "out",
        "--animation",
        page,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"saved as {page}" in proc.stdout
    html = page.read_text()
    # Self-contained: no script or stylesheet fetched from anywhere.
    assert "<script src=" not in html and '<link rel="stylesheet" href="http' not in html
    assert len(html) > 100_000  # the viewer, the scene and the recording in the file
    image = chromium_screenshot(page, tmp_path / "shot.png")
    blue, green = _blue(image).sum(), _green(image).sum()
    # Measured on this machine: 1,702 blue and 2,975 green pixels of 630,000 (900 x 700).
    assert blue > 300 and green > 200, (blue, green)
    # Not a blank page: the arm occupies the middle of the view.
    rows, cols = np.nonzero(_blue(image))
    assert 0.2 * image.shape[1] < cols.mean() < 0.8 * image.shape[1]


def test_bad_animation_path_is_refused_before_the_run(tmp_path):
    proc = run_subprocess(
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
