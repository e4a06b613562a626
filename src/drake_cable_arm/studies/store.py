"""The one resume store of every study (reproduce, campaign, margin, tune): a folder claimed by
a manifest, and records written as Parquet parts, each atomically (a temporary name with a
leading ``.``, renamed) and stamped with the study's hash, read back verified. Nothing is
pickled or unpickled. See docs/campaigns.md ("Interruption and resuming").

    DIR/<kind>.json            {"kind", "hash", "name", "inputs", "study"}: written first
    DIR/<table>/part-*.parquet the records: a part per batch of finished runs (campaign,
                               margin), per generation (tune), per saved run (reproduce)

Refused by name (ConfigError, one line): a folder holding another kind of study, another study
of this kind (or this one whose input files, named, were edited since), a damaged manifest or
part, a part of another study, one lacking a column, one holding a record outside the plan,
and a non-empty folder holding no study (except for a ``shared`` kind, reproduce, whose records
each carry their own key, so that several studies of it may fill one folder).
"""

import json
import math
import os
import uuid

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ConfigError
from ..files import atomic_write, open_regular, read_regular
from .identity import changed_inputs

KINDS = ("reproduce", "campaign", "margin", "tune")
STAMP = b"study"  # the schema metadata key of a part: the study's hash
# What folders written before the one store named the hash: a campaign's parts stamped it as
# ``campaign``, a tune's manifest held it as ``digest``. Read, never written.
LEGACY_STAMP = b"campaign"
LEGACY_HASH = "digest"
MAX_MANIFEST_BYTES = 10_000_000


def _short(err, n=100):
    return " ".join(str(err).split())[:n]


class StudyStore:
    """The records of one study in ``out_dir`` (see the module docstring).

    Args:
        out_dir: the study's folder (created if missing).
        kind: one of KINDS; names the manifest ``<kind>.json``.
        digest: the study's hash (what decides its records); every part is stamped with it.
        name: the study's name, for messages.
        inputs: {file: SHA-256} of every file the study reads (``identity.input_digests``):
            required, and not empty unless ``shared``, so that no kind can forget its
            identity; a resume after one of them changed is refused, naming it.
        canonical: the study's canonical text, kept in the manifest for a reader.
        table: the Parquet dataset folder of the records; keys: the columns of a record's key.
        shared: the folder may hold records of several studies of this kind (reproduce):
            each record is matched by its own key columns, and the manifest names the study
            last run into the folder, never refusing another.
        infer: without ``self.schema``, type the columns by ``schema_of`` (False: by pyarrow).
        stamp_column: a shared store's parts are each stamped with this column of their
            records (reproduce: ``key``); a part whose records hold another value, or lack
            the column, is foreign and refused.
    """

    def __init__(
        self,
        out_dir,
        kind,
        digest="",
        *,
        inputs,
        name="",
        canonical="",
        table="runs.parquet",
        keys=("sample", "controller"),
        shared=False,
        infer=True,
        stamp_column=None,
    ):
        if kind not in KINDS:
            raise ValueError(f"kind = {kind!r}: one of {', '.join(KINDS)}")
        if not isinstance(inputs, dict) or not (inputs or shared):
            raise ValueError(
                f"inputs = {inputs!r}: a {kind}'s identity needs the SHA-256 of every file it "
                "reads ({file: digest}, studies.identity.input_digests)"
            )
        self.out_dir, self.kind, self.hash, self.name = out_dir, kind, digest, name
        self.inputs, self.canonical, self.table = dict(inputs), canonical, table
        self.keys = tuple(keys)
        self.shared, self.infer, self.stamp_column = shared, infer, stamp_column
        self.parts = os.path.join(out_dir, table)
        self.manifest = os.path.join(out_dir, f"{kind}.json")
        self.schema = None  # set by the study: every part is written with it

    # -- the folder -------------------------------------------------------------------------

    def check(self, field="--out"):
        """What ``open`` refuses, without writing anything: returns True when the folder
        holds this study already (a resume), False when ``open`` would claim it."""
        for other in KINDS:
            if other != self.kind and os.path.lexists(os.path.join(self.out_dir, f"{other}.json")):
                raise ConfigError(
                    f"{field} {self.out_dir!r} holds a {other} ({other}.json), not a "
                    f"{self.kind}: choose another folder",
                    path=field,
                )
        if not os.path.lexists(self.manifest):
            others = sorted(n for n in _listing(self.out_dir) if not n.startswith("."))
            if others and not self.shared:
                raise ConfigError(
                    f"{field} {self.out_dir!r} is not empty and holds no {self.kind} "
                    f"({', '.join(others[:3])}...): choose an empty folder",
                    path=field,
                )
            return False
        held = self._held(field)
        stored = held.get("inputs") if isinstance(held.get("inputs"), dict) else {}
        # Edited since: a file both read, of other content (a file only one reads makes
        # another study, refused below by its hash unless the folder is shared).
        changed = [
            p for p in changed_inputs(stored, self.inputs) if p in stored and p in self.inputs
        ]
        if changed and (self.shared or held.get("name") == self.name):
            files = ", ".join(repr(p) for p in changed[:3])
            more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
            named = self.name == self.kind or self.name.startswith(self.kind + " ")  # a tune's
            label = self.name if named else f"{self.kind} {self.name}"
            raise ConfigError(
                f"{field} {self.out_dir!r} holds {label} run with other content of {files}{more} "
                "(edited since): its records would mix two inputs, so it is not resumed; restore "
                "the file or choose another folder",
                path=field,
            )
        if not self.shared and held.get("hash") != self.hash:
            raise ConfigError(
                f"{field} {self.out_dir!r} holds a different {self.kind} "
                f"(hash {str(held.get('hash'))[:16]}, this one {self.hash[:16]}): choose "
                "another folder or empty it",
                path=field,
            )
        return True

    def open(self, field="--out"):
        """Claims ``out_dir`` for this study (see the module docstring for what is refused).
        Returns True when it already held this study (a resume)."""
        resumed = self.check(field)
        os.makedirs(self.parts, exist_ok=True)
        if resumed and not self.shared:
            return True
        # A shared folder's manifest names the study last run into it (its records keep their
        # own keys): rewritten by every study that opens it.
        record = {"kind": self.kind, "hash": self.hash or None, "name": self.name}
        record.update(inputs=self.inputs, study=self.canonical)
        atomic_write(self.manifest, lambda f: json.dump(record, f, indent=1))
        return resumed

    def _held(self, field):
        """The manifest's mapping; ConfigError naming the file when it is damaged."""
        name = os.path.basename(self.manifest)
        try:
            if os.path.islink(self.manifest):
                raise ConfigError("a symbolic link", path=None)
            raw = read_regular(self.manifest, "it", MAX_MANIFEST_BYTES, named=False)
            held = json.loads(raw.decode("utf-8"))
            if not isinstance(held, dict):
                raise ConfigError("not a mapping", path=None)
            if "hash" not in held and LEGACY_HASH in held:
                held["hash"] = held[LEGACY_HASH]
        except (OSError, ValueError) as err:
            why = f"is damaged ({_short(err, 80)})"
            raise self._unknown(name, why, field) from None
        if not self.shared and not isinstance(held.get("hash"), str):
            raise self._unknown(name, f"holds no {self.kind} hash", field)
        return held

    def _unknown(self, name, why, field):
        return ConfigError(
            f"{field} {self.out_dir!r}: {name} {why}: the folder's {self.kind} is unknown; "
            "empty the folder or choose another",
            path=field,
            file=self.manifest,
        )

    # -- the records ------------------------------------------------------------------------

    def part_path(self, part=None):
        """The path of part ``part`` (a name without extension; None: a new unique one)."""
        return os.path.join(self.parts, f"{part or 'part-' + uuid.uuid4().hex[:12]}.parquet")

    def part_files(self):
        names = _listing(self.parts)
        return sorted(
            os.path.join(self.parts, n)
            for n in names
            if n.endswith(".parquet") and not n.startswith(".")
        )

    def write_part(self, rows, part=None, stamp=None):
        """Writes ``rows`` as one part (atomically), with ``self.schema`` if set, stamped with
        the study's hash (``stamp``: a record's own key instead, for a shared store); returns
        its path (None for no rows)."""
        if not rows:
            return None
        if self.schema is None and not self.infer:
            table = pa.Table.from_pylist(rows)
        else:
            table = to_table(rows, self.schema)
        meta = {
            **(table.schema.metadata or {}),
            STAMP: (self.hash if stamp is None else stamp).encode(),
        }
        table = table.replace_schema_metadata(meta)
        path = self.part_path(part)
        atomic_write(path, lambda f: pq.write_table(table, f), binary=True)
        return path

    def read_part(self, path, columns=None, field="--out"):
        """(the part's stamp, its rows as dicts, its schema); ConfigError naming it when
        damaged."""
        try:
            if os.path.islink(path):
                raise ConfigError("a symbolic link", path=None)
            with open_regular(path, "it", named=False) as source:  # a FIFO or device: refused
                f = pq.ParquetFile(source)
                meta = f.schema_arrow.metadata or {}
                stamp = meta.get(STAMP, meta.get(LEGACY_STAMP, b"")).decode()
                return stamp, f.read(columns=columns).to_pylist(), f.schema_arrow
        except Exception as err:  # noqa: BLE001 - pyarrow's many errors: one line
            raise self._refused(
                path,
                f"is damaged ({_short(err)})",
                "remove it and run again to redo its records",
                field,
            ) from None

    def _refused(self, path, why, advice, field):
        return ConfigError(
            f"{field} {self.out_dir!r}: {os.path.relpath(path, self.out_dir)} {why}: {advice}",
            path=field,
            file=path,
        )

    def verify(self, expected=None, required=None, field="--out"):
        """Refuses, by name, a part that is damaged, of another study, lacking a column of
        ``self.schema`` or of another type, lacking a column of ``required`` ((columns, why):
        why such a part lacks them, e.g. written by an older version), or holding a record
        whose key is not in ``expected`` (a set of key tuples; None: any)."""
        redo = "remove it and run again to redo its records"
        for path in self.part_files():
            stamp, _, schema = self.read_part(path, columns=[], field=field)
            self.check_stamp(path, stamp, field)
            if self.schema is not None:
                missing = [n for n in self.schema.names if n not in schema.names]
                wrong = [
                    n
                    for n in self.schema.names
                    if n in schema.names and schema.field(n).type != self.schema.field(n).type
                ]
                if missing or wrong:
                    what = (
                        f"lacks the columns {', '.join(missing[:3])}"
                        if missing
                        else f"has other types in {', '.join(wrong[:3])}"
                    )
                    raise self._refused(path, what, redo, field)
            if required:
                columns, why = required
                if missing := [c for c in columns if c not in schema.names]:
                    what = f"lacks the columns {', '.join(missing[:3])} ({why})"
                    raise self._refused(path, what, redo, field)
            if expected is None:
                continue
            _, rows, _ = self.read_part(path, columns=list(self.keys), field=field)
            if outside := [k for k in map(self.key, rows) if k not in expected]:
                first = ", ".join(map(str, outside[0]))
                what = f"holds records outside this {self.kind}'s plan ({first})"
                raise self._refused(path, what, "remove it", field)

    def check_stamp(self, path, stamp, field="--out", advice="remove it"):
        """ConfigError naming the part ``path`` unless its ``stamp`` is this study's hash (a
        shared store: unless every record's ``stamp_column`` holds the stamp, so that a part of
        another kind or study is refused there too)."""
        if self.shared:
            if self.stamp_column is None:
                return
            try:
                held = self.read_part(path, columns=[self.stamp_column], field=field)[1]
            except ConfigError:
                held = None  # no such column: not a part of this kind
            if held and stamp and all(r.get(self.stamp_column) == stamp for r in held):
                return
            why = (
                f"is not a part of a {self.kind} (its records are not stamped with their "
                f"{self.stamp_column})"
            )
            raise self._refused(path, why, advice, field)
        if stamp != self.hash:
            held = "hash " + stamp[:16] if stamp else "no study hash"
            why = f"is not a part of this {self.kind} ({held}, this one {self.hash[:16]})"
            raise self._refused(path, why, advice, field)

    def key(self, row):
        """The key tuple of a record (its ``keys`` columns)."""
        # A column a part written before it was a key (a reproduce part's ``seed``) is None.
        return tuple(row.get(k) for k in self.keys)

    def read(self, path=None):
        """Every stored record as a dict (the first of each key), in part order; or the
        records of the one part ``path``."""
        rows = {}
        for p in [path] if path else self.part_files():
            for row in self.read_part(p)[1]:
                rows.setdefault(self.key(row), row)
        return list(rows.values())

    def done(self):
        """{key tuple} of every stored record."""
        return {
            self.key(r) for p in self.part_files() for r in self.read_part(p, list(self.keys))[1]
        }

    def merge(self, order):
        """Replaces the parts by one, sorted by ``order(row)``; returns the rows."""
        rows = sorted(self.read(), key=order)
        old, target = self.part_files(), self.part_path("part-all")
        if old != [target]:
            self.write_part(rows, "part-all")
            for path in old:  # a kill in between leaves duplicates, which read() drops
                if path != target:
                    os.unlink(path)
        return rows


def _listing(folder):
    return os.listdir(folder) if os.path.isdir(folder) else []


def schema_of(rows_or_columns):
    """A pyarrow schema for rows {column: value}: int64 sample, string controller, bool
    diverged, strings where values are text, int64 where every value is a whole number (the
    scenario seed), float64 for the rest (null where a value is None)."""
    kinds = {}
    for row in rows_or_columns:
        for k, v in row.items():
            if v is None:
                kinds.setdefault(k, None)
            elif isinstance(v, str):
                kinds[k] = pa.string()
            elif isinstance(v, bool):
                if kinds.get(k) is None:
                    kinds[k] = pa.bool_()
            elif isinstance(v, int) and kinds.get(k) in (None, pa.int64()):
                kinds[k] = pa.int64()
            else:
                kinds[k] = pa.float64()
    kinds["sample"] = pa.int64()
    kinds["controller"] = pa.string()
    kinds["diverged"] = pa.bool_()
    return pa.schema([(k, t or pa.float64()) for k, t in kinds.items()])


def to_table(rows, schema=None):
    """A pyarrow Table of ``rows`` with ``schema`` (None: ``schema_of(rows)``); a NaN in a
    column that is not float64 is stored as null."""
    schema = schema or schema_of(rows)
    not_float = {f.name for f in schema if f.type != pa.float64()}

    def clean(k, v):
        return None if k in not_float and isinstance(v, float) and math.isnan(v) else v

    rows = [{k: clean(k, v) for k, v in row.items() if k in schema.names} for row in rows]
    return pa.Table.from_pylist(rows, schema=schema)
