"""The files of a sweep, which make it resumable: its manifest (``sweep.json``), every
finished point as a line of ``points.jsonl``, and the table of all points."""

import json
from pathlib import Path

from multileg_ros.core.tables import write_csv

__all__ = ['finished_points', 'resumable', 'write_table']


def check_manifest(out_dir, spec):
    """Write ``sweep.json`` for a new sweep; refuse a directory that holds another sweep."""
    manifest = out_dir / 'sweep.json'
    wanted = spec.as_dict()
    if manifest.exists():
        if json.loads(manifest.read_text()) != json.loads(json.dumps(wanted)):
            raise ValueError(f'{out_dir} holds a different sweep (sweep.json differs); '
                             'choose another --out')
    else:
        manifest.write_text(json.dumps(wanted, indent=2) + '\n')


def finished_points(out_dir):
    """Rows already computed in ``out_dir/points.jsonl`` (a torn last line is ignored)."""
    path = Path(out_dir) / 'points.jsonl'
    rows = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row['index']] = row
    return rows


def resumable(spec, out_dir, run_pending, progress, table, columns):
    """Run a sweep into ``out_dir``, keeping the points ``points.jsonl`` holds.

    ``run_pending(done, collect)`` computes the points not in ``done`` and hands their rows
    to ``collect``, which appends them at once; the table then holds every point, sorted by
    index.  Returns the rows so sorted.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    check_manifest(out_dir, spec)
    done = finished_points(out_dir)
    total = len(spec.points())
    with open(out_dir / 'points.jsonl', 'a') as sink:
        def collect(rows):
            for row in rows:
                sink.write(json.dumps(row) + '\n')
                done[row['index']] = row
            sink.flush()
            if progress:
                progress(len(done), total)

        if progress:
            progress(len(done), total)
        run_pending(done, collect)
    rows = [done[i] for i in sorted(done)]
    write_table(out_dir / table, rows, [name for name, _ in spec.axes], columns)
    return rows


def write_table(path, rows, axis_names, metric_columns):
    """A tidy CSV: one row per point, the axes then the metrics."""
    write_csv(path, ['index'] + list(axis_names) + list(metric_columns), rows)
