"""Tests for promp.io.demos: demonstrations from CSV, NPY and NPZ files."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from promp.io.demos import DemoFileError, Demonstrations, read_demos


def write_csv(path: Path, header: list[str], data: np.ndarray) -> Path:
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def make_demo(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.sort(rng.uniform(0.0, 2.0, n))
    return t, rng.standard_normal((n, 2))


# --------------------------------------------------------------------------- CSV
def test_csv_time_column_detected(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    files, raw = [], []
    for i, n in enumerate((5, 8)):
        t, y = make_demo(rng, n)
        raw.append((t, y))
        files.append(write_csv(tmp_path / f"d{i}.csv", ["t", "x", "y"], np.c_[t, y]))
    r = read_demos(files)
    assert isinstance(r, Demonstrations)
    assert r.n_demos == 2 and r.n_dofs == 2 and r.dof_names == ("x", "y")
    assert r.paths == tuple(os.fspath(f) for f in files)
    assert r.times is not None
    for (t, y), got_y, got_t in zip(raw, r.demos, r.times, strict=True):
        assert_array_equal(got_y, y)  # repr round trip is exact
        assert_array_equal(got_t, t)
        assert got_y.dtype == np.float64 and not got_y.flags.writeable
        assert not got_t.flags.writeable


def test_csv_named_time_column_and_subset(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    t, y = make_demo(rng, 6)
    z = rng.standard_normal(6)
    f = write_csv(tmp_path / "d.csv", ["a", "stamp", "b", "c"], np.c_[y[:, 0], t, y[:, 1], z])
    r = read_demos([f], time_column="stamp", columns=["c", "a"])
    assert r.dof_names == ("c", "a")
    assert_array_equal(r.demos[0], np.c_[z, y[:, 0]])
    assert r.times is not None
    assert_array_equal(r.times[0], t)
    # by index, with the time column chosen by index too
    r2 = read_demos([f], time_column="1", columns=["3", 0])
    assert_array_equal(r2.demos[0], r.demos[0])
    assert r2.dof_names == ("c", "a")


def test_csv_dt_and_no_times(tmp_path: Path) -> None:
    y = np.arange(12.0).reshape(4, 3)
    f = write_csv(tmp_path / "d.csv", ["p", "q", "r"], y)
    r = read_demos([f], dt=0.25)
    assert r.times is not None
    assert_allclose(r.times[0], [0.0, 0.25, 0.5, 0.75], rtol=0, atol=1e-15)
    assert_array_equal(r.demos[0], y)
    assert read_demos([f]).times is None


def test_csv_columns_matched_by_name_across_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    t, y = make_demo(rng, 5)
    f1 = write_csv(tmp_path / "a.csv", ["time", "x", "y"], np.c_[t, y])
    f2 = write_csv(tmp_path / "b.csv", ["y", "x", "time"], np.c_[y[:, 1], y[:, 0], t])
    r = read_demos([f1, f2])
    assert r.dof_names == ("x", "y")
    assert_array_equal(r.demos[1], y)
    assert r.times is not None
    assert_array_equal(r.times[1], t)


def test_csv_quirks_bom_blank_lines_whitespace(tmp_path: Path) -> None:
    f = tmp_path / "d.csv"
    f.write_bytes("\ufefft, x\r\n0, 1.5\r\n\r\n1 ,2.5\r\n\r\n".encode())
    r = read_demos([f])
    assert r.dof_names == ("x",)
    assert_array_equal(r.demos[0], [[1.5], [2.5]])


def test_caller_paths_and_pathlike(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "d.csv", ["x"], np.array([[1.0], [2.0]]))
    paths = [f]
    r = read_demos(paths, dt=1.0)
    assert paths == [f] and r.paths == (str(f),)


def test_progress_bar_gives_same_result(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "d.csv", ["t", "x"], np.array([[0.0, 1.0], [1.0, 2.0]]))
    a, b = read_demos([f, f], progress=True), read_demos([f, f])
    assert_array_equal(a.demos[1], b.demos[1])


# --------------------------------------------------------------------------- NPY / NPZ
def test_npy_with_dt_and_time_index(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    t, y = make_demo(rng, 7)
    np.save(tmp_path / "a.npy", y)
    np.save(tmp_path / "b.npy", np.c_[t, y].astype(np.float32))
    r = read_demos([tmp_path / "a.npy"], dt=0.1)
    assert r.dof_names is None
    assert_array_equal(r.demos[0], y)
    assert r.times is not None
    assert_allclose(r.times[0], 0.1 * np.arange(7), rtol=1e-15, atol=0)
    r2 = read_demos([tmp_path / "b.npy"], time_column=0, columns=[2])
    assert_allclose(r2.demos[0][:, 0], y[:, 1], rtol=1e-6)
    assert r2.times is not None
    assert_allclose(r2.times[0], t, rtol=1e-6)
    np.save(tmp_path / "i.npy", np.arange(6).reshape(3, 2))  # integers are fine
    assert read_demos([tmp_path / "i.npy"]).demos[0].dtype == np.float64


def test_npz_single_array_and_named(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    t, y = make_demo(rng, 6)
    np.savez(tmp_path / "one.npz", demo=y)
    np.savez(tmp_path / "named.npz", positions=y, t=t, dof_names=np.array(["u", "v"]))
    r = read_demos([tmp_path / "one.npz"], dt=0.5)
    assert_array_equal(r.demos[0], y)
    r2 = read_demos([tmp_path / "named.npz"])
    assert r2.dof_names == ("u", "v")
    assert r2.times is not None
    assert_array_equal(r2.times[0], t)
    # a CSV and an NPZ with the same names combine
    f = write_csv(tmp_path / "c.csv", ["t", "v", "u"], np.c_[t, y[:, 1], y[:, 0]])
    r3 = read_demos([tmp_path / "named.npz", f])
    assert_array_equal(r3.demos[1], y)


# --------------------------------------------------------------------------- errors
def _bad_csv(tmp_path: Path, text: str, name: str = "bad.csv") -> Path:
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


CSV_ERRORS = [
    ("t,x\n", r"bad\.csv: needs at least 2 rows \(time steps\), got 0"),
    ("t,x\n0,1\n", r"needs at least 2 rows \(time steps\), got 1"),
    ("", r"empty CSV file"),
    ("\n\n", r"empty CSV file"),
    ("0,1\n1,2\n", r"first row holds numbers; CSV demonstrations need a header row"),
    ("t,,x\n0,1,2\n1,2,3\n", r"empty name in column 2"),
    ("t,x,x\n0,1,2\n1,2,3\n", r"names column\(s\) \['x'\] more than once"),
    ("t,x\n0,1\n1,2,3\n", r"row at line 3 has 3 cells, the header has 2"),
    ("t,x,y\n0,1,2\n1,abc,3\n", r"bad\.csv: line 3, column 'x': text 'abc', expected a number"),
    ("t,x,y\n0,1,2\n1,2,\n", r"line 3, column 'y': an empty cell, expected a number"),
    ("t,x,y\n0,1,2\n\n1,nan,3\n", r"line 4, column 'x': nan \(1 NaN or inf value\(s\)"),
    ("t,x\n0,inf\n1,-inf\n", r"line 2, column 'x': inf \(2 NaN or inf"),
    ("t,x\n0,1\n0,2\n", r"time column 't' must be strictly increasing, but line 3 has 0 after 0"),
    ("t,time,x\n0,0,1\n1,1,2\n", r"several time-like columns \['t', 'time'\]"),
    ('t,x\n0,"1\n', r"unreadable CSV"),
]


@pytest.mark.parametrize(("text", "match"), CSV_ERRORS)
def test_csv_errors(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(DemoFileError, match=match):
        read_demos([_bad_csv(tmp_path, text)])


def test_csv_binary_content(tmp_path: Path) -> None:
    f = tmp_path / "bin.csv"
    f.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(DemoFileError, match=r"bin\.csv: not a UTF-8 text CSV file"):
        read_demos([f])
    f.write_bytes(b"t,x\n0,1\x00\n1,2\n")
    with pytest.raises(DemoFileError, match=r"contains NUL bytes"):
        read_demos([f])


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"demonstration file not found") as info:
        read_demos([tmp_path / "nope.csv"])
    assert info.value.filename == str(tmp_path / "nope.csv")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(IsADirectoryError, match=r"is a directory"):
        read_demos([tmp_path / "dir.csv"])


def test_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(DemoFileError, match=r"unknown file type '\.txt'; expected \.csv, \.npy"):
        read_demos([tmp_path / "d.txt"])
    with pytest.raises(DemoFileError, match=r"\(no extension\)"):
        read_demos([tmp_path / "d"])


def test_column_errors(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "d.csv", ["t", "x", "y"], np.arange(6.0).reshape(2, 3))
    with pytest.raises(DemoFileError, match=r"no column 'z' \(columns: \['t', 'x', 'y'\]\)"):
        read_demos([f], columns=["z"])
    with pytest.raises(DemoFileError, match=r"no time column 'stamp'"):
        read_demos([f], time_column="stamp")
    with pytest.raises(DemoFileError, match=r"column index 5 out of range for 3 columns"):
        read_demos([f], columns=[5])
    with pytest.raises(DemoFileError, match=r"name a column twice"):
        read_demos([f], columns=["x", "1"])
    with pytest.raises(DemoFileError, match=r"column 't' is the time column"):
        read_demos([f], time_column="t", columns=["t", "x"])
    with pytest.raises(DemoFileError, match=r"has a time column 't' and `dt` was given"):
        read_demos([f], dt=0.1)
    # explicit columns with dt: the time-like column is simply not used
    r = read_demos([f], dt=0.1, columns=["x"])
    assert r.times is not None
    assert_allclose(r.times[0], [0.0, 0.1], rtol=0, atol=1e-15)
    g = write_csv(tmp_path / "only_t.csv", ["t"], np.array([[0.0], [1.0]]))
    with pytest.raises(DemoFileError, match=r"no DoF columns left besides the time column"):
        read_demos([g])


def test_mismatched_files(tmp_path: Path) -> None:
    d = np.arange(6.0).reshape(2, 3)
    a = write_csv(tmp_path / "a.csv", ["t", "x", "y"], d)
    b = write_csv(tmp_path / "b.csv", ["t", "x", "z"], d)
    c = write_csv(tmp_path / "c.csv", ["t", "x"], d[:, :2])
    e = write_csv(tmp_path / "e.csv", ["x", "y"], d[:, 1:])
    with pytest.raises(
        DemoFileError,
        match=r"b\.csv: columns do not match .*a\.csv: missing "
        r"\['y'\]; unexpected \['z'\]",
    ):
        read_demos([a, b])
    with pytest.raises(DemoFileError, match=r"c\.csv: columns do not match .*missing \['y'\]$"):
        read_demos([a, c])
    with pytest.raises(DemoFileError, match=r"e\.csv: has no sample times but .*a\.csv has"):
        read_demos([a, e])
    np.save(tmp_path / "three.npy", np.zeros((4, 3)))
    with pytest.raises(DemoFileError, match=r"three\.npy: has 3 DoF columns, expected 2 like"):
        read_demos([a, tmp_path / "three.npy"])
    # explicit columns that select the same names from different layouts are fine
    assert read_demos([a, b], columns=["x"]).n_dofs == 1


def test_array_errors(tmp_path: Path) -> None:
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(DemoFileError, match=r"obj\.npy: holds Python objects \(pickled data\)"):
        read_demos([tmp_path / "obj.npy"])
    np.savez(tmp_path / "obj.npz", positions=np.array([None, 1], dtype=object))
    with pytest.raises(DemoFileError, match=r"obj\.npz: holds Python objects"):
        read_demos([tmp_path / "obj.npz"])
    # a raw pickle disguised as .npy is refused, not unpickled
    (tmp_path / "pkl.npy").write_bytes(pickle.dumps(np.zeros((3, 2))))
    with pytest.raises(DemoFileError, match=r"pkl\.npy: (holds Python objects|not a readable)"):
        read_demos([tmp_path / "pkl.npy"])
    (tmp_path / "junk.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(DemoFileError, match=r"junk\.npy: not a readable \.npy file"):
        read_demos([tmp_path / "junk.npy"])
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 broken zip")
    with pytest.raises(DemoFileError, match=r"junk\.npz: not a readable \.npz file"):
        read_demos([tmp_path / "junk.npz"])
    np.save(tmp_path / "cube.npy", np.zeros((2, 3, 4)))
    with pytest.raises(DemoFileError, match=r"must be 2-D \(n_steps, n_dofs\), got shape"):
        read_demos([tmp_path / "cube.npy"], dt=1.0)
    np.save(tmp_path / "str.npy", np.array([["a", "b"], ["c", "d"]]))
    with pytest.raises(DemoFileError, match=r"has dtype <U1, expected real numbers"):
        read_demos([tmp_path / "str.npy"], dt=1.0)
    np.save(tmp_path / "nan.npy", np.array([[0.0, 1.0], [np.nan, 2.0]]))
    with pytest.raises(DemoFileError, match=r"nan\.npy: row 1, column 0: nan"):
        read_demos([tmp_path / "nan.npy"], dt=1.0)
    np.save(tmp_path / "row.npy", np.zeros((1, 2)))
    with pytest.raises(DemoFileError, match=r"needs at least 2 rows"):
        read_demos([tmp_path / "row.npy"], dt=1.0)
    with pytest.raises(DemoFileError, match=r"no column 'x' \(the file has no column names"):
        read_demos([tmp_path / "row.npy"], columns=["x"])


def test_npz_errors(tmp_path: Path) -> None:
    y = np.zeros((3, 2))
    np.savez(tmp_path / "two.npz", a=y, b=y)
    with pytest.raises(
        DemoFileError,
        match=r"holds arrays \['a', 'b'\]; expected one array, or "
        r"'positions'",
    ):
        read_demos([tmp_path / "two.npz"])
    np.savez(tmp_path / "names.npz", positions=y, dof_names=np.array([1, 2]))
    with pytest.raises(DemoFileError, match=r"`dof_names` must be a 1-D array of strings"):
        read_demos([tmp_path / "names.npz"])
    np.savez(tmp_path / "n3.npz", positions=y, dof_names=np.array(["a", "b", "c"]))
    with pytest.raises(DemoFileError, match=r"`dof_names` has 3 names for 2 columns"):
        read_demos([tmp_path / "n3.npz"])
    np.savez(tmp_path / "tlen.npz", positions=y, t=np.arange(4.0))
    with pytest.raises(DemoFileError, match=r"times have 4 entries but the data has 3 rows"):
        read_demos([tmp_path / "tlen.npz"])
    np.savez(tmp_path / "t2d.npz", positions=y, t=np.zeros((3, 1)))
    with pytest.raises(DemoFileError, match=r"array 't' must be 1-D"):
        read_demos([tmp_path / "t2d.npz"])
    np.savez(tmp_path / "tdec.npz", positions=y, t=np.array([0.0, 2.0, 1.0]))
    with pytest.raises(DemoFileError, match=r"times 't' must be strictly increasing, but row 2"):
        read_demos([tmp_path / "tdec.npz"])
    np.savez(tmp_path / "tnan.npz", positions=y, t=np.array([0.0, np.nan, 1.0]))
    with pytest.raises(DemoFileError, match=r"times must be finite"):
        read_demos([tmp_path / "tnan.npz"])
    np.savez(tmp_path / "ok.npz", positions=y, t=np.arange(3.0))
    with pytest.raises(DemoFileError, match=r"has its own times 't'; drop `dt`"):
        read_demos([tmp_path / "ok.npz"], dt=0.1)
    with pytest.raises(DemoFileError, match=r"has its own times 't'; drop the time column"):
        read_demos([tmp_path / "ok.npz"], time_column=0)


def test_argument_errors(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "d.csv", ["x"], np.array([[1.0], [2.0]]))
    with pytest.raises(TypeError, match=r"`paths` must be a sequence of file names, got str"):
        read_demos(str(f))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"`paths` must name at least one"):
        read_demos([])
    with pytest.raises(ValueError, match=r"at most one of `time_column` and `dt`"):
        read_demos([f], time_column="x", dt=1.0)
    with pytest.raises(ValueError, match=r"`dt` must be > 0.0, got -1.0"):
        read_demos([f], dt=-1.0)
    with pytest.raises(ValueError, match=r"`columns` must name at least one column"):
        read_demos([f], columns=[])


def test_progress_without_tqdm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm -> ImportError
    f = write_csv(tmp_path / "d.csv", ["t", "x"], np.array([[0.0, 1.0], [1.0, 2.0]]))
    assert read_demos([f], progress=True).n_demos == 1


# --------------------------------------------------------------------------- real-log quirks
def _text(tmp_path: Path, text: str, name: str = "log.csv") -> Path:
    f = tmp_path / name
    f.write_bytes(text.encode("utf-8"))
    return f


@pytest.mark.parametrize("delim", [",", ";", "\t"])
def test_delimiter_detected_and_given(tmp_path: Path, delim: str) -> None:
    rng = np.random.default_rng(10)
    t, y = make_demo(rng, 6)
    rows = [delim.join(["t", "x", "y"])] + [
        delim.join(repr(float(v)) for v in r) for r in np.c_[t, y]
    ]
    f = _text(tmp_path, "\n".join(rows) + "\n")
    for given in (None, delim):
        r = read_demos([f], delimiter=given)
        assert r.dof_names == ("x", "y")
        assert_array_equal(r.demos[0], y)
        assert r.times is not None
        assert_array_equal(r.times[0], t)


def test_ambiguous_delimiter(tmp_path: Path) -> None:
    # the first row holds both ';' and ',': the consistent split decides, else the caller
    f = _text(tmp_path, "0;1,5;2\n1;2,5;3\n2;3,5;4\n")
    with pytest.raises(DemoFileError, match=r"cannot tell the delimiter \(',' or ';'\)"):
        read_demos([f], header=False, time_column=0)
    g = _text(tmp_path, "t;x,y\n0;1\n1;2\n", "g.csv")  # only ';' splits every row alike
    r = read_demos([g])
    assert r.dof_names == ("x,y",)
    assert_array_equal(r.demos[0], [[1.0], [2.0]])
    with pytest.raises(DemoFileError, match=r"line 1, column 1: text '1,5', expected a number"):
        read_demos([f], header=False, time_column=0, delimiter=";")


def test_comments_bom_crlf(tmp_path: Path) -> None:
    f = _text(
        tmp_path,
        "\ufeff# exported by robot\r\n#  rate 2 Hz\r\nt;x\r\n0;1.5\r\n# mid\r\n0.5;2.5\r\n",
    )
    r = read_demos([f])
    assert r.dof_names == ("x",)
    assert_array_equal(r.demos[0], [[1.5], [2.5]])
    assert r.times is not None
    assert_array_equal(r.times[0], [0.0, 0.5])
    # line numbers in messages count the comment lines
    g = _text(tmp_path, "# c\nt,x\n0,1\n1,oops\n", "g.csv")
    with pytest.raises(DemoFileError, match=r"g\.csv: line 4, column 'x': text 'oops'"):
        read_demos([g])


def test_no_header_by_index(tmp_path: Path) -> None:
    rng = np.random.default_rng(11)
    t, y = make_demo(rng, 5)
    z = rng.standard_normal((5, 2))
    data = np.c_[t, y, z]
    f = _text(tmp_path, "\n".join("\t".join(repr(float(v)) for v in r) for r in data) + "\n")
    r = read_demos([f], header=False, time_column=0, columns=[1, "2", 3])
    assert r.dof_names is None
    assert_array_equal(r.demos[0], data[:, 1:4])
    assert r.times is not None
    assert_array_equal(r.times[0], t)
    r2 = read_demos([f], header=False, dt=0.1)  # all columns are DoFs
    assert_array_equal(r2.demos[0], data)
    with pytest.raises(DemoFileError, match=r"row at line 2 has 2 cells, line 1 has 3"):
        read_demos([_text(tmp_path, "0,1,2\n1,2\n", "rag.csv")], header=False, dt=1.0)


def test_no_header_rejects_names(tmp_path: Path) -> None:
    f = _text(tmp_path, "0,1\n1,2\n")
    with pytest.raises(
        ValueError, match=r"`header=False` \(--no-header\) columns are addressed by index.*'x'"
    ):
        read_demos([f], header=False, columns=["x"])
    with pytest.raises(ValueError, match=r"the time column is addressed by index.*'t'"):
        read_demos([f], header=False, time_column="t")


def test_only_selected_columns_are_checked(tmp_path: Path) -> None:
    f = _text(tmp_path, "t,a,gripper,b\n0,1,nan,2\n1,2,,3\n2,3,open,4\n")
    r = read_demos([f], columns=["a", "b"])
    assert_array_equal(r.demos[0], [[1, 2], [2, 3], [3, 4]])
    with pytest.raises(DemoFileError, match=r"line 3, column 'gripper': an empty cell"):
        read_demos([f], columns=["a", "gripper"])
    h = _text(tmp_path, "t,a,g\n0,1,nan\n1,2,1\n", "h.csv")
    assert read_demos([h], columns=["a"]).n_dofs == 1
    with pytest.raises(DemoFileError, match=r"line 2, column 'g': nan \(1 NaN or inf"):
        read_demos([h], columns=["g"])
    with pytest.raises(DemoFileError, match=r"line 3, column 'gripper': an empty cell"):
        read_demos([f])  # all columns
    # a bad cell in the time column is still found
    g = _text(tmp_path, "t,a\n0,1\nx,2\n", "g.csv")
    with pytest.raises(DemoFileError, match=r"line 3, column 't': text 'x'"):
        read_demos([g])


def test_sort_time_sorts_and_drops_exact_duplicates(tmp_path: Path) -> None:
    rng = np.random.default_rng(12)
    t, y = make_demo(rng, 8)
    perm = rng.permutation(8)
    dup = [perm[0], perm[3], perm[3]]  # three extra copies of rows
    rows = np.r_[np.c_[t, y][perm], np.c_[t, y][dup]]
    f = write_csv(tmp_path / "d.csv", ["t", "x", "y"], rows)
    with pytest.raises(
        DemoFileError, match=r"must be strictly increasing, but line \d+ .*--sort-time"
    ):
        read_demos([f])
    from promp.io.demos import _read_demos

    got = _read_demos([f], sort_time=True)
    assert got.n_dropped == (3,)
    r = got.demos
    assert r.times is not None
    assert_array_equal(r.times[0], t)
    assert_array_equal(r.demos[0], y)
    # brute force: the unique rows sorted by time
    expect = sorted({tuple(row) for row in rows.tolist()})
    assert_array_equal(np.c_[r.times[0], r.demos[0]], np.array(expect))
    assert read_demos([f], sort_time=True).n_demos == 1
    # the caller's file order is kept when already sorted: nothing dropped
    g = write_csv(tmp_path / "g.csv", ["t", "x", "y"], np.c_[t, y])
    assert _read_demos([g], sort_time=True).n_dropped == (0,)


def test_sort_time_conflicting_duplicate_times(tmp_path: Path) -> None:
    f = _text(tmp_path, "t,x\n0,1\n1,2\n0.5,3\n1,2.5\n")
    with pytest.raises(
        DemoFileError, match=r"has 1 at both line 3 and line 5, with different values"
    ):
        read_demos([f], sort_time=True)
    g = _text(tmp_path, "x\n1\n2\n", "g.csv")
    with pytest.raises(DemoFileError, match=r"sort_time \(--sort-time\) needs sample times"):
        read_demos([g], sort_time=True)
    h = _text(tmp_path, "t,x\n0,1\n0,1\n", "h.csv")
    with pytest.raises(DemoFileError, match=r"needs at least 2 distinct rows"):
        read_demos([h], sort_time=True)


def test_sort_time_npz(tmp_path: Path) -> None:
    y = np.arange(6.0).reshape(3, 2)
    np.savez(tmp_path / "s.npz", positions=y, t=np.array([2.0, 0.0, 1.0]))
    r = read_demos([tmp_path / "s.npz"], sort_time=True)
    assert r.times is not None
    assert_array_equal(r.times[0], [0.0, 1.0, 2.0])
    assert_array_equal(r.demos[0], y[[1, 2, 0]])


def test_new_argument_errors(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "d.csv", ["x"], np.array([[1.0], [2.0]]))
    with pytest.raises(
        ValueError, match=r"`delimiter` must be one of ',', ';', '\\t' or None, got '\|'"
    ):
        read_demos([f], delimiter="|")
    with pytest.raises(TypeError, match=r"`header` must be True or False, got str"):
        read_demos([f], header="no")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"`sort_time` must be True or False, got int"):
        read_demos([f], sort_time=1)  # type: ignore[arg-type]
    amb = _text(tmp_path, "a,b;c\n1,2;3\n4;5,6\n", "amb.csv")
    with pytest.raises(DemoFileError, match=r"cannot tell the delimiter \(',' or ';'\); give"):
        read_demos([amb])


def test_read_demos_is_public() -> None:
    import promp

    assert promp.read_demos is read_demos
    assert "read_demos" in promp.__all__
