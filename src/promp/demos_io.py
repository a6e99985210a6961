"""Demonstrations from files: CSV tables with a header row, and ``.npy`` / ``.npz`` arrays.

One file holds one demonstration, time first: ``(n_steps, n_dofs)``.

* **CSV** (``.csv``): a header row naming the columns, then one row per time step; cells are
  numbers (no empty cells, no NaN or inf). The column names become the DoF names.
* **NPY** (``.npy``): a 2-D numeric array ``(n_steps, n_dofs)``; columns are addressed by index.
* **NPZ** (``.npz``): either a single 2-D array, or an array ``positions (n_steps, n_dofs)``
  with optional ``t (n_steps,)`` times and ``dof_names (n_dofs,)`` strings.

Sample times, in order of precedence: ``time_column`` (a column name, or an index for arrays
without names); ``dt`` (a common sampling period); otherwise a CSV column or NPZ array named
``t`` or ``time`` when present; otherwise none (``times`` is ``None``). Files are matched by
column name: later files may order their columns differently, but must hold the same ones.

Arrays are read with ``numpy.load(..., allow_pickle=False)``: a file can never run code.
"""

from __future__ import annotations

import csv
import errno
import io
import os
import sys
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validation import check_scalar
from ._validation import frozen_copy as _ro
from .demonstrations import Demonstrations

FloatArray = NDArray[np.float64]

TIME_NAMES = ("t", "time")
"""Column (or NPZ array) names read as sample times when no ``time_column`` or ``dt`` is given."""

MAX_CSV_BYTES = 1 << 30


class DemoFileError(ValueError):
    """A demonstration file that cannot be read, or files that do not fit together."""


@dataclass(frozen=True)
class _Table:
    path: str
    data: FloatArray  # (n_rows, n_columns)
    names: tuple[str, ...] | None
    times: FloatArray | None  # an NPZ's own `t`
    lines: tuple[int, ...] | None  # CSV line number of each data row, for messages

    def where(self, row: int) -> str:
        return f"line {self.lines[row]}" if self.lines is not None else f"row {row}"


def _format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".csv", ".npy", ".npz"):
        raise DemoFileError(
            f"{path}: unknown file type {ext or '(no extension)'!r}; expected .csv, .npy or .npz"
        )
    return ext


def _check_exists(path: str) -> None:
    if not os.path.exists(path):
        raise FileNotFoundError(errno.ENOENT, "demonstration file not found", path)
    if os.path.isdir(path):
        raise IsADirectoryError(errno.EISDIR, "demonstration path is a directory", path)


# --------------------------------------------------------------------------- CSV
def _looks_numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _read_csv(path: str) -> _Table:
    if os.path.getsize(path) > MAX_CSV_BYTES:
        raise DemoFileError(f"{path}: CSV file larger than {MAX_CSV_BYTES} bytes")
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            text = f.read()
    except UnicodeDecodeError:
        raise DemoFileError(f"{path}: not a UTF-8 text CSV file") from None
    if "\x00" in text:
        raise DemoFileError(f"{path}: not a text CSV file (contains NUL bytes)")
    try:
        # (line number, cells) for every non-blank row
        reader = csv.reader(io.StringIO(text), strict=True)
        rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise DemoFileError(f"{path}: unreadable CSV ({exc})") from None
    if not rows:
        raise DemoFileError(f"{path}: empty CSV file (expected a header row and data rows)")
    header_line, header = rows[0]
    names = tuple(c.strip() for c in header)
    if all(_looks_numeric(c) for c in names):
        raise DemoFileError(
            f"{path}: the first row holds numbers; CSV demonstrations need a header row naming "
            "the columns"
        )
    if any(not c for c in names):
        col = names.index("") + 1
        raise DemoFileError(
            f"{path}: header row (line {header_line}) has an empty name in column {col}"
        )
    dup = sorted({c for c in names if names.count(c) > 1})
    if dup:
        raise DemoFileError(f"{path}: header row names column(s) {dup} more than once")
    body = rows[1:]
    for line, r in body:
        if len(r) != len(names):
            raise DemoFileError(
                f"{path}: row at line {line} has {len(r)} cells, the header has {len(names)}"
            )
    cells = [r for _, r in body]
    try:
        data = np.array(cells, dtype=np.float64).reshape(len(cells), len(names))
    except ValueError:
        for line, r in body:  # only on failure: find the first bad cell for the message
            for j, c in enumerate(r):
                if not _looks_numeric(c):
                    what = "an empty cell" if not c.strip() else f"text {c.strip()!r}"
                    raise DemoFileError(
                        f"{path}: line {line}, column {names[j]!r}: {what}, expected a number"
                    ) from None
        raise  # pragma: no cover - np.array failed although every cell parses
    table = _Table(path, data, names, None, tuple(line for line, _ in body))
    _check_finite(table)
    return table


def _check_finite(tab: _Table) -> None:
    bad = ~np.isfinite(tab.data)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        col = repr(tab.names[j]) if tab.names is not None else str(j)
        raise DemoFileError(
            f"{tab.path}: {tab.where(i)}, column {col}: {tab.data[i, j]} "
            f"({int(bad.sum())} NaN or inf value(s) in the file); demonstrations must be finite"
        )


# --------------------------------------------------------------------------- NPY / NPZ
def _numeric(a: np.ndarray, path: str, what: str) -> FloatArray:
    if a.dtype.kind not in "iuf":
        raise DemoFileError(f"{path}: {what} has dtype {a.dtype}, expected real numbers")
    return np.asarray(a, dtype=np.float64)


def _header_fits(fp: Any, available: int) -> str | None:
    """Why an array header claims more bytes than ``available`` (None: it fits, or it is not a
    header numpy would read). numpy allocates the whole array before reading any data."""
    try:
        major, _ = np.lib.format.read_magic(fp)
        reader = (
            np.lib.format.read_array_header_1_0
            if major == 1
            else np.lib.format.read_array_header_2_0
        )
        shape, _, dtype = reader(fp)
    except (ValueError, OSError, EOFError):
        return None  # numpy's own reading reports it
    need = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if dtype.hasobject or need <= available:
        return None
    return f"its array header claims shape {shape} ({need} bytes), more than the file holds"


def _check_sizes(path: str, ext: str) -> None:
    """Refuse headers whose shape the file cannot hold, before numpy allocates them."""
    try:
        if ext == ".npy":
            with open(path, "rb") as f:
                why = _header_fits(f, os.path.getsize(path))
        else:
            why = None
            with zipfile.ZipFile(path) as zf:
                for info in zf.infolist():
                    # a deflated member expands at most ~1032-fold
                    room = min(info.file_size, 1032 * info.compress_size + 1024)
                    with zf.open(info) as member:
                        why = why or _header_fits(member, room)
    except (OSError, EOFError, zipfile.BadZipFile, ValueError, NotImplementedError):
        return  # unreadable: np.load says why
    if why is not None:
        raise DemoFileError(f"{path}: {why}")


def _load_npy(path: str, ext: str) -> Any:
    _check_sizes(path, ext)
    try:
        return np.load(path, allow_pickle=False)
    except ValueError as exc:
        if "allow_pickle" in str(exc):
            raise DemoFileError(
                f"{path}: holds Python objects (pickled data), which promp never loads; save a "
                "numeric array"
            ) from None
        raise DemoFileError(f"{path}: not a readable {ext} file ({exc})") from None
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise DemoFileError(f"{path}: not a readable {ext} file ({exc})") from None


def _read_array(path: str, ext: str) -> _Table:
    obj = _load_npy(path, ext)
    names: tuple[str, ...] | None = None
    times: FloatArray | None = None
    if ext == ".npz":
        with obj as npz:
            try:
                arrays = {k: npz[k] for k in npz.files}
            except ValueError as exc:
                if "allow_pickle" not in str(exc):
                    raise DemoFileError(f"{path}: not a readable .npz file ({exc})") from None
                raise DemoFileError(
                    f"{path}: holds Python objects (pickled data), which promp never loads; "
                    "save numeric arrays"
                ) from None
            except (OSError, EOFError, zipfile.BadZipFile, MemoryError) as exc:
                raise DemoFileError(f"{path}: not a readable .npz file ({exc})") from None
        if len(arrays) == 1:
            raw = next(iter(arrays.values()))
        elif "positions" in arrays:
            raw = arrays["positions"]
            tkey = next((k for k in TIME_NAMES if k in arrays), None)
            if tkey is not None:
                times = _numeric(arrays[tkey], path, f"array {tkey!r}")
                if times.ndim != 1:
                    raise DemoFileError(
                        f"{path}: array {tkey!r} must be 1-D, got shape {times.shape}"
                    )
            if "dof_names" in arrays:
                dn = arrays["dof_names"]
                if dn.dtype.kind != "U" or dn.ndim != 1:
                    raise DemoFileError(f"{path}: `dof_names` must be a 1-D array of strings")
                names = tuple(str(s) for s in dn)
        else:
            raise DemoFileError(
                f"{path}: holds arrays {sorted(arrays)}; expected one array, or 'positions' "
                "with optional 't' and 'dof_names'"
            )
        what = "array 'positions'" if len(arrays) > 1 else "the array"
    else:
        raw, what = obj, "the array"
    if not isinstance(raw, np.ndarray):  # pragma: no cover - np.load returns arrays here
        raise DemoFileError(f"{path}: expected a numeric array")
    data = _numeric(raw, path, what)
    if data.ndim != 2:
        raise DemoFileError(f"{path}: {what} must be 2-D (n_steps, n_dofs), got shape {data.shape}")
    if names is not None and len(names) != data.shape[1]:
        raise DemoFileError(
            f"{path}: `dof_names` has {len(names)} names for {data.shape[1]} columns"
        )
    if times is not None and times.shape[0] != data.shape[0]:
        raise DemoFileError(
            f"{path}: times have {times.shape[0]} entries but the data has {data.shape[0]} rows"
        )
    table = _Table(path, data, names, times, None)
    _check_finite(table)
    if times is not None and not np.all(np.isfinite(times)):
        raise DemoFileError(f"{path}: times must be finite")
    return table


def _read_table(path: str) -> _Table:
    ext = _format(path)
    _check_exists(path)
    return _read_csv(path) if ext == ".csv" else _read_array(path, ext)


# --------------------------------------------------------------------------- columns
def _column(tab: _Table, key: str | int, what: str) -> int:
    """Index of column ``key``: a header name, else an integer index."""
    if tab.names is not None and isinstance(key, str) and key in tab.names:
        return tab.names.index(key)
    idx: int | None = None
    if isinstance(key, int):
        idx = key
    else:
        try:
            idx = int(key)
        except ValueError:
            idx = None
    if idx is None:
        have = list(tab.names) if tab.names is not None else None
        hint = f"columns: {have}" if have else "the file has no column names; use an index"
        raise DemoFileError(f"{tab.path}: no {what} {key!r} ({hint})")
    n = tab.data.shape[1]
    if not -n <= idx < n:
        raise DemoFileError(f"{tab.path}: {what} index {idx} out of range for {n} columns")
    return idx % n


def _increasing(t: FloatArray, tab: _Table, what: str) -> None:
    if t.shape[0] > 1 and not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise DemoFileError(
            f"{tab.path}: {what} must be strictly increasing, but {tab.where(i)} has "
            f"{t[i]:g} after {t[i - 1]:g}"
        )


def _split(
    tab: _Table,
    time_column: str | int | None,
    dt: float | None,
    columns: Sequence[str | int] | None,
    explicit: bool,
) -> tuple[FloatArray, FloatArray | None, tuple[str, ...] | None]:
    """Positions, times (or None) and DoF names of one table.

    ``explicit``: the caller chose ``columns`` (rather than matching them to an earlier file).
    """
    n_cols = tab.data.shape[1]
    sel = None if columns is None else [_column(tab, c, "column") for c in columns]
    if sel is not None and len(set(sel)) != len(sel):
        raise DemoFileError(f"{tab.path}: columns {list(columns)} name a column twice")  # type: ignore[arg-type]
    tcol: int | None = None
    times = tab.times
    if time_column is not None:
        if times is not None:
            raise DemoFileError(
                f"{tab.path}: the file has its own times 't'; drop the time column option"
            )
        tcol = _column(tab, time_column, "time column")
        if sel is not None and tcol in sel:
            raise DemoFileError(
                f"{tab.path}: column {time_column!r} is the time column; it cannot also be a DoF"
            )
    elif times is not None:
        if dt is not None:
            raise DemoFileError(f"{tab.path}: the file has its own times 't'; drop `dt`")
    elif tab.names is not None:
        found = [
            i
            for i, c in enumerate(tab.names)
            if c.lower() in TIME_NAMES and (sel is None or i not in sel)
        ]
        if found and dt is not None:
            if not explicit:
                raise DemoFileError(
                    f"{tab.path}: has a time column {tab.names[found[0]]!r} and `dt` was given; "
                    "drop `dt` to read the times, or choose the DoF columns explicitly"
                )
        elif len(found) > 1:
            raise DemoFileError(
                f"{tab.path}: several time-like columns {[tab.names[i] for i in found]}; "
                "name one as the time column"
            )
        elif found:
            tcol = found[0]
    if sel is None:
        sel = [j for j in range(n_cols) if j != tcol]
    if not sel:
        raise DemoFileError(f"{tab.path}: no DoF columns left besides the time column")
    if tab.data.shape[0] < 2:
        raise DemoFileError(
            f"{tab.path}: needs at least 2 rows (time steps), got {tab.data.shape[0]}"
        )
    if tcol is not None:
        times = tab.data[:, tcol]
        label = repr(tab.names[tcol]) if tab.names is not None else str(tcol)
        _increasing(times, tab, f"time column {label}")
    elif times is not None:
        _increasing(times, tab, "times 't'")
    names = None if tab.names is None else tuple(tab.names[j] for j in sel)
    return tab.data[:, sel], times, names


def read_demos(
    paths: Sequence[str | os.PathLike[str]],
    *,
    time_column: str | int | None = None,
    dt: float | None = None,
    columns: Sequence[str | int] | None = None,
    progress: bool = False,
) -> Demonstrations:
    """Read one demonstration per file (CSV with a header row, ``.npy`` or ``.npz``).

    Parameters
    ----------
    paths : the files, one demonstration each.
    time_column : name (or index) of the column holding the sample times, excluded from the
        DoFs. Default: a column named ``t`` or ``time`` if there is one (and no ``dt``).
    dt : a common sampling period in seconds (times ``0, dt, 2 dt, ...``); exclusive with
        ``time_column``.
    columns : names (or indices) of the DoF columns, in the order wanted. Default: every
        column but the time column.
    progress : show a progress bar on stderr while reading (needs the optional ``tqdm``).

    Returns
    -------
    Demonstrations
        ``demos``, ``times`` (None when no file carries times and no ``dt`` was given),
        ``dof_names`` and ``paths``.

    Raises
    ------
    FileNotFoundError
        A file that does not exist.
    DemoFileError (a ValueError)
        An unknown extension, unreadable CSV or array file, a missing header, text or empty
        cells (naming the file, line and column), NaN or inf values, fewer than 2 rows,
        non-increasing times, unknown columns, or files whose columns do not match.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> for i, a in enumerate((1.0, 2.0)):
    ...     with open(os.path.join(d, f"demo{i}.csv"), "w") as f:
    ...         _ = f.write(f"t,x,y\\n0,0,0\\n0.5,{a},1\\n1.0,{2 * a},2\\n")
    >>> r = read_demos([os.path.join(d, "demo0.csv"), os.path.join(d, "demo1.csv")])
    >>> r.n_demos, r.dof_names, r.demos[1][:, 0].tolist(), r.times[0].tolist()
    (2, ('x', 'y'), [0.0, 2.0, 4.0], [0.0, 0.5, 1.0])
    """
    if isinstance(paths, (str, bytes, os.PathLike)) or not isinstance(paths, Sequence):
        raise TypeError(f"`paths` must be a sequence of file names, got {type(paths).__name__}")
    files = [os.fspath(p) for p in paths]
    if not files:
        raise ValueError("`paths` must name at least one demonstration file")
    if time_column is not None and dt is not None:
        raise ValueError("give at most one of `time_column` and `dt`")
    step = None if dt is None else check_scalar(dt, "dt", low=0.0, low_inclusive=False)
    cols = None if columns is None else list(columns)
    if cols is not None and not cols:
        raise ValueError("`columns` must name at least one column")
    demos: list[FloatArray] = []
    times: list[FloatArray | None] = []
    names: tuple[str, ...] | None = None
    first_named: str | None = None
    for path in _progress(files, progress):
        tab = _read_table(path)
        use = cols
        if use is None and names is not None and tab.names is not None:
            # match later files by the first named file's columns (any order)
            missing = [c for c in names if c not in tab.names]
            extra = [
                c
                for c in tab.names
                if c not in names and c.lower() not in TIME_NAMES and c != time_column
            ]
            if missing or extra:
                raise DemoFileError(
                    f"{path}: columns do not match {first_named}: "
                    + (f"missing {missing}" if missing else "")
                    + ("; " if missing and extra else "")
                    + (f"unexpected {extra}" if extra else "")
                )
            use = list(names)
        y, t, n = _split(tab, time_column, step, use, cols is not None)
        if demos and y.shape[1] != demos[0].shape[1]:
            raise DemoFileError(
                f"{path}: has {y.shape[1]} DoF columns, expected {demos[0].shape[1]} like "
                f"{files[0]}"
            )
        if n is not None:
            if names is None:
                names, first_named = n, path
            elif n != names:
                raise DemoFileError(
                    f"{path}: DoF columns {list(n)} do not match {first_named}: {list(names)}"
                )
        demos.append(_ro(y))
        times.append(None if t is None else _ro(t))
    out_times: tuple[FloatArray, ...] | None
    if step is not None:
        out_times = tuple(_ro(np.arange(y.shape[0]) * step) for y in demos)
    elif all(t is None for t in times):
        out_times = None
    elif all(t is not None for t in times):
        out_times = tuple(times)  # type: ignore[arg-type]
    else:
        i = next(i for i, t in enumerate(times) if t is None)
        j = next(i for i, t in enumerate(times) if t is not None)
        raise DemoFileError(
            f"{files[i]}: has no sample times but {files[j]} has; give every file a time "
            "column, or a common `dt`"
        )
    return Demonstrations(tuple(demos), out_times, names, tuple(files))


def _progress(files: list[str], show: bool) -> Iterable[str]:
    if not show:
        return files
    try:
        from tqdm import tqdm
    except ImportError:  # the optional extra promp[progress]; quietly go without a bar
        return files
    return tqdm(
        files,
        desc="reading demonstrations",
        unit="file",
        file=sys.stderr,
        leave=False,
        disable=None,
    )
