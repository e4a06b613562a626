"""A study's identity holds the content of every file it reads: the scenario and each of its
``base:`` files, the arm's URDF, gains files and plug-in modules. Edit one and the study is
another one: a folder that holds the old one refuses to resume, naming the file that changed.
"""

import hashlib
import json
import os

from ..controllers.registry import source_file
from ..files import open_regular, read_regular
from ..plant.arm_model import default_urdf_path
from ..scenario.loading import scenario_files

_FILE_SUFFIXES = (".yaml", ".yml", ".urdf", ".sdf", ".xml", ".py")


def file_digest(path):
    """SHA-256 of the file's bytes (a file that cannot be read, or that is not a regular file:
    its error, so a change shows)."""
    digest = hashlib.sha256()
    try:
        with open_regular(path, "input file") as f:  # a FIFO or device: refused, never read
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    except (OSError, ValueError) as err:  # a ConfigError (ValueError) has no strerror
        return f"unreadable: {getattr(err, 'strerror', None) or err}"
    return digest.hexdigest()


def _strings(value):
    """Every string in ``value`` (nested mappings, lists and tuples)."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        value = list(value.values())
    return [s for v in value for s in _strings(v)] if isinstance(value, (list, tuple)) else []


def input_files(scenario_ref=None, scenario=None, controllers=(), values=()):
    """Every file a study reads, as absolute paths in a stable order: the scenario's files,
    its URDF (the package's arm when it names none) and gains files, the plug-in modules of
    ``controllers``, and any file named by a string among ``values`` (a grid's gains files, a
    tune's start)."""
    files = []
    if scenario_ref is not None:
        files += scenario_files(scenario_ref)
    strings = _strings(list(values))
    if scenario is not None:
        urdf = scenario.plant.urdf or os.path.abspath(default_urdf_path())
        strings = [urdf, *_strings(scenario.gains), *strings]
    for text in strings:
        if text.endswith(_FILE_SUFFIXES) and os.path.isfile(text):
            files.append(os.path.abspath(text))
    for controller in controllers:
        path = source_file(controller)
        if path:
            files.append(path)
    return list(dict.fromkeys(files))


_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def input_digests(files):
    """{path: SHA-256 of its content} of ``files`` (a file of this package by its path in
    the package, so the identity does not depend on where it is installed)."""
    return {_key(path): file_digest(path) for path in files}


_IN_PACKAGE = "drake_cable_arm/"


def _key(path):
    """An input file's key in ``input_digests``: a file of this package by its path in it."""
    if os.path.commonpath([_PACKAGE, path]) == _PACKAGE:
        return _IN_PACKAGE + os.path.relpath(path, _PACKAGE)
    return path


def _path(key):
    """The file a key of ``input_digests`` names (``_key`` read back)."""
    return os.path.join(_PACKAGE, key[len(_IN_PACKAGE) :]) if key.startswith(_IN_PACKAGE) else key


INPUTS_COMMENT = "# drake-cable-arm inputs: "  # a stored scenario's record of its inputs


def inputs_comment(scenario, controllers=()):
    """The first line of a stored scenario (a campaign's ``samples/<i>.yaml``): a YAML comment
    holding {file: SHA-256} of every file it reads (its URDF, gains files, plug-ins), so that
    a replay can say which of them changed since (``changed_since``)."""
    files = input_files(scenario=scenario, controllers=controllers)
    return INPUTS_COMMENT + json.dumps(input_digests(files), sort_keys=True) + "\n"


def changed_since(path, max_bytes=1_000_000):
    """The files whose content differs from what the stored scenario at ``path`` recorded
    (``inputs_comment``); [] when it records nothing (a scenario of the user's) or all match."""
    try:
        head = read_regular(path, "scenario file", max_bytes).split(b"\n", 1)[0].decode()
    except (OSError, ValueError):
        return []
    if not head.startswith(INPUTS_COMMENT):
        return []
    try:
        stored = json.loads(head[len(INPUTS_COMMENT) :])
        if not isinstance(stored, dict):
            raise ValueError("not a mapping")
    except ValueError:
        return ["(its record of them is damaged)"]
    current = {key: file_digest(_path(str(key))) for key in stored}
    return changed_inputs(stored, current)


def changed_inputs(stored, current):
    """The paths whose content differs between two ``input_digests`` (or that only one has),
    for a refusal that names them."""
    return sorted(p for p in set(stored) | set(current) if stored.get(p) != current.get(p))
