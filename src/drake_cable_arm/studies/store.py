"""The one resume store of every study (reproduce, campaign, margin, tune): a folder claimed by
a manifest, and records written as Parquet parts, each atomically and stamped with the study's
hash, read back verified. Nothing is pickled or unpickled: a planted file is data or refused.

    DIR/<kind>.json            {"kind", "hash", "name", "inputs", "study"}: written first
    DIR/<table>/part-*.parquet the records: a part per batch of finished runs (campaign,
                               margin), per generation (tune), per saved run (reproduce)

Each part is written to a temporary name (a leading ``.``, which Parquet readers skip) and
renamed into place, so a kill leaves whole parts only; ``pyarrow.parquet.read_table(DIR /
table)`` reads the dataset. A re-run of the same study into DIR finds what its parts hold and
does only the rest.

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


def _ignored(name):
    return name.startswith(".")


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
        table: the Parquet dataset folder of the records.
        keys: the columns that identify a record.
        shared: the folder may hold records of several studies of this kind (reproduce):
            each record is matched by its own key columns, and the manifest names the study
            last run into the folder (its hash, inputs and canonical text), never refusing
            another.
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
        self.out_dir = out_dir
        self.kind = kind
        self.hash = digest
        self.name = name
        self.inputs = dict(inputs)
        self.stamp_column = stamp_column
        self.canonical = canonical
        self.table = table
        self.keys = tuple(keys)
        self.shared = shared
        self.infer = infer
        self.parts = os.path.join(out_dir, table)
        self.manifest = os.path.join(out_dir, f"{kind}.json")
        self.schema = None  # set by the study: every part is written with it

    # -- the folder -------------------------------------------------------------------------

    def check(self, field="--out"):
        """What ``open`` refuses, without writing anything: returns True when the folder
        holds this study already (a resume), False when ``open`` would claim it."""
        for other in KINDS:
            path = os.path.join(self.out_dir, f"{other}.json")
            if other != self.kind and os.path.lexists(path):
                raise ConfigError(
                    f"{field} {self.out_dir!r} holds a {other} ({other}.json), not a "
                    f"{self.kind}: choose another folder",
                    path=field,
                )
        if os.path.lexists(self.manifest):
            held = self._held(field)
            stored = held.get("inputs") if isinstance(held.get("inputs"), dict) else {}
            # Edited since: a file both read, of other content (a file only one reads makes
            # another study, refused below by its hash unless the folder is shared).
            changed = [
                p for p in changed_inputs(stored, self.inputs) if p in stored and p in self.inputs
            ]
            if changed and (self.shared or held.get("name") == self.name):
                self._refuse_edited(changed, field)
            if not self.shared and held.get("hash") != self.hash:
                raise ConfigError(
                    f"{field} {self.out_dir!r} holds a different {self.kind} "
                    f"(hash {str(held.get('hash'))[:16]}, this one {self.hash[:16]}): choose "
                    "another folder or empty it",
                    path=field,
                )
            return True
        others = (
            [n for n in os.listdir(self.out_dir) if not _ignored(n)]
            if os.path.isdir(self.out_dir)
            else []
        )
        if others and not self.shared:
            raise ConfigError(
                f"{field} {self.out_dir!r} is not empty and holds no {self.kind} "
                f"({', '.join(sorted(others)[:3])}...): choose an empty folder",
                path=field,
            )
        return False

    def _refuse_edited(self, changed, field):
        files = ", ".join(repr(p) for p in changed[:3])
        more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
        named = self.name == self.kind or self.name.startswith(self.kind + " ")  # a tune's
        label = self.name if named else f"{self.kind} {self.name}"
        raise ConfigError(
            f"{field} {self.out_dir!r} holds {label} run with other content "
            f"of {files}{more} (edited since): its records would mix two inputs, so it is not "
            "resumed; restore the file or choose another folder",
            path=field,
        )

    def open(self, field="--out"):
        """Claims ``out_dir`` for this study (see the module docstring for what is refused).
        Returns True when it already held this study (a resume)."""
        resumed = self.check(field)
        os.makedirs(self.parts, exist_ok=True)
        if resumed and not self.shared:
            return True
        # A shared folder's manifest names the study last run into it (its records keep their
        # own keys): rewritten by every study that opens it.
        record = {
            "kind": self.kind,
            "hash": self.hash or None,
            "name": self.name,
            "inputs": self.inputs,
            "study": self.canonical,
        }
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
            raise ConfigError(
                f"{field} {self.out_dir!r}: {name} is damaged ({_short(err, 80)}): the "
                f"folder's {self.kind} is unknown; empty the folder or choose another",
                path=field,
                file=self.manifest,
            ) from None
        if not self.shared and not isinstance(held.get("hash"), str):
            raise ConfigError(
                f"{field} {self.out_dir!r}: {name} holds no {self.kind} hash: the folder's "
                f"{self.kind} is unknown; empty the folder or choose another",
                path=field,
                file=self.manifest,
            )
        return held

    # -- the records ------------------------------------------------------------------------

    def part_path(self, part=None):
        """The path of part ``part`` (a name without extension; None: a new unique one)."""
        return os.path.join(self.parts, f"{part or 'part-' + uuid.uuid4().hex[:12]}.parquet")

    def part_files(self):
        if not os.path.isdir(self.parts):
            return []
        return sorted(
            os.path.join(self.parts, n)
            for n in os.listdir(self.parts)
            if n.endswith(".parquet") and not _ignored(n)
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
        meta = dict(table.schema.metadata or {})
        meta[STAMP] = (stamp if stamp is not None else self.hash).encode()
        table = table.replace_schema_metadata(meta)
        path = self.part_path(part)
        atomic_write(path, lambda f: pq.write_table(table, f), binary=True)
        return path

    def read_part(self, path, columns=None, field="--out"):
        """(the part's stamp, its rows as dicts); ConfigError naming it when damaged."""
        name = os.path.relpath(path, self.out_dir)
        try:
            if os.path.islink(path):
                raise ConfigError("a symbolic link", path=None)
            with open_regular(path, "it", named=False) as source:  # a FIFO or device: refused
                f = pq.ParquetFile(source)
                meta = f.schema_arrow.metadata or {}
                stamp = meta.get(STAMP, meta.get(LEGACY_STAMP, b"")).decode()
                return stamp, f.read(columns=columns).to_pylist(), f.schema_arrow
        except Exception as err:  # noqa: BLE001 - pyarrow's many errors: one line
            raise ConfigError(
                f"{field} {self.out_dir!r}: {name} is damaged ({_short(err)}): remove it and "
                "run again to redo its records",
                path=field,
                file=path,
            ) from None

    def verify(self, expected=None, field="--out"):
        """Refuses, by name, a part that is damaged, of another study, lacking a column of
        ``self.schema`` or of another type, or holding a record whose key is not in
        ``expected`` (a set of key tuples; None: any)."""
        for path in self.part_files():
            name = os.path.relpath(path, self.out_dir)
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
                    self._redo(name, what, field)
            if expected is None:
                continue
            _, rows, _ = self.read_part(path, columns=list(self.keys), field=field)
            outside = [k for k in (self.key(r) for r in rows) if k not in expected]
            if outside:
                raise ConfigError(
                    f"{field} {self.out_dir!r}: {name} holds records outside this "
                    f"{self.kind}'s plan ({', '.join(map(str, outside[0]))}): remove it",
                    path=field,
                    file=path,
                )

    def require(self, columns, why, field="--out"):
        """Refuses, by name, a part lacking any of ``columns`` (``why``: what such a part is,
        e.g. written by an older version), when the study does not fix a whole schema."""
        for path in self.part_files():
            _, _, schema = self.read_part(path, columns=[], field=field)
            missing = [c for c in columns if c not in schema.names]
            if missing:
                what = f"lacks the columns {', '.join(missing[:3])} ({why})"
                self._redo(os.path.relpath(path, self.out_dir), what, field)

    def _redo(self, name, what, field):
        raise ConfigError(
            f"{field} {self.out_dir!r}: {name} {what}: remove it and run again to redo its records",
            path=field,
            file=os.path.join(self.out_dir, name),
        )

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
            raise ConfigError(
                f"{field} {self.out_dir!r}: {os.path.relpath(path, self.out_dir)} is not a part "
                f"of a {self.kind} (its records are not stamped with their "
                f"{self.stamp_column}): {advice}",
                path=field,
                file=path,
            )
        if stamp == self.hash:
            return
        raise ConfigError(
            f"{field} {self.out_dir!r}: {os.path.relpath(path, self.out_dir)} is not a part of "
            f"this {self.kind} ({'hash ' + stamp[:16] if stamp else 'no study hash'}, this one "
            f"{self.hash[:16]}): {advice}",
            path=field,
            file=path,
        )

    def key(self, row):
        """The key tuple of a record (its ``keys`` columns)."""
        # A column a part written before it was a key (a reproduce part's ``seed``) is None.
        return tuple(row.get(k) for k in self.keys)

    def read(self, path=None):
        """Every stored record as a dict (the first of each key), in part order; or the
        records of the one part ``path``."""
        rows, seen = [], set()
        for p in [path] if path else self.part_files():
            for row in self.read_part(p)[1]:
                key = self.key(row)
                if key not in seen:
                    seen.add(key)
                    rows.append(row)
        return rows

    def done(self):
        """{key tuple} of every stored record."""
        keys = set()
        for path in self.part_files():
            keys.update(self.key(r) for r in self.read_part(path, columns=list(self.keys))[1])
        return keys

    def merge(self, order):
        """Replaces the parts by one, sorted by ``order(row)``; returns the rows."""
        rows = sorted(self.read(), key=order)
        old = self.part_files()
        target = self.part_path("part-all")
        if old == [target]:
            return rows
        self.write_part(rows, "part-all")
        for path in old:  # a kill in between leaves duplicates, which read() drops
            if path != target:
                os.unlink(path)
        return rows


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
                kinds.setdefault(k, pa.bool_())
                if kinds[k] is None:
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
    clean = [
        {
            k: (
                None
                if isinstance(v, float) and math.isnan(v) and schema.field(k).type != pa.float64()
                else v
            )
            for k, v in row.items()
            if k in schema.names
        }
        for row in rows
    ]
    return pa.Table.from_pylist(clean, schema=schema)
