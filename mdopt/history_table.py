"""A run's ``history.csv`` read back as typed columns, for the report and the Pareto outputs.

pyarrow's CSV reader parses the cells in C: a race-car history of 9600 rows and 122
columns reads in about 0.08 s, against 0.5 s for Python's ``csv`` module with a ``float``
per cell, and a report reads 18 of them. Only the writer's own spellings are read as
special: an empty cell is missing, ``true``/``false`` are flags, and any other text (a
choice named ``NA``, say) stays text.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True)
class HistoryTable:
    """Every column of one history, by name, as numpy arrays of the type pyarrow found."""

    path: Path
    _columns: Mapping[str, np.ndarray]
    rows: int

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._columns)

    def __len__(self) -> int:
        return self.rows

    def __contains__(self, name: object) -> bool:
        return name in self._columns

    def numbers(self, name: str) -> np.ndarray:
        """The column as floats, NaN where a cell is empty (flags as 0 and 1)."""
        values = self._column(name)
        if values.dtype == object:
            if all(v is None for v in values):
                return np.full(values.size, np.nan)
            found = next(v for v in values if v is not None and not _is_number(v))
            raise ConfigError(f"{self.path}: column {name!r} holds {found!r}, not a number")
        return values.astype(float, copy=False)

    def flags(self, name: str) -> np.ndarray:
        """The column as booleans: true where a cell reads ``true``."""
        values = self._column(name)
        if values.dtype == bool:
            return values
        return np.array([v is True or v == "true" for v in values], dtype=bool)

    def options(self, name: str, choices: Sequence[Any]) -> np.ndarray:
        """Each row's option as its index in ``choices``, -1 where the cell is empty (an option's
        sub-choice while another option is chosen). Text matches without regard to case, numbers and
        flags by value; ConfigError names a cell that is none of the options."""
        values = self._column(name)
        found = np.full(values.size, -1, dtype=int)
        for index, choice in enumerate(choices):
            found[_matches(values, choice)] = index
        empty = np.array([v is None for v in values], dtype=bool) if values.dtype == object else (
            np.isnan(values) if values.dtype.kind == "f" else np.zeros(values.size, dtype=bool))
        if (unknown := (found < 0) & ~empty).any():
            bad = values[np.flatnonzero(unknown)[0]]
            listed = ", ".join(map(str, choices))
            raise ConfigError(f"{self.path}: column {name!r} holds {bad!r}, not one of its options: {listed}")
        return found

    def _column(self, name: str) -> np.ndarray:
        try:
            return self._columns[name]
        except KeyError:
            raise ConfigError(f"{self.path} has no column {name!r}; is it this run's history?") from None


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _matches(values: np.ndarray, choice: Any) -> np.ndarray:
    wanted = str(choice).lower()
    if values.dtype == bool:
        return values if wanted == "true" else ~values if wanted == "false" else np.zeros(values.size, dtype=bool)
    if values.dtype == object:
        return np.array([v is not None and str(v).lower() == wanted for v in values], dtype=bool)
    if _is_number(choice):
        return values == choice
    try:
        return values == float(wanted)
    except ValueError:
        return np.zeros(values.size, dtype=bool)


def read_table(path: Path) -> HistoryTable:
    """The history at ``path``; ConfigError (one line, naming the file) if it is empty or not a CSV table.

    A row with too few or too many cells (the last one of a run killed while writing it) is
    left out.
    """
    import pyarrow
    import pyarrow.csv as arrow_csv

    convert = arrow_csv.ConvertOptions(null_values=[""], true_values=["true"], false_values=["false"],
                                       strings_can_be_null=True, timestamp_parsers=[])
    parse = arrow_csv.ParseOptions(invalid_row_handler=lambda row: "skip")
    try:
        table = arrow_csv.read_csv(path, parse_options=parse, convert_options=convert,
                                   read_options=arrow_csv.ReadOptions(use_threads=False))
    except (pyarrow.ArrowInvalid, OSError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ConfigError(f"{path} cannot be read as a history: {reason}") from None
    columns = {name: _numpy(table.column(name)) for name in table.column_names}
    if len(columns) != len(table.column_names):
        raise ConfigError(f"{path} repeats a column name in its header")
    return HistoryTable(path, columns, table.num_rows)


def _numpy(column: Any) -> np.ndarray:
    import pyarrow

    kind = column.type
    if pyarrow.types.is_null(kind):
        return np.full(len(column), None, dtype=object)
    if pyarrow.types.is_integer(kind) or pyarrow.types.is_floating(kind):
        return column.to_numpy(zero_copy_only=False)  # integers with a gap come as floats, NaN in the gap
    if pyarrow.types.is_boolean(kind):
        if column.null_count:
            return np.array(column.to_pylist(), dtype=object)
        return column.to_numpy(zero_copy_only=False).astype(bool)
    if not pyarrow.types.is_string(kind) and not pyarrow.types.is_large_string(kind):
        column = column.cast(pyarrow.string())  # a date-like option, say: its text as written
    return np.array(column.to_pylist(), dtype=object)
