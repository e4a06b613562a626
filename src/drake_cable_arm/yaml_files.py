"""Reading the YAML files a user gives (scenario, campaign, tune, gains and gain-margin files)
with one strict loader, so that each is refused the same way, in one line naming the file:

* a file larger than ``MAX_FILE_BYTES``, binary data (NUL bytes) or text that is not UTF-8;
* a syntax error or a tab (by line and column), a duplicate key (with the line of the first);
* aliases that would expand to more than ``MAX_NODES`` nodes (a "billion laughs" document is
  measured on its node graph, before anything is expanded) or nest deeper than ``MAX_DEPTH``.

Plain scalars are read as YAML 1.2 reads them (``true``/``false`` only are booleans, so a
``no`` or ``on`` stays a string) with the number spellings of YAML 1.1 and 1.2 both read as
numbers: ``5e-1``, ``1.0e9``, ``1e-1``, ``.5``, ``1_000``, ``0x1F``, ``0o17``, ``.inf``,
``.nan``. A tagged mapping (``!Uniform {min: 0, max: 1}``) becomes a ``Tagged`` dict whose
``tag`` is the tag without its ``!``.

Messages quote values through ``excerpt`` (at most ``EXCERPT_CHARS`` characters).
"""

import copy
import re
import threading

import yaml

from .errors import ConfigError
from .files import read_regular

MAX_FILE_BYTES = 1_000_000  # a scenario or spec file is a few kB; a gains file less
MAX_NODES = 100_000  # nodes of the document with every alias expanded
MAX_DEPTH = 64  # nesting of mappings and lists
EXCERPT_CHARS = 60


def excerpt(value, limit=EXCERPT_CHARS):
    """``repr(value)`` cut to ``limit`` characters (``...`` marks a cut): what a message may
    quote of a value, however large it is."""
    try:
        text = repr(value) if not isinstance(value, str) else repr(value[: limit + 1])
    except RecursionError:  # a self-referencing alias
        text = f"<a recursive {type(value).__name__}>"
    except Exception:  # noqa: BLE001 - a repr that fails (a plug-in's object) is still named
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def name_excerpt(name, limit=EXCERPT_CHARS):
    """A key as a message names it: a string as it is (cut), anything else as ``excerpt``."""
    if isinstance(name, str):
        return name if len(name) <= limit else name[: limit - 3] + "..."
    return excerpt(name, limit)


def printable(text, keep="\n"):
    """``text`` with every control character but those in ``keep`` written as its escape
    (``\\x1b``): text read from a file (a cache, a log) never drives the terminal."""
    return "".join(c if c in keep or c.isprintable() else repr(c)[1:-1] for c in text)


def one_line(err, limit=300):
    """An exception's message on one line, cut to ``limit`` characters."""
    text = " ".join(str(err).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class Tagged(dict):
    """A mapping that carried a YAML tag: ``tag`` is its name (``Uniform`` for ``!Uniform``)."""

    tag = ""


def plain(node):
    """``node`` with every ``Tagged`` mapping as ``pydrake.common.yaml.yaml_load`` gives it:
    a dict whose ``_tag`` key holds the tag (``!Uniform``)."""
    if isinstance(node, Tagged):
        return {"_tag": "!" + node.tag, **{k: plain(v) for k, v in node.items()}}
    if isinstance(node, dict):
        return {k: plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [plain(v) for v in node]
    return node


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with duplicate keys refused, tags kept (``Tagged``) and the plain scalars of
    the module docstring."""


_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_INT = re.compile(r"^(?:[-+]?0b[0-1_]+|[-+]?0o[0-7_]+|[-+]?0x[0-9a-fA-F_]+|[-+]?[0-9][0-9_]*)$")

StrictLoader.yaml_implicit_resolvers = {
    first: [
        (tag, regexp)
        for tag, regexp in resolvers
        if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float", "tag:yaml.org,2002:int")
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:int", _INT, list("-+0123456789"))
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def _construct_int(loader, node):
    text = loader.construct_scalar(node).replace("_", "")
    sign = -1 if text.startswith("-") else 1
    text = text.lstrip("+-")
    for prefix, base in (("0b", 2), ("0o", 8), ("0x", 16)):
        if text.startswith(prefix):
            return sign * int(text[2:], base)
    return sign * int(text, 10)  # YAML 1.2: a leading 0 is decimal


def _construct_float(loader, node):
    text = loader.construct_scalar(node).replace("_", "").lower()
    if text.endswith((".inf", ".nan")):
        value = float("nan") if "nan" in text else float("inf")
        return -value if text.startswith("-") else value
    return float(text)


def _construct_mapping(loader, node):
    loader.flatten_mapping(node)
    mapping = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a name, not {excerpt(key)}", key_node.start_mark
            ) from None
        if key in mapping:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"duplicate key {excerpt(key)} (also on line {mapping[key][0] + 1})",
                key_node.start_mark,
            )
        mapping[key] = (key_node.start_mark.line, loader.construct_object(value_node, deep=True))
    return {k: v for k, (_, v) in mapping.items()}


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = Tagged(_construct_mapping(loader, node))
    else:
        value = Tagged()
    value.tag = tag_suffix
    return value


StrictLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
StrictLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)
StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
StrictLoader.add_multi_constructor("!", _construct_tagged)


def read_text(path, what):
    """The UTF-8 text of ``path``; ConfigError naming ``what`` and the file when it is missing,
    a folder, a FIFO or a device (``files.open_regular``: it never blocks), larger than
    MAX_FILE_BYTES, binary or not UTF-8."""
    label = f"{what} file {excerpt(str(path), 200)}"
    why = f"a {what} file is a few kB of text"
    raw = read_regular(path, f"{what} file", MAX_FILE_BYTES, why=why)
    if b"\0" in raw:
        raise ConfigError(
            f"{label} is not a YAML text file (it holds NUL bytes: binary data?)",
            file=str(path),
            path=None,
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ConfigError(
            f"{label} is not UTF-8 text: byte 0x{raw[err.start]:02x} on line {line} "
            "cannot be decoded",
            file=str(path),
            path=None,
        ) from None


# Texts already parsed, with what they gave: parsing is a pure function of the text, and the
# same few files (the built-in scenarios, a study's scenario) are read many times in one
# process (a study's runs, its reports; ~10 ms a parse). At most MAX_KEPT texts of at most
# MAX_KEPT_CHARS characters each are kept, the oldest dropped first; a text that fails is not.
MAX_KEPT = 256
MAX_KEPT_CHARS = 65_536
_PARSED = {}
_PARSED_LOCK = threading.Lock()  # (a study's threads may read files at once)


def parse_text(text, label, file=None):
    """(data, root node) of YAML ``text``; ConfigError starting with ``label`` (e.g.
    ``campaign file 'a.yaml'``) for a syntax error, a tab, a duplicate key or aliases that
    expand too far (``file``, where given: the file it names). An empty document is None.
    The data is the caller's own (a copy); the root node is shared: read it, never change it."""
    kept = _PARSED.get(text)
    if kept is None:
        kept = _parse_uncached(text, label, file)
        if len(text) <= MAX_KEPT_CHARS:
            with _PARSED_LOCK:
                while len(_PARSED) >= MAX_KEPT:
                    del _PARSED[next(iter(_PARSED))]
                _PARSED[text] = kept
    data, root = kept
    return copy.deepcopy(data), root


def _parse_uncached(text, label, file):
    """parse_text's work: the text composed once, its node graph measured (``_check_size``),
    then constructed."""
    try:
        loader = StrictLoader(text)
        try:
            root = loader.get_single_node()
            _check_size(root, label, file)
            data = loader.construct_document(root) if root is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = err.problem or err.context or "invalid YAML"
        if "\t" in problem or "'\\t'" in problem:
            problem = "a tab character: indent with spaces"
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"
        raise ConfigError(f"{label}: {where}: {one_line(problem)}", path=None, file=file) from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{label}: {one_line(err)}", path=None, file=file) from None
    except RecursionError:
        raise ConfigError(
            f"{label}: nests deeper than {MAX_DEPTH} levels", path=None, file=file
        ) from None
    return data, root


def _check_size(root, label, file):
    """Refuses a node graph that expands (aliases followed) past MAX_NODES nodes or nests past
    MAX_DEPTH, counted once per distinct node (memoised), so a bomb costs nothing to measure."""
    sizes = {}

    def size(node, depth, path):
        if depth > MAX_DEPTH:
            raise ConfigError(
                f"{label}: nests deeper than {MAX_DEPTH} levels", path=None, file=file
            )
        key = id(node)
        if key in path:
            raise ConfigError(
                f"{label}: an alias refers to itself (line {node.start_mark.line + 1})",
                path=None,
                file=file,
            )
        if key in sizes:
            return sizes[key]
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        total = 1
        for child in children:
            total += size(child, depth + 1, path | {key})
            if total > MAX_NODES:
                raise ConfigError(
                    f"{label}: line {node.start_mark.line + 1}: its aliases expand to more than "
                    f"{MAX_NODES} values (an alias bomb?): write the values out or use fewer "
                    "aliases",
                    path=None,
                    file=file,
                )
        sizes[key] = total
        return total

    if root is not None:
        size(root, 0, frozenset())


def load_file(path, what):
    """The data of the YAML file ``path`` (see the module docstring); ConfigError naming
    ``what`` (``campaign``, ``tune``, ``gains``...) and the file otherwise."""
    return _load_with_root(path, what)[0]


def _load_with_root(path, what):
    text = read_text(path, what)
    return parse_text(text, f"{what} file {excerpt(str(path), 200)}", file=str(path))


def load_mapping(path, what, keys=None):
    """``load_file`` of a file that must hold a mapping (an empty file is ``{}``)."""
    return read_mapping(path, what, keys)[0]


def read_mapping(path, what, keys=None):
    """(``load_mapping``'s data, the root node for ``position``)."""
    data, root = _load_with_root(path, what)
    if data is None:
        return {}, None
    if not isinstance(data, dict):
        allowed = f" of {', '.join(keys)}" if keys else ""
        raise ConfigError(
            f"{what} file {excerpt(str(path), 200)} holds {type(data).__name__} "
            f"{excerpt(data)}, not a mapping{allowed}",
            path=None,
            file=str(path),
        )
    return data, root


def position(root, path):
    """``line L, column C`` (1-based) of the entry at the YAML path ``path`` (``grid.seed[2]``:
    a mapping key is matched whole, dots and brackets in it included) in the node tree
    ``root``; None when the file does not hold it."""
    node, mark, rest = root, None, path
    while rest and node is not None:
        if isinstance(node, yaml.MappingNode):
            found = [
                (k, v)
                for k, v in node.value
                if isinstance(k, yaml.ScalarNode)
                and (rest == k.value or rest.startswith((k.value + ".", k.value + "[")))
            ]
            if not found:
                return None
            key, node = max(found, key=lambda kv: len(kv[0].value))
            mark, rest = key.start_mark, rest[len(key.value) :].removeprefix(".")
        elif isinstance(node, yaml.SequenceNode) and (index := re.match(r"\[(\d+)\]", rest)):
            i = int(index.group(1))
            if i >= len(node.value):
                return None
            node, rest = node.value[i], rest[index.end() :].removeprefix(".")
            mark = node.start_mark
        else:
            return None
    return None if mark is None or rest else f"line {mark.line + 1}, column {mark.column + 1}"
