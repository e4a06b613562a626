"""The docs name what each study command writes, and that is what it writes.

Every ``<!-- outputs: COMMAND -->`` block of docs/*.md and README.md is a list of the files
(a name ending in ``/``: a folder) one study command writes into its ``--out``, a placeholder
``<...>`` standing for one path component or part of one. Each command is run here at small
size (0.1 s of simulated time, the few runs that make every listed file: what is checked is
the names, not the numbers) and its folder compared with its list both ways: every listed name
was written, and every file written (hidden ones aside: the folder's lock, temporaries) is
listed.
"""

import re
from pathlib import Path

import pytest

from drake_cable_arm.cli import main

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"^<!-- outputs: ([a-z ]+) -->\s*$")
HEAD = re.compile(r"^((?:\s*`[^`]+`\s*(?:,|and)?)+)\s*(?:\([^)]*\))?\s*:")

NOISY = """\
base: paper-experiment-1
name: noisy
sensor: {noise_std_deg: [0.01]}
paper_table: table2
"""
CAMPAIGN = """\
name: docs-campaign
scenario: paper-simulation
set: {duration: 0.1, metrics.windows: [[0.0, 0.1]]}
controllers: [cnftsm_sta, sm_sta]
samples: 2
seed: 1
vary:
  plant.friction.Fv: !UniformVector {min: [0.4, 0.2], max: [0.6, 0.4]}
grid:
  plant.payload_mass: [0.0, 0.5]
  delay_samples: [0, 1]
"""
MARGIN = """\
scenario: paper-simulation
set: {duration: 0.1}
controllers: [sm_sta]
parameter: plant.payload_mass
range: [0.0, 0.5]
"""
TUNE = """\
scenario: paper-simulation
set: {duration: 0.1, metrics.windows: [[0.05, 0.1]]}
controller: sm_sta
start: paper-simulation
search: {eta1: [0.5, 20.0], k1: [0.1, 10.0]}
objective: {rmse: 1.0}
budget: 7
popsize: 3
seed: 1
"""
TUNE_STUDY = """\
scenario: paper-simulation
set: {duration: 0.1, metrics.windows: [[0.05, 0.1]]}
start: paper-simulation
objective: {rmse: 1.0}
robust:
  samples: 2
  vary: {plant.payload_mass: !Uniform {min: 0.0, max: 1.0}}
held_out: {samples: 3, seed: 1001}
compare_unmodified: false
popsize: 3
budget: 8
seed: 1
controllers:
  sm_sta: {search: {k1: [0.1, 10.0]}}
  nftsm_fast: {search: {K1: [0.1, 20.0]}}
"""


def documented():
    """{command: [names]} of every outputs block in docs/*.md and README.md."""
    found = {}
    for path in sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]:
        lines = path.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines):
            mark = MARK.match(line)
            if not mark:
                continue
            bullets = []
            for item in lines[i + 1 :]:
                if item.startswith("- "):
                    bullets.append(item[2:])
                elif item.startswith("  ") and bullets:
                    bullets[-1] += " " + item.strip()
                else:
                    break
            names = []
            for bullet in bullets:
                head = HEAD.match(bullet)
                assert head, f"{path.name}: an outputs item does not start with its names: {bullet}"
                names += re.findall(r"`([^`]+)`", head.group(1))
            assert names, f"{path.name}: the outputs block of {mark.group(1)} lists nothing"
            assert mark.group(1) not in found, f"two outputs blocks of {mark.group(1)}"
            found[mark.group(1)] = names
    return found


def _pattern(name):
    parts = re.split(r"(<[^>/]+>)", name.rstrip("/"))
    body = "".join("[^/]+" if p.startswith("<") else re.escape(p) for p in parts)
    return re.compile(body + ("/.+" if name.endswith("/") else "") + "$")


def written(folder):
    """Every file under ``folder`` as a relative path, hidden files and folders aside."""
    return sorted(
        str(p.relative_to(folder))
        for p in Path(folder).rglob("*")
        if p.is_file() and not any(part.startswith(".") for part in p.relative_to(folder).parts)
    )


# Figures at the lowest resolution allowed: what is checked here is their names.
LOW_DPI = ["--dpi", "50"]


def _study(tmp, name, text, argv):
    spec = tmp / f"{name}.yaml"
    spec.write_text(text)
    out = tmp / name
    assert main([*argv(spec), "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """{command: the folder it wrote}, every command of an outputs block run once."""
    tmp = tmp_path_factory.mktemp("docs-outputs")
    return {
        "reproduce": _study(
            tmp,
            "noisy",
            NOISY,
            lambda f: [
                "reproduce",
                "--scenario",
                str(f),
                "--controllers",
                "cnftsm_sta",
                "--duration",
                "0.1",
                "--jobs",
                "1",
                "--csv",
                "--replicates",
                "2",
                *LOW_DPI,
            ],
        ),  # fmt: skip
        "campaign": _study(
            tmp, "campaign", CAMPAIGN, lambda f: ["campaign", str(f), "--workers", "1", *LOW_DPI]
        ),
        "margin": _study(
            tmp, "margin", MARGIN, lambda f: ["margin", str(f), "--workers", "1", *LOW_DPI]
        ),
        "tune": _study(tmp, "tune", TUNE, lambda f: ["tune", str(f), "--workers", "1", *LOW_DPI]),
        "tune study": _study(
            tmp, "study", TUNE_STUDY, lambda f: ["tune", str(f), "--workers", "1", *LOW_DPI]
        ),
    }


def test_every_study_command_has_an_outputs_list():
    assert sorted(documented()) == ["campaign", "margin", "reproduce", "tune", "tune study"]


@pytest.mark.parametrize("command", ["reproduce", "campaign", "margin", "tune", "tune study"])
def test_the_documented_files_are_the_written_ones(folders, command):
    names = documented()[command]
    files = written(folders[command])
    missing = [n for n in names if not any(_pattern(n).match(f) for f in files)]
    unlisted = [f for f in files if not any(_pattern(n).match(f) for n in names)]
    assert not missing, f"{command}: documented, not written: {missing}"
    assert not unlisted, f"{command}: written, not documented: {unlisted}"


def test_the_patterns_read_as_stated():
    assert _pattern("<scenario>/<controller>.npz").match("exp/cnftsm_sta.npz")
    assert not _pattern("<scenario>/<controller>.npz").match("replicates/seed-1/exp/a.npz")
    assert _pattern("runs.parquet/").match("runs.parquet/part-all.parquet")
    assert not _pattern("runs.parquet/").match("runs.parquet")
    assert _pattern("figures/metrics_vs_<parameter>.png").match(
        "figures/metrics_vs_plant_payload_mass.png"
    )
    assert _pattern("replicates/seed-<seed>/<scenario>/<controller>.csv").match(
        "replicates/seed-1/noisy/sm_sta.csv"
    )
