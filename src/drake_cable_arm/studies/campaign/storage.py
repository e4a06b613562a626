"""A campaign's folder: what ran, as it finishes, and nothing mixed.

    DIR/campaign.json           the campaign's hash and canonical text (written first)
    DIR/runs.parquet/part-*.parquet   one part per finished batch of rows
    DIR/samples/<sample>.yaml   each sample's scenario, a plain scenario file

Each part is written to a temporary name (a leading ``.``, which Parquet readers skip) and
renamed into place, so a kill leaves whole parts only; ``pyarrow.parquet.read_table(DIR /
"runs.parquet")`` reads the dataset. A re-run of the same campaign into DIR runs only the
(sample, controller) rows no part holds; a different campaign into a non-empty DIR is refused.
When every row is there the parts are merged into one, sorted by sample and controller.
"""

import json
import math
import os
import uuid

import pyarrow as pa
import pyarrow.parquet as pq

from ...errors import ConfigError
from ...files import atomic_write

RUNS = "runs.parquet"
MANIFEST = "campaign.json"


def _ignored(name):
    return name.startswith(".")


class RunStore:
    """The rows of one campaign in ``out_dir`` (see the module docstring)."""

    def __init__(self, out_dir, campaign_hash, canonical="", name=""):
        self.out_dir = out_dir
        self.hash = campaign_hash
        self.canonical = canonical
        self.name = name
        self.parts = os.path.join(out_dir, RUNS)
        self.schema = None

    def open(self, field="--out"):
        """Claims ``out_dir`` for this campaign: ValueError if it holds another campaign or
        other files. Returns True when it already held this one (a resume)."""
        manifest = os.path.join(self.out_dir, MANIFEST)
        if os.path.isfile(manifest):
            try:
                with open(manifest) as f:
                    held = json.load(f).get("hash")
            except (OSError, ValueError):
                held = None
            if held != self.hash:
                raise ConfigError(
                    f"{field} {self.out_dir!r} holds a different campaign "
                    f"(hash {held}, this one {self.hash}): choose another "
                    "folder or empty it"
                )
            os.makedirs(self.parts, exist_ok=True)
            return True
        others = (
            [n for n in os.listdir(self.out_dir) if not _ignored(n)]
            if os.path.isdir(self.out_dir)
            else []
        )
        if others:
            raise ConfigError(
                f"{field} {self.out_dir!r} is not empty and holds no campaign "
                f"({', '.join(sorted(others)[:3])}...): choose an empty folder"
            )
        os.makedirs(self.parts, exist_ok=True)
        atomic_write(
            manifest,
            lambda f: json.dump(
                {"hash": self.hash, "name": self.name, "campaign": self.canonical}, f, indent=1
            ),
        )
        return False

    def part_files(self):
        if not os.path.isdir(self.parts):
            return []
        return sorted(
            os.path.join(self.parts, n)
            for n in os.listdir(self.parts)
            if n.endswith(".parquet") and not _ignored(n)
        )

    def read(self):
        """Every stored row as a list of dicts, one per (sample, controller), sorted."""
        rows, seen = [], set()
        for path in self.part_files():
            for row in pq.ParquetFile(path).read().to_pylist():
                key = (row["sample"], row["controller"])
                if key not in seen:
                    seen.add(key)
                    rows.append(row)
        return rows

    def done(self):
        """{(sample, controller)} already stored."""
        keys = set()
        for path in self.part_files():
            t = pq.ParquetFile(path).read(columns=["sample", "controller"])
            keys.update(zip(t.column("sample").to_pylist(), t.column("controller").to_pylist()))
        return keys

    def write_part(self, rows):
        """Writes ``rows`` as one new part file (atomically); returns its path."""
        if not rows:
            return None
        path = os.path.join(self.parts, f"part-{uuid.uuid4().hex[:12]}.parquet")
        table = to_table(rows, self.schema)
        atomic_write(path, lambda f: pq.write_table(table, f), binary=True)
        return path

    def merge(self, order):
        """Replaces the parts by one, sorted by ``order(row)``; returns the rows."""
        rows = sorted(self.read(), key=order)
        old = self.part_files()
        target = os.path.join(self.parts, "part-all.parquet")
        if old == [target]:
            return rows
        table = to_table(rows, self.schema)
        atomic_write(target, lambda f: pq.write_table(table, f), binary=True)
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
