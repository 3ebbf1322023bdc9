"""Campaign results written as they arrive: one part file per flush under ``DIR/parts/``
(Parquet, or CSV), each written whole and renamed into place, so a killed campaign leaves
only complete parts; :func:`finalize` joins them into ``DIR/results.<format>``, one row
per sample in sample order.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from symosc.campaign.spec import AXES, CampaignSpec

FORMATS = ("parquet", "csv")
_TYPES = {"robot": pa.string(), "controller": pa.string(), "scenario": pa.string(), "config": pa.string(),
          "mass_links": pa.string(),
          "mass_seed": pa.int64(), "delay_steps": pa.int64()}


def schema(spec: CampaignSpec) -> pa.Schema:
    """Columns of a campaign's result table."""
    fields = [("index", pa.int64()), ("key", pa.string()), ("seed", pa.int64()),
              *[(name, _TYPES.get(name, pa.float64())) for name in AXES],
              ("symosc_version", pa.string()), ("campaign_sha256", pa.string()), ("spec_sha256", pa.string()),
              ("library_sha256", pa.string()), ("status", pa.string()), ("verdict", pa.string()),
              ("error", pa.string()), ("w_used", pa.float64()), ("w_max_exact", pa.float64()),
              ("w_max_predicted", pa.float64()), ("control_dt", pa.float64()),
              *[(m, pa.float64()) for m in spec.metrics]]
    return pa.schema(fields)


class ResultWriter:
    """Buffers rows and writes a part file every ``every`` rows or ``seconds`` s."""

    def __init__(self, out: Path, spec: CampaignSpec, fmt: str = "parquet", every: int = 10, seconds: float = 2.0):
        self.parts = Path(out) / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.schema, self.fmt, self.every, self.seconds = schema(spec), fmt, every, seconds
        self.rows: list[dict] = []
        self.count = len(list(self.parts.glob("part-*")))
        self.last = time.monotonic()

    def add(self, row: dict) -> None:
        self.rows.append(row)
        if len(self.rows) >= self.every or time.monotonic() - self.last >= self.seconds:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one part (atomically)."""
        self.last = time.monotonic()
        if not self.rows:
            return
        table = pa.Table.from_pylist(self.rows, schema=self.schema)
        self.count += 1
        path = self.parts / f"part-{self.count:05d}.{self.fmt}"
        temporary = path.with_name("." + path.name)
        _write(table, temporary, self.fmt)
        os.replace(temporary, path)
        self.rows = []


def _write(table: pa.Table, path: Path, fmt: str) -> None:
    if fmt == "parquet":
        pq.write_table(table, path)
    else:
        pacsv.write_csv(table, path)


def _read(path: Path, table_schema: pa.Schema) -> pa.Table:
    if path.suffix == ".parquet":
        return pq.read_table(path, schema=table_schema)
    options = pacsv.ConvertOptions(column_types=table_schema, strings_can_be_null=True)
    return pacsv.read_csv(path, convert_options=options).select(table_schema.names)


def read_parts(out: Path, spec: CampaignSpec) -> pa.Table:
    """All rows written so far (empty table if none), later parts overriding earlier ones."""
    table_schema = schema(spec)
    tables = [_read(p, table_schema) for p in sorted((Path(out) / "parts").glob("part-*"))]
    if not tables:
        return table_schema.empty_table()
    return _latest(pa.concat_tables(tables))


def _latest(table: pa.Table) -> pa.Table:
    """One row per key (the last written), sorted by sample index."""
    keep = {key: i for i, key in enumerate(table.column("key").to_pylist())}
    return table.take(sorted(keep.values())).sort_by("index")


def finalize(out: Path, spec: CampaignSpec, fmt: str = "parquet") -> Path:
    """Join the parts into ``DIR/results.<fmt>`` (one row per sample, sample order)."""
    path = Path(out) / f"results.{fmt}"
    temporary = path.with_name("." + path.name)
    _write(read_parts(out, spec), temporary, fmt)
    os.replace(temporary, path)
    return path


def read_results(path: str | Path, spec: CampaignSpec) -> pa.Table:
    """A finished campaign's table, Parquet or CSV."""
    return _read(Path(path), schema(spec))
