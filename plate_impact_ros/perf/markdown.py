"""Markdown tables of the benchmarks: a cell's format and a table of rows."""

import math


def fmt(value, spec):
    """Return ``format(value, spec)``, or '-' for None and non-finite floats."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '-'
    return format(value, spec)


def yes_no(flag):
    """Return 'yes' or 'no' for a flag, '-' for None (nothing to compare with)."""
    return '-' if flag is None else ('yes' if flag else 'no')


def table(header, rows):
    """Return the Markdown table of ``header`` and ``rows`` (cells as ``str``)."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '|'.join('---' for _ in header) + '|']
    lines += ['| ' + ' | '.join(str(cell) for cell in row) + ' |' for row in rows]
    return '\n'.join(lines)
