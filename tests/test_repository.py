"""The repository stands alone: no file points to a folder outside it, and the model card and
the paper's citation it relies on are inside.

Guards against a README, docstring, YAML comment, URDF comment or table text that sends a
reader to material a clone does not have.
"""

import os
import re

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), os.pardir))
TEXT = (".py", ".md", ".yaml", ".yml", ".urdf", ".toml", ".txt", ".cfg", "Makefile")
OUTSIDE = re.compile(r"\.\./" + "shared|/wo" + r"rk/|\.\./\.\./\.\.")


def _files():
    for folder in ("src", "tests", "benchmarks", "models", "docs", "examples"):
        for base, dirs, names in os.walk(os.path.join(ROOT, folder)):
            dirs[:] = [d for d in dirs if not d.startswith(".") and d != "__pycache__"]
            for name in names:
                if name.endswith(TEXT):
                    yield os.path.join(base, name)
    for name in ("README.md", "Makefile", "pyproject.toml", "CHANGELOG.md"):
        if os.path.isfile(os.path.join(ROOT, name)):
            yield os.path.join(ROOT, name)


def test_no_file_points_outside_the_repository():
    hits = []
    for path in _files():
        with open(path, encoding="utf-8", errors="replace") as f:
            for number, line in enumerate(f, start=1):
                if OUTSIDE.search(line):
                    hits.append(f"{os.path.relpath(path, ROOT)}:{number}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_model_card_and_citation_are_in_the_repository():
    with open(os.path.join(ROOT, "docs", "model.md"), encoding="utf-8") as f:
        card = f.read()
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    for text in (card, readme):
        assert "10.1109/ACCESS.2018.2868785" in text and "IEEE Access" in text
    for section in (
        "## The plant",
        "### Time-delay estimation",
        "### Integrals",
        "### Where we depart from the printed equations",
        "## Scenarios",
        "## The 3-joint arm",
    ):
        assert section in card


# --------------------------------------------------------------------------------------------
# The README is an entry point and the docs stay true: links, paths, commands, example files.

README = os.path.join(ROOT, "README.md")
FENCE = re.compile(r"^\s*```")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
PATH_IN_CODE = re.compile(r"(?<![\w./-])((?:examples|models)/[\w./-]*\w)")


def _pages():
    docs = os.path.join(ROOT, "docs")
    return [README] + sorted(
        os.path.join(docs, name) for name in os.listdir(docs) if name.endswith(".md")
    )


def _split(path):
    """(prose lines, code blocks as (language, text)) of a Markdown file."""
    prose, blocks, block, language = [], [], None, ""
    with open(path, encoding="utf-8") as f:
        for line in f:
            if FENCE.match(line):
                if block is None:
                    block, language = [], line.strip().strip("`").strip()
                else:
                    blocks.append((language, "".join(block)))
                    block = None
            elif block is None:
                prose.append(line)
            else:
                block.append(line)
    assert block is None, f"{path}: a code block is not closed"
    return prose, blocks


def _anchors(path):
    """The GitHub anchors of the headings of a Markdown file."""
    prose, _ = _split(path)
    anchors = set()
    for line in prose:
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            anchors.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return anchors


def _commands(path):
    """Every ``drake-cable-arm ...`` command line of the shell blocks of a page, as argv lists
    without the program (continuation lines joined, comments and a trailing & dropped)."""
    import shlex

    _, blocks = _split(path)
    commands = []
    for language, text in blocks:
        if language not in ("sh", "bash", ""):
            continue
        for line in text.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[-1] == "&":
                words = words[:-1]
            if words and words[0] == "drake-cable-arm":
                commands.append(words[1:])
    return commands


def test_readme_is_an_entry_point():
    with open(README, encoding="utf-8") as f:
        text = f.read()
    assert len(text.splitlines()) <= 300
    assert "make demo" in text and "make test" in text
    assert "source .venv/bin/activate" in text
    for page in _pages()[1:]:
        assert f"(docs/{os.path.basename(page)})" in text, f"README does not link {page}"


def test_every_relative_link_resolves():
    bad = []
    for page in _pages():
        prose, _ = _split(page)
        for target in LINK.findall("".join(prose)):
            if re.match(r"[a-z]+:", target):
                continue  # https:, mailto:
            file_part, _, anchor = target.partition("#")
            resolved = os.path.normpath(os.path.join(os.path.dirname(page), file_part or page))
            where = f"{os.path.relpath(page, ROOT)}: ({target})"
            if not os.path.exists(resolved):
                bad.append(f"{where}: no such file")
            elif anchor and resolved.endswith(".md") and anchor not in _anchors(resolved):
                bad.append(f"{where}: no heading with that anchor")
    assert not bad, "\n".join(bad)


def test_every_example_and_model_path_in_code_exists():
    bad = []
    for page in _pages():
        for _, text in _split(page)[1]:
            for path in PATH_IN_CODE.findall(text):
                file_path = path.split(":")[0]
                if not os.path.exists(os.path.join(ROOT, file_path)):
                    bad.append(f"{os.path.relpath(page, ROOT)}: {path}")
    assert not bad, "\n".join(bad)


def test_every_documented_command_parses():
    """Each ``drake-cable-arm`` line of the README and the docs names a subcommand that
    ``--help`` lists and parses with its options (nothing runs)."""
    from drake_cable_arm.cli import parser

    listed = re.search(r"\{([\w,-]+)\}", parser().format_help())
    assert listed, "the --help of drake-cable-arm lists no subcommands"
    subcommands = set(listed.group(1).split(","))
    readme_commands = _commands(README)
    assert len(readme_commands) >= 8, "the README's tour is gone"
    bad = []
    for page in _pages():
        for argv in _commands(page):
            where = f"{os.path.relpath(page, ROOT)}: drake-cable-arm {' '.join(argv)}"
            if argv[0].startswith("-"):
                continue  # --help, --version
            if argv[0] not in subcommands:
                bad.append(f"{where}: {argv[0]} is not a subcommand")
                continue
            try:
                parser().parse_args(argv)
            except SystemExit as err:
                bad.append(f"{where}: does not parse (exit {err.code})")
    assert not bad, "\n".join(bad)


def test_python_examples_import_what_exists():
    import ast
    import importlib

    bad = []
    for page in _pages():
        for language, text in _split(page)[1]:
            if language != "python":
                continue
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.ImportFrom) and node.module.startswith("drake_cable_arm"):
                    module = importlib.import_module(node.module)
                    for alias in node.names:
                        if not hasattr(module, alias.name):
                            bad.append(f"{os.path.relpath(page, ROOT)}: {node.module}.{alias.name}")
    assert not bad, "\n".join(bad)


def _kind(path):
    with open(path, encoding="utf-8") as f:
        keys = set(re.findall(r"^(\w+):", f.read(), flags=re.MULTILINE))
    if "search" in keys or "controller" in keys:
        return "tune"
    if "parameter" in keys:
        return "margin"
    if "scenario" in keys:
        return "campaign"
    if keys & {"base", "name", "duration", "reference", "plant", "sensor"}:
        return "scenario"
    return "gains"


def test_every_example_file_loads():
    """Each YAML file of examples/ loads with the loader of its kind: a scenario, a campaign,
    a tune, or a gains file of at least one controller (built-in or the example plug-in)."""
    from drake_cable_arm.controllers import CONTROLLERS, load_gains
    from drake_cable_arm.scenario import load_scenario
    from drake_cable_arm.studies.campaign import load_campaign
    from drake_cable_arm.studies.margin import load_margin
    from drake_cable_arm.studies.tune import load_tune_file

    folder = os.path.join(ROOT, "examples")
    names = sorted(n for n in os.listdir(folder) if n.endswith((".yaml", ".yml")))
    assert names
    kinds = {}
    plugin = os.path.join(folder, "tde_pd.py") + ":TDE_PD"
    for name in names:
        path = os.path.join(folder, name)
        kinds[name] = kind = _kind(path)
        if kind == "scenario":
            assert load_scenario(path).duration > 0
        elif kind == "campaign":
            assert load_campaign(path).num_samples >= 1
        elif kind == "tune":
            assert load_tune_file(path).budget >= 1
        elif kind == "margin":
            assert load_margin(path).controllers
        else:
            loaded = []
            for controller in (*CONTROLLERS, plugin):
                try:
                    loaded.append(load_gains(controller, path))
                except ValueError:
                    pass
            assert loaded, f"{name} is a gains file of no controller"
    assert {"scenario", "campaign", "tune", "gains"} <= set(kinds.values()), kinds


def test_benchmarks_stay_small():
    folder = os.path.join(ROOT, "benchmarks")
    lines = 0
    for name in os.listdir(folder):
        if name.endswith(".py"):
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                lines += len(f.read().splitlines())
    # one claim per module; 0.3 adds start-up, the bridge per side, figures and scenario loading
    assert lines <= 1500


def test_every_package_name_a_benchmark_imports_exists():
    """benchmarks/ import the package's names inside their functions (``make bench`` only runs
    them): each ``from drake_cable_arm... import name`` must still resolve, so that a rename
    in the package cannot leave a benchmark broken until someone runs it."""
    import ast
    import importlib

    folder = os.path.join(ROOT, "benchmarks")
    missing, seen = [], 0
    for name in sorted(os.listdir(folder)):
        if not name.endswith(".py"):
            continue
        with open(os.path.join(folder, name), encoding="utf-8") as f:
            tree = ast.parse(f.read())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                "drake_cable_arm"
            ):
                module = importlib.import_module(node.module)
                for alias in node.names:
                    seen += 1
                    if not hasattr(module, alias.name):
                        try:
                            importlib.import_module(f"{node.module}.{alias.name}")
                        except ImportError:
                            missing.append(f"{name}: {node.module}.{alias.name}")
    assert seen > 20 and not missing


def test_every_yaml_example_in_the_docs_loads(tmp_path):
    """A YAML block of the README or the docs is a file a reader can save and use: it loads as
    a scenario, campaign, tune, margin or gains file (a block that starts ``# excerpt`` is a
    part)."""
    from drake_cable_arm.controllers import CONTROLLERS, load_gains
    from drake_cable_arm.scenario import load_scenario
    from drake_cable_arm.studies.campaign import load_campaign
    from drake_cable_arm.studies.margin import load_margin
    from drake_cable_arm.studies.tune import load_tune_file

    path = tmp_path / "example.yaml"
    count = 0
    for page in _pages():
        for language, text in _split(page)[1]:
            if language != "yaml" or text.startswith("# excerpt"):
                continue
            path.write_text(text, encoding="utf-8")
            kind, count = _kind(path), count + 1
            where = f"{os.path.relpath(page, ROOT)}: {text.splitlines()[0]}"
            if kind == "gains" and not text.startswith("gains:"):
                assert any(_loads(load_gains, c, path) for c in CONTROLLERS), where
            else:
                loader = {
                    "campaign": load_campaign,
                    "tune": load_tune_file,
                    "margin": load_margin,
                }.get(kind, load_scenario)
                loader(str(path))
    assert count >= 8


def _loads(load, controller, path):
    try:
        load(controller, str(path))
    except ValueError:
        return False
    return True
