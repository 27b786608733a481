"""CSV tables: a header, then one line per row."""

import csv

__all__ = ['write_csv']


def write_csv(path, columns, rows):
    """A CSV file: the header ``columns``, then one line per row.

    Parameters
    ----------
    rows : iterable of dict or of sequence
        A dict gives the value of each column (a missing one or ``None``: empty); a sequence
        gives the columns in order.
    """
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        for row in rows:
            if isinstance(row, dict):
                row = [row.get(column) for column in columns]
            writer.writerow(['' if value is None else value for value in row])
