"""A campaign's folder: what ran, as it finishes, and nothing mixed.

    DIR/campaign.json           the campaign's hash and canonical text (written first)
    DIR/runs.parquet/part-*.parquet   one part per finished batch of rows
    DIR/samples/<sample>.yaml   each sample's scenario, a plain scenario file

Each part is written to a temporary name (a leading ``.``, which Parquet readers skip) and
renamed into place, so a kill leaves whole parts only; ``pyarrow.parquet.read_table(DIR /
"runs.parquet")`` reads the dataset. A re-run of the same campaign into DIR runs only the
(sample, controller) rows no part holds; a different campaign into a non-empty DIR is refused,
and so is the same campaign whose input files (a gains file, a plug-in, the scenario, the URDF)
were edited since: the refusal names the files. Each part carries the campaign's hash in its
schema's metadata; a resume reads every part's schema first and refuses, by name, a part of
another campaign, a damaged one, or one that lacks a column or holds a row outside the plan.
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
from ..identity import changed_inputs

RUNS = "runs.parquet"
MANIFEST = "campaign.json"


def _ignored(name):
    return name.startswith(".")


class RunStore:
    """The rows of one campaign in ``out_dir`` (see the module docstring)."""

    def __init__(self, out_dir, campaign_hash, canonical="", name="", inputs=None):
        self.out_dir = out_dir
        self.hash = campaign_hash
        self.canonical = canonical
        self.name = name
        self.inputs = dict(inputs or {})
        self.parts = os.path.join(out_dir, RUNS)
        self.schema = None

    def open(self, field="--out"):
        """Claims ``out_dir`` for this campaign: ConfigError if it holds another campaign
        (or this one with edited input files, named) or other files. Returns True when it
        already held this one (a resume)."""
        manifest = os.path.join(self.out_dir, MANIFEST)
        if os.path.lexists(manifest):
            held = self._held(manifest, field)
            if held.get("hash") != self.hash:
                changed = changed_inputs(held.get("inputs") or {}, self.inputs)
                if changed and held.get("name") == self.name:
                    files = ", ".join(repr(p) for p in changed[:3])
                    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
                    raise ConfigError(
                        f"{field} {self.out_dir!r} holds campaign {self.name} run with other "
                        f"content of {files}{more} (edited since): its rows would mix two "
                        "inputs, so it is not resumed; restore the file or choose another "
                        "folder",
                        field,
                    )
                raise ConfigError(
                    f"{field} {self.out_dir!r} holds a different campaign "
                    f"(hash {str(held.get('hash'))[:16]}, this one {self.hash}): choose "
                    "another folder or empty it",
                    field,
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
                {
                    "hash": self.hash,
                    "name": self.name,
                    "inputs": self.inputs,
                    "campaign": self.canonical,
                },
                f,
                indent=1,
            ),
        )
        return False

    def _held(self, manifest, field):
        """The manifest's mapping; ConfigError naming the file when it is damaged."""
        try:
            if os.path.islink(manifest) or os.path.getsize(manifest) > 10_000_000:
                raise ConfigError("a link or too large")
            with open(manifest) as f:
                held = json.load(f)
            if not isinstance(held, dict) or not isinstance(held.get("hash"), str):
                raise ConfigError("no campaign hash in it")
        except (OSError, ValueError) as err:
            raise ConfigError(
                f"{field} {self.out_dir!r}: {MANIFEST} is damaged "
                f"({' '.join(str(err).split())[:80]}): the folder's campaign is unknown; "
                "empty the folder or choose another",
                field,
            ) from None
        return held

    def verify(self, expected, field="--out"):
        """Refuses, by name, a part file that is damaged, of another campaign, lacking a
        column of ``self.schema``, or holding a (sample, controller) not in ``expected``."""
        for path in self.part_files():
            name = os.path.relpath(path, self.out_dir)
            try:
                schema = pq.read_schema(path)
                keys = None
                held = (schema.metadata or {}).get(b"campaign", b"").decode()
                if held == self.hash:
                    t = pq.ParquetFile(path).read(columns=["sample", "controller"])
                    keys = zip(t.column("sample").to_pylist(), t.column("controller").to_pylist())
            except Exception as err:  # noqa: BLE001 - pyarrow's many errors: one line
                raise ConfigError(
                    f"{field} {self.out_dir!r}: {name} is damaged "
                    f"({' '.join(str(err).split())[:100]}): remove it and run again to redo "
                    "its rows",
                    field,
                ) from None
            if held != self.hash:
                raise ConfigError(
                    f"{field} {self.out_dir!r}: {name} is not a part of this campaign "
                    f"({'hash ' + held[:16] if held else 'no campaign hash'}, this one "
                    f"{self.hash}): remove it",
                    field,
                )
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
                    raise ConfigError(
                        f"{field} {self.out_dir!r}: {name} {what}: remove it and run again "
                        "to redo its rows",
                        field,
                    )
            outside = [k for k in keys if k not in expected]
            if outside:
                raise ConfigError(
                    f"{field} {self.out_dir!r}: {name} holds rows outside this campaign's "
                    f"plan (sample {outside[0][0]}, {outside[0][1]}): remove it",
                    field,
                )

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
