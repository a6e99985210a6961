"""The ``promp`` command line: fit, inspect, condition, sample and plot primitives from a shell.

A thin layer over the library: every subcommand reads files, calls :class:`promp.ProMP` and
writes files. Bad input (a missing or unreadable file, NaN, a wrong number of DoFs, a model
file from a newer promp, ...) ends with exit code 2 and one line on stderr starting with
``promp: error:``, never a traceback.

Examples
--------
>>> from promp.cli import main
>>> main(["--version"])
promp 0.1.0
0
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import time
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from . import __version__
from ._lazy import lazy_module

if TYPE_CHECKING:
    from .conditioning import ViaPoint
    from .io.demos import Demonstrations
    from .primitive import ProMP

# `promp --help` imports neither numpy nor the library: each command imports what it uses
np = lazy_module("numpy")

EXIT_OK = 0
EXIT_ERROR = 2
PROGRESS_MIN_DEMOS = 10
"""``fit`` reports reading progress on stderr from this many demonstrations on."""
PROGRESS_MIN_SECONDS = 1.0
"""``fit`` shows an EM progress bar when EM is expected to take longer than this, estimated
from the problem size by :func:`promp.learning.em_seconds_estimate`."""

_TIMES_HELP = """\
times: --time-column NAME (or an index for .npy), or --dt DT; by default a column (or .npz
array) named 't' or 'time'. Files are matched by column name."""

_FIT_EPILOG = f"""\
Demonstration files, one per demonstration:
  .csv  a header row naming the columns (or --no-header), then one row per time step;
        delimiter ',', ';' or tab (detected, or --delimiter); '#' comment lines are skipped
  .npy  a numeric array (n_steps, n_dofs)
  .npz  one array (n_steps, n_dofs), or 'positions' with optional 't' and 'dof_names'
{_TIMES_HELP}

examples:
  promp fit examples/data/reach/*.csv -o reach.json
  promp fit log*.csv -o reach.json --no-header --time-column 0 --columns 1,2,3 --sort-time
  promp fit run1.csv run2.csv run3.csv -o reach.json --time-column stamp --columns x,y
  promp fit demo_*.npy -o reach.json --dt 0.01 --n-basis 15 --method two_stage"""

_CONDITION_EPILOG = """\
Via-points (all are conditioned on jointly):
  --at T --position V,V,... [--velocity V,V,...]   one point with position and/or velocity
  --via T:V,V,...          a position via-point (repeatable)
  --via T:V,V,...@STD      ... with its own standard deviation (overrides --std)
--std / --velocity-std (default 0: pass exactly) and --dofs apply to every via-point. Values
may be negative: --position -0.5,1.0 works.

examples:
  promp condition reach.json -o via.json --at 0.6 --position 1.0,-0.3 --std 0.01
  promp condition reach.json -o end.json --at 1.0 --velocity 0,0 --velocity-std 0.001
  promp condition reach.json -o two.json --via 0.3:0.2,0.1 --via 0.8:1.0,-0.3@0.02
  promp condition reach.json -o x.json --via 0.5:0.4 --dofs x
Task-space via-points (end-effector positions, m; needs MuJoCo, promp[sim]):
  promp condition arm.json -o hit.json --task-via 0.6:0.3,-0.2,0.9 --mjcf arm7.xml --site ee
  promp condition arm.json -o hit.json --task-via 0.6:0.3,-0.2,0.9@0.005 --mjcf arm7.xml \
      --site ee"""

_INFO_EPILOG = """\
example:
  promp info reach.json"""

_SAMPLE_EPILOG = """\
Output by extension:
  .csv  long format, columns sample,t,<dof names>; one row per sample and time step
  .npy  an array (n_samples, n_steps, n_dofs) on the times linspace(0, duration, steps)

examples:
  promp sample via.json -n 20 -o samples.csv --seed 0
  promp sample via.json -n 1000 -o samples.npy --steps 200"""

_PLOT_EPILOG = f"""\
Mean +/- 2 std per DoF, a few samples, the demonstrations (time-normalised to the model's
duration) and the via-points of 'promp condition' (positions as crosses, velocities as short
segments of the desired slope); --prior draws another model (e.g. the unconditioned one) in
grey beneath; --xy draws a 2-DoF model as a path in the plane with its uncertainty ellipses.
Demonstrations are read as in 'promp fit'; {_TIMES_HELP}

examples:
  promp plot via.json -o via.png
  promp plot reach.json --demos examples/data/reach/*.csv -o reach.png --n-samples 10 --seed 1
  promp plot via.json --prior reach.json -o via.png
  promp plot letter.json --xy --demos letter*.csv -o letter.png"""

_EXPORT_EPILOG = """\
Output: a CSV table with one row per step t = 0, DT, 2 DT, ... up to the model's duration.
Columns: t, then for each DoF NAME (the model's DoF names, or q0, q1, ...):
  NAME, NAME_std, NAME_vel, NAME_vel_std   mean and std of position and velocity
With --controller, also the stochastic feedback controller's terms per step (seed Section III),
so that a robot loop runs u = K y + k with the state y = [q_0..q_D-1, qd_0..qd_D-1]:
  K_<i>_<j>   gain from state entry j (0..2D-1) to the control of DoF i (0..D-1)
  k_<i>       feed-forward term of DoF i
Numbers are written with 17 significant digits (exact float64 round trip).

examples:
  promp export reach.json --dt 0.002 -o plan.csv
  promp export via.json --dt 0.002 -o plan.csv --controller"""

_REPRODUCE_HELP = "reproduce the paper's experiments (see 'promp reproduce --help')"


class CLIError(Exception):
    """Bad command-line input: reported as one ``promp: error:`` line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse usage errors: one line, not usage text
        raise CLIError(f"{message} (see '{self.prog} --help')")


# --------------------------------------------------------------------------- value parsing
def _int_at_least(text: str, low: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
    if v < low:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {v}")
    return v


def _positive_int(text: str) -> int:
    return _int_at_least(text, 1)


def _seed(text: str) -> int:
    return _int_at_least(text, 0)


def _number(text: str, option: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CLIError(f"{option}: {text.strip()!r} is not a number") from None
    if not np.isfinite(v):
        raise CLIError(f"{option}: values must be finite, got {text.strip()!r}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def _nonnegative_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _numbers(text: str, option: str) -> list[float]:
    parts = text.split(",")
    if any(not p.strip() for p in parts):
        raise CLIError(f"{option}: expected comma-separated numbers V,V,..., got {text!r}")
    return [_number(p, option) for p in parts]


def _names(text: str, option: str) -> list[str]:
    parts = [p.strip() for p in text.split(",")]
    if any(not p for p in parts):
        raise CLIError(f"{option}: expected comma-separated names A,B,..., got {text!r}")
    return parts


_VIA = re.compile(r"^(?P<t>[^:@]+):(?P<values>[^:@]+)(?:@(?P<std>[^:@]+))?$")


def _parse_via(text: str, option: str = "--via") -> tuple[float, list[float], float | None]:
    """``T:V,V,...`` or ``T:V,V,...@STD`` -> (t, values, std or None)."""
    m = _VIA.match(text.strip())
    if m is None:
        raise CLIError(
            f"{option}: expected T:V,V,... or T:V,V,...@STD (e.g. 0.5:1.0,2.0@0.01), got {text!r}"
        )
    t = _number(m["t"], f"{option} time")
    values = _numbers(m["values"], option)
    std = None if m["std"] is None else _number(m["std"], f"{option} std")
    if std is not None and std < 0:
        raise CLIError(f"{option}: the std after '@' must be >= 0, got {std:g}")
    return t, values, std


# options whose value may start with '-' (a negative number): argparse would read it as an option
_SIGNED_OPTIONS: tuple[str, ...] = ("--at", "--position", "--velocity", "--via", "--std")
_SIGNED_OPTIONS += ("--velocity-std", "--task-via", "--tol", "--prior-strength")
_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _attach_negative_values(argv: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            out.extend(argv[i:])
            break
        if tok in _SIGNED_OPTIONS and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """Build the ``promp`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
        The parser; each subcommand sets ``func``, the function that runs it.
    """
    fmt = argparse.RawDescriptionHelpFormatter
    parser = _Parser(
        prog="promp",
        description="Probabilistic Movement Primitives from the command line: learn a "
        "primitive from demonstrations, condition it on via-points, sample and plot it.",
        epilog="example session:\n"
        "  promp fit examples/data/reach/*.csv -o reach.json\n"
        "  promp info reach.json\n"
        "  promp condition reach.json -o via.json --at 1.0 --position 0.5,0.1,0.16 --std 0.02\n"
        "  promp sample via.json -n 20 -o samples.csv --seed 0\n"
        "  promp plot via.json --demos examples/data/reach/*.csv -o via.png\n"
        "  promp export via.json --dt 0.002 -o plan.csv --controller\n\n"
        "'promp COMMAND --help' describes each command.",
        formatter_class=fmt,
    )
    parser.add_argument("--version", action="version", version=f"promp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "fit",
        help="learn a primitive from demonstration files",
        description="Learn a ProMP from demonstration files (one per "
        "demonstration) and write a model file.",
        epilog=_FIT_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("demos", nargs="+", metavar="DEMO", help="demonstration files (.csv/.npy/.npz)")
    p.add_argument("-o", "--output", required=True, metavar="MODEL", help="model file to write")
    p.add_argument(
        "--n-basis",
        type=_positive_int,
        default=20,
        metavar="K",
        help="basis functions per DoF (default: 20)",
    )
    p.add_argument(
        "--basis",
        choices=("gaussian", "vonmises"),
        default="gaussian",
        help="gaussian for strokes, vonmises for rhythmic movements (default: gaussian)",
    )
    _add_demo_options(p)
    p.add_argument(
        "--method",
        choices=("em", "two_stage"),
        default="em",
        help="em: EM with a prior, also learns the observation noise (default); "
        "two_stage: least squares per demo, then mean and covariance",
    )
    p.add_argument(
        "--components",
        type=_positive_int,
        default=1,
        metavar="N",
        help="fit a mixture of N ProMPs by EM (default: 1, a single ProMP)",
    )
    p.add_argument(
        "--seed", type=_seed, default=0, metavar="S", help="seed of a mixture's EM (default: 0)"
    )
    p.add_argument("--max-iter", type=_positive_int, metavar="N", help="EM: most iterations (300)")
    p.add_argument(
        "--tol", type=_nonnegative_float, metavar="X", help="EM: relative tolerance (1e-7)"
    )
    p.add_argument(
        "--prior-strength",
        type=_positive_float,
        metavar="S",
        help="EM: pseudo-demonstrations of the covariance prior (1)",
    )
    p.set_defaults(func=_cmd_fit)

    p = sub.add_parser(
        "info",
        help="describe a model file",
        description="Print a model's DoFs, basis, duration, learner and fit statistics.",
        epilog=_INFO_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser(
        "condition",
        help="condition a model on via-points",
        description="Condition a model on desired positions and/or velocities "
        "(seed eq. 8-11) and write the conditioned model.",
        epilog=_CONDITION_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file to read")
    p.add_argument("-o", "--output", required=True, metavar="MODEL", help="model file to write")
    p.add_argument("--at", type=float, metavar="T", help="time (s) of --position/--velocity")
    p.add_argument("--position", metavar="V,V,...", help="desired positions at --at")
    p.add_argument("--velocity", metavar="V,V,...", help="desired velocities at --at")
    p.add_argument(
        "--std",
        default="0",
        metavar="S",
        help="position standard deviation, one value or one per DoF (default: 0)",
    )
    p.add_argument(
        "--velocity-std",
        default="0",
        metavar="S",
        help="velocity standard deviation, one value or one per DoF (default: 0)",
    )
    p.add_argument(
        "--dofs", metavar="NAME_OR_INDEX,...", help="the DoFs the values refer to (default: all)"
    )
    p.add_argument(
        "--via",
        action="append",
        default=[],
        metavar="T:V,V,...[@STD]",
        help="a position via-point; repeatable",
    )
    p.add_argument(
        "--task-via",
        action="append",
        default=[],
        metavar="T:X,Y,Z[@STD]",
        help="an end-effector position (m) at time T, with --mjcf and --site; repeatable",
    )
    p.add_argument("--mjcf", metavar="ARM.xml", help="MJCF model of the robot, for --task-via")
    p.add_argument("--site", metavar="NAME", help="end-effector site of --mjcf, for --task-via")
    p.set_defaults(func=_cmd_condition)

    p = sub.add_parser(
        "sample",
        help="draw trajectories from a model",
        description="Draw sample trajectories on evenly spaced times over the model's duration.",
        epilog=_SAMPLE_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file")
    p.add_argument(
        "-n",
        "--n-samples",
        type=_positive_int,
        required=True,
        metavar="N",
        help="number of trajectories",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file, .csv or .npy")
    p.add_argument("--seed", type=_seed, metavar="S", help="random seed (default: fresh)")
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=100,
        metavar="M",
        help="time steps per trajectory (default: 100)",
    )
    p.set_defaults(func=_cmd_sample)

    p = sub.add_parser(
        "plot",
        help="plot a model (and demonstrations) to an image",
        description='Plot a model to an image file (needs matplotlib: pip install "promp[plot]").',
        epilog=_PLOT_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file")
    p.add_argument(
        "-o", "--output", required=True, metavar="FIG", help="image file (.png, .pdf, .svg, ...)"
    )
    p.add_argument("--demos", nargs="+", metavar="DEMO", help="demonstration files to overlay")
    _add_demo_options(p)
    p.add_argument(
        "--n-samples",
        type=int,
        default=5,
        metavar="N",
        help="sample trajectories to draw (default: 5)",
    )
    p.add_argument(
        "--seed", type=_seed, default=0, metavar="S", help="random seed of the samples (default: 0)"
    )
    p.add_argument("--title", help="figure title (default: the model file name)")
    p.add_argument(
        "--prior",
        metavar="PRIOR",
        help="a model file drawn in grey beneath, e.g. the unconditioned primitive",
    )
    p.add_argument(
        "--xy",
        action="store_true",
        help="2-DoF models: draw the path in the plane with uncertainty ellipses",
    )
    p.set_defaults(func=_cmd_plot)

    _add_predict_parser(sub, fmt)

    p = sub.add_parser(
        "export",
        help="write the mean/std per time step (and controller gains) to a CSV file",
        description="Export a model's per-step position and velocity mean and std, and with "
        "--controller the feedback gains and feed-forward terms, for a robot controller.",
        epilog=_EXPORT_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file")
    p.add_argument("-o", "--output", required=True, metavar="CSV", help="table to write (.csv)")
    p.add_argument(
        "--dt", type=_positive_float, required=True, metavar="DT", help="time step in seconds"
    )
    p.add_argument(
        "--controller",
        action="store_true",
        help="add the feedback gains K_<i>_<j> and feed-forward terms k_<i> per step",
    )
    p.set_defaults(func=_cmd_export)

    # `promp reproduce ...` is dispatched in `main` before parsing (its arguments belong to
    # promp.experiments.reproduce); registered here for the command list.
    sub.add_parser("reproduce", help=_REPRODUCE_HELP, add_help=False)
    return parser


_DELIMITER_NAMES = {",": ",", ";": ";", "tab": "\t", "\\t": "\t", "\t": "\t"}


def _delimiter(text: str) -> str:
    try:
        return _DELIMITER_NAMES[text]
    except KeyError:
        raise argparse.ArgumentTypeError(f"expected ',', ';' or 'tab', got {text!r}") from None


def _add_demo_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--time-column",
        metavar="NAME",
        help="column holding the sample times (default: 't' or 'time' if present)",
    )
    g.add_argument(
        "--dt", type=_positive_float, metavar="DT", help="common sampling period in seconds"
    )
    p.add_argument(
        "--columns",
        metavar="A,B,...",
        help="DoF columns to use, in order (names or indices; default: all others); only "
        "these and the time column are read",
    )
    p.add_argument(
        "--delimiter",
        type=_delimiter,
        metavar="D",
        help="CSV delimiter: ',', ';' or 'tab' (default: detected)",
    )
    p.add_argument(
        "--no-header",
        dest="header",
        action="store_false",
        help="CSV files without a header row: address columns by index (e.g. --time-column 0 "
        "--columns 1,2,3)",
    )
    p.add_argument(
        "--sort-time",
        action="store_true",
        help="sort rows by time and drop exact duplicate rows (reported on stderr)",
    )


# --------------------------------------------------------------------------- helpers
def _status(message: str) -> None:
    print(f"promp: {message}", file=sys.stderr, flush=True)


def _check_output(path: str, suffixes: Sequence[str] | None = None) -> None:
    """Fail before any work if ``path`` cannot be written."""
    if suffixes is not None and os.path.splitext(path)[1].lower() not in suffixes:
        raise CLIError(f"output {path!r} must end in {' or '.join(suffixes)}")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise CLIError(f"cannot write {path!r}: directory {os.path.dirname(path)!r} does not exist")
    if os.path.isdir(path):
        raise CLIError(f"cannot write {path!r}: it is a directory")


def load(path: str) -> Any:
    """Read a model file (:func:`promp.load`, imported on first use)."""
    from . import load as load_file

    return load_file(path)


def _load_model(path: str) -> ProMP:
    if not os.path.exists(path):
        raise CLIError(f"model file not found: {path!r}")
    if os.path.isdir(path):
        raise CLIError(f"{path!r} is a directory, not a model file")
    from .primitive import ProMP

    model = load(path)
    if not isinstance(model, ProMP):
        raise CLIError(
            f"{path!r} holds a {type(model).__name__}; this command needs a single ProMP "
            "('promp predict' reads mixtures)"
        )
    return model


def _unbatched(model: ProMP, path: str, what: str) -> None:
    if model.batch_shape:
        raise CLIError(
            f"{path!r} holds a batched model ({model.batch_shape[0]} targets); "
            f"{what} needs a single primitive"
        )


def _dof_label(model: ProMP) -> str:
    """``"2 DoFs (x, y)"``."""
    names = "" if model.dof_names is None else f" ({', '.join(model.dof_names)})"
    return f"{model.n_dofs} DoF{'s' if model.n_dofs != 1 else ''}{names}"


def _read(args: argparse.Namespace, paths: Sequence[str], progress: bool = False) -> Demonstrations:
    from .io.demos import _read_demos

    cols = None if args.columns is None else _names(args.columns, "--columns")
    read = _read_demos(
        paths,
        delimiter=args.delimiter,
        header=args.header,
        time_column=args.time_column,
        columns=cols,
        sort_time=args.sort_time,
        dt=args.dt,
        progress=progress,
    )
    if args.sort_time:
        total = sum(read.n_dropped)
        where = ", ".join(
            f"{os.path.basename(p)}: {n}"
            for p, n in zip(read.demos.paths, read.n_dropped, strict=True)
            if n
        )
        _status(
            f"--sort-time: sorted {read.demos.n_demos} file(s) by time, dropped {total} "
            f"duplicate row(s)" + (f" ({where})" if where else "")
        )
    return read.demos


class _EMBar:
    """A progress bar over EM iterations (tqdm when installed, else nothing)."""

    def __init__(self, bar: Any) -> None:
        self._bar = bar

    def __call__(self, iteration: int, log_posterior: float) -> None:
        self._bar.update(1)
        self._bar.set_postfix_str(f"log-posterior {log_posterior:.6g}", refresh=False)

    def close(self) -> None:
        self._bar.close()


def _em_progress(enabled: bool, max_iter: int) -> _EMBar | None:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    bar = tqdm(desc="promp: EM", total=max_iter, unit="it", file=sys.stderr, leave=False)
    return _EMBar(bar)


# --------------------------------------------------------------------------- commands
def _cmd_fit(args: argparse.Namespace) -> int:
    _check_output(args.output)
    em_only = (("--max-iter", args.max_iter), ("--tol", args.tol))
    given = [k for k, v in em_only + (("--prior-strength", args.prior_strength),) if v is not None]
    if args.method != "em" and given:
        raise CLIError(f"{given[0]} is an EM setting; it needs --method em")
    many = len(args.demos) >= PROGRESS_MIN_DEMOS
    data = _read(args, args.demos, progress=many)
    if data.times is None:
        raise CLIError(
            f"{data.paths[0]}: no sample times (no 't' or 'time' column); give "
            "--time-column NAME or --dt DT"
        )
    from .basis import GaussianBasis, VonMisesBasis
    from .learning import em_seconds_estimate
    from .primitive import ProMP

    basis = (GaussianBasis if args.basis == "gaussian" else VonMisesBasis)(args.n_basis)
    if args.components > 1:
        return _fit_mixture(args, data, basis)
    max_iter = 300 if args.max_iter is None else args.max_iter
    slow = args.method == "em" and (
        em_seconds_estimate([len(y) for y in data.positions], data.n_dofs, args.n_basis, max_iter)
        > PROGRESS_MIN_SECONDS
    )
    if many or slow:
        _status(
            f"fitting {data.n_demos} demonstrations ({data.n_dofs} DoFs, {args.n_basis} "
            f"{args.basis} basis functions, {args.method}) ..."
        )
    start = time.perf_counter()
    bar = _em_progress(slow, max_iter)
    try:
        model = ProMP.fit(
            list(data.positions),
            basis,
            times=list(data.times),
            method=args.method,
            dof_names=data.dof_names,
            callback=bar,
            max_iter=max_iter,
            tol=1e-7 if args.tol is None else args.tol,
            prior_strength=args.prior_strength,
        )
    finally:
        if bar is not None:
            bar.close()
    if many or slow:
        _status(f"done in {time.perf_counter() - start:.1f} s")
    model.save(args.output)
    info = model.fit_info
    how = args.method if info is None or info.method is None else info.method
    if info is not None and how == "em":
        how += f": {info.n_iter} iterations, " + (
            "converged" if info.converged else "NOT converged"
        )
    print(
        f"wrote {args.output}: {data.n_demos} demonstrations, {_dof_label(model)}, "
        f"duration {model.duration:.4g} s, {how}"
    )
    return EXIT_OK


def _cmd_info(args: argparse.Namespace) -> int:
    model = _load_model(args.model)
    names = model.dof_names or tuple(f"q{i}" for i in range(model.n_dofs))
    rows: list[tuple[str, str]] = [
        ("model", args.model),
        ("DoFs", f"{model.n_dofs}: {', '.join(names)}" + ("" if model.dof_names else " (unnamed)")),
    ]
    b = model.basis.to_dict()
    params = ", ".join(
        f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
        for k, v in b.items()
        if k not in ("kind", "n_basis")
    )
    rows.append(
        (
            "basis",
            f"{b['kind']}, {model.n_basis} functions per DoF" + (f" ({params})" if params else ""),
        )
    )
    ph = model.phase.to_dict() if model.phase is not None else {"kind": "linear"}
    rows.append(("duration", f"{model.duration:.6g} s ({ph['kind']} phase)"))
    rows.append(
        (
            "weights",
            f"{model.n_weights}"
            + (f", batched: {model.batch_shape[0]} targets" if model.batch_shape else ""),
        )
    )
    info = model.fit_info
    if model.observation_noise is not None and (info is None or info.noise_std is None):
        noise = ", ".join(
            f"{n} {s:.4g}" for n, s in zip(names, model.observation_noise, strict=True)
        )
        rows.append(("noise std", noise))
    if info is not None:
        rows.extend(info.rows(names))
    else:
        rows.append(("learner", "unknown (no fit information in the file)"))
    for i, vp in enumerate(model.via_points):
        parts = [f"t={vp.t:g}"]
        for kind, val, std in (
            ("position", vp.position, vp.position_std),
            ("velocity", vp.velocity, vp.velocity_std),
        ):
            if val is not None:
                parts.append(
                    f"{kind} {np.round(np.asarray(val), 6).tolist()} "
                    f"std {np.round(np.asarray(std), 6).tolist()}"
                )
        if vp.dofs is not None:
            parts.append(f"dofs {list(vp.dofs)}")
        rows.append((f"via-point {i}", ", ".join(parts)))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return EXIT_OK


def _resolve_dofs(model: ProMP, text: str | None) -> list[int | str] | None:
    if text is None:
        return None
    names = model.dof_names or ()
    out: list[int | str] = []
    for tok in _names(text, "--dofs"):
        if tok in names:
            out.append(tok)
        elif re.fullmatch(r"-?\d+", tok):
            j = int(tok)
            if not -model.n_dofs <= j < model.n_dofs:
                raise CLIError(f"--dofs: index {j} out of range for {model.n_dofs} DoFs")
            out.append(j % model.n_dofs)
        else:
            have = f"names {', '.join(names)} or " if names else ""
            raise CLIError(f"--dofs: unknown DoF {tok!r}; use {have}indices 0..{model.n_dofs - 1}")
    if len(
        {
            model.dof_names.index(j) if isinstance(j, str) else j  # type: ignore[union-attr]
            for j in out
        }
    ) != len(out):
        raise CLIError(f"--dofs: names a DoF twice: {text!r}")
    return out


def _sized(values: list[float], n: int, option: str, model: ProMP, scalar_ok: bool) -> Any:
    if scalar_ok and len(values) == 1:
        return values[0]
    if len(values) != n:
        which = "the selected DoFs" if n != model.n_dofs else f"the model has {_dof_label(model)}"
        one = "one value or " if scalar_ok else ""
        raise CLIError(
            f"{option}: got {len(values)} value(s), expected {one}{n} (one per DoF; {which})"
        )
    return values


def _cmd_condition(args: argparse.Namespace) -> int:
    _check_output(args.output)
    has_target = args.position is not None or args.velocity is not None
    if args.at is None and has_target:
        raise CLIError("--position/--velocity need --at T (the time of the via-point)")
    if args.at is not None and not has_target:
        raise CLIError("--at needs --position and/or --velocity")
    if args.task_via and (args.mjcf is None or args.site is None):
        raise CLIError("--task-via needs --mjcf ARM.xml and --site NAME (the end-effector)")
    if not args.task_via and (args.mjcf is not None or args.site is not None):
        raise CLIError("--mjcf/--site are for --task-via T:X,Y,Z")
    if args.at is None and not args.via and not args.task_via:
        raise CLIError(
            "nothing to condition on: give --at T with --position/--velocity, "
            "and/or --via T:V,V,..."
        )
    model = _load_model(args.model)
    dofs = _resolve_dofs(model, args.dofs)
    n = model.n_dofs if dofs is None else len(dofs)
    std = _sized(_numbers(args.std, "--std"), n, "--std", model, True)
    vstd = _sized(_numbers(args.velocity_std, "--velocity-std"), n, "--velocity-std", model, True)
    for name, val, text in (("--std", std, args.std), ("--velocity-std", vstd, args.velocity_std)):
        if np.any(np.asarray(val) < 0):
            raise CLIError(f"{name} must be >= 0, got {text}")
    from .primitive import ViaPoint

    vps: list[ViaPoint] = []
    if args.at is not None:
        pos = (
            None
            if args.position is None
            else _sized(_numbers(args.position, "--position"), n, "--position", model, False)
        )
        vel = (
            None
            if args.velocity is None
            else _sized(_numbers(args.velocity, "--velocity"), n, "--velocity", model, False)
        )
        vps.append(
            ViaPoint(
                args.at, position=pos, velocity=vel, position_std=std, velocity_std=vstd, dofs=dofs
            )
        )
    for text in args.via:
        t, values, s = _parse_via(text)
        vals = _sized(values, n, f"--via {text}", model, False)
        vps.append(ViaPoint(t, position=vals, position_std=std if s is None else s, dofs=dofs))
    if args.task_via:
        return _condition_task(args, model, vps)
    cond = model.condition_on(vps)  # the model file keeps its via-points
    cond.save(args.output)
    print(f"wrote {args.output}: conditioned on {len(vps)} via-point(s)")
    return EXIT_OK


def _condition_task(args: argparse.Namespace, model: ProMP, vps: list[ViaPoint]) -> int:
    _unbatched(model, args.model, "condition")
    points = []
    for text in args.task_via:
        t, values, s = _parse_via(text, "--task-via")
        if len(values) != 3:
            raise CLIError(f"--task-via {text}: expected 3 values X,Y,Z (m), got {len(values)}")
        points.append((t, values, 0.0 if s is None else s))
    points.sort(key=lambda p: p[0])
    times = [p[0] for p in points]
    if len(set(times)) != len(times):
        raise CLIError(f"--task-via: two task-space via-points at the same time {times}")
    from .sim import MujocoKinematics, load_arm_model

    kin = MujocoKinematics(load_arm_model(args.mjcf), args.site)
    if kin.n_dofs != model.n_dofs:
        raise CLIError(
            f"--mjcf {args.mjcf} has {kin.n_dofs} joints, the model has {_dof_label(model)}"
        )
    cond = model.condition_task(
        times,
        kin,
        position=[p[1] for p in points],
        position_std=[p[2] for p in points],
        via_points=vps,
    )
    rep = cond.task_conditioning
    cond.save(args.output)
    state = "converged" if rep.converged else "NOT converged"
    print(
        f"wrote {args.output}: conditioned on {len(points)} task-space via-point(s)"
        + (f" and {len(vps)} joint-space via-point(s)" if vps else "")
        + f"; {state} in {rep.n_iter} iteration(s), end-effector error of the mean "
        f"{float(np.max(rep.position_error)):.3g} m"
    )
    return EXIT_OK


def _cmd_sample(args: argparse.Namespace) -> int:
    _check_output(args.output, (".csv", ".npy"))
    model = _load_model(args.model)
    _unbatched(model, args.model, "sample")
    if args.steps < 2:
        raise CLIError(f"--steps must be >= 2, got {args.steps}")
    t = np.linspace(0.0, float(model.duration or 0.0), args.steps)
    samples = model.sample(t, args.n_samples, rng=args.seed)  # (n_samples, n_steps, n_dofs)
    ns, m, d = samples.shape
    if args.output.lower().endswith(".npy"):
        np.save(args.output, samples, allow_pickle=False)
    else:
        names = model.dof_names or tuple(f"q{i}" for i in range(d))
        table = np.concatenate(
            [
                np.repeat(np.arange(ns), m)[:, None],
                np.tile(t, ns)[:, None],
                samples.reshape(ns * m, d),
            ],
            axis=1,
        )
        import csv

        with open(args.output, "w", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow(["sample", "t", *names])
            np.savetxt(f, table, delimiter=",", fmt=["%d"] + ["%.12g"] * (d + 1))
    print(f"wrote {args.output}: {ns} samples x {m} steps x {d} DoFs")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    _check_output(args.output)
    if args.n_samples < 0:
        raise CLIError(f"--n-samples must be >= 0, got {args.n_samples}")
    model = _load_model(args.model)
    _unbatched(model, args.model, "plot")
    prior = None
    if args.prior is not None:
        if not os.path.exists(args.prior):
            raise CLIError(f"--prior: model file not found: {args.prior!r}")
        prior = _load_model(args.prior)
        _unbatched(prior, args.prior, "plot --prior")
        if prior.n_dofs != model.n_dofs:
            raise CLIError(
                f"--prior {args.prior!r} has {_dof_label(prior)}, the model has {_dof_label(model)}"
            )
    if args.xy and model.n_dofs != 2:
        raise CLIError(f"--xy needs a model with 2 DoFs, {args.model!r} has {_dof_label(model)}")
    demos = times = None
    if args.demos:
        data = _read(args, args.demos)
        if data.n_dofs != model.n_dofs:
            raise CLIError(
                f"{data.paths[0]}: demonstrations have {data.n_dofs} DoF columns, "
                f"the model has {_dof_label(model)}"
            )
        demos, times = list(data.positions), data.times
        if (
            data.dof_names is not None
            and model.dof_names is not None
            and data.dof_names != model.dof_names
            and set(data.dof_names) == set(model.dof_names)
        ):
            order = [data.dof_names.index(n) for n in model.dof_names]
            demos = [y[:, order] for y in demos]
    from . import plotting

    title = args.title or os.path.basename(args.model)
    if args.xy:
        fig = plotting.plot_xy(
            model, demos=demos, prior=prior, n_samples=args.n_samples, rng=args.seed, title=title
        )
    else:
        fig = plotting.plot_primitive(
            model,
            demos=demos,
            demo_times=times,
            prior=prior,
            n_samples=args.n_samples,
            rng=args.seed,
            title=title,
        )
    try:
        fig.savefig(args.output, dpi=120)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    print(f"wrote {args.output}")
    return EXIT_OK


MAX_EXPORT_STEPS = 10_000_000
"""``export`` refuses grids with more steps than this (a too small ``--dt``)."""


def _cmd_export(args: argparse.Namespace) -> int:
    _check_output(args.output, (".csv",))
    model = _load_model(args.model)
    _unbatched(model, args.model, "export")
    duration = float(model.duration or 0.0)
    if args.dt > duration:
        raise CLIError(f"--dt {args.dt:g} is longer than the model's duration {duration:g} s")
    n_steps = int(np.floor(duration / args.dt * (1 + 1e-12))) + 1
    if n_steps > MAX_EXPORT_STEPS:
        raise CLIError(
            f"--dt {args.dt:g} gives {n_steps} steps over {duration:g} s (at most "
            f"{MAX_EXPORT_STEPS}); use a larger --dt"
        )
    t = np.arange(n_steps) * args.dt
    dist = model.trajectory(t)
    d = model.n_dofs
    names = model.dof_names or tuple(f"q{i}" for i in range(d))
    parts = [
        dist.position_mean,
        dist.position_std,
        dist.velocity_mean,
        dist.velocity_std,
    ]  # each (n_steps, D); columns interleaved DoF by DoF below
    per_dof = np.stack(parts, axis=2).reshape(n_steps, 4 * d)
    header = ["t"] + [f"{n}{s}" for n in names for s in ("", "_std", "_vel", "_vel_std")]
    columns = [t[:, None], per_dof]
    if args.controller:
        from .control import FeedbackController

        ctl = FeedbackController.from_trajectory(dist)
        columns += [ctl.K.reshape(n_steps, 2 * d * d), ctl.k]
        header += [f"K_{i}_{j}" for i in range(d) for j in range(2 * d)]
        header += [f"k_{i}" for i in range(d)]
    table = np.concatenate(columns, axis=1)
    import csv

    with open(args.output, "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerow(header)
        np.savetxt(f, table, delimiter=",", fmt="%.17g")
    extra = " with controller gains" if args.controller else ""
    print(f"wrote {args.output}: {n_steps} steps x {len(header)} columns{extra}, dt {args.dt:g} s")
    return EXIT_OK


_PREDICT_EPILOG = f"""\
Completes a partial recording (issue 12): estimates the movement's total duration from the
observed part (printed on stderr), conditions the model on every observed sample, and writes
the predicted mean and standard deviation of every DoF (observed or not) per step:
columns t,<dof>_mean,<dof>_std,... on --steps times from 0 to the estimated duration.
OBSERVED is read as in 'promp fit'; its DoF columns are matched to the model's DoF names (or
give --dofs). Its times are seconds since the movement's onset. {_TIMES_HELP}

examples:
  promp predict reach.json first_half.csv -o completion.csv
  promp predict handover.json human.csv -o robot.csv --columns hx,hy --steps 200
  promp predict mixture.json partial.csv -o completion.csv --duration 2.5"""


def _add_predict_parser(sub: Any, fmt: Any) -> None:
    p = sub.add_parser(
        "predict",
        help="complete a partial recording (phase estimation + conditioning)",
        description="Estimate the duration of a partially observed movement and predict its "
        "rest and every unobserved DoF.",
        epilog=_PREDICT_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("model", metavar="MODEL", help="model file (a ProMP or a ProMP mixture)")
    p.add_argument("observed", metavar="OBSERVED", help="the partial recording (.csv/.npy/.npz)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output .csv")
    _add_demo_options(p)
    p.add_argument(
        "--dofs",
        metavar="NAME_OR_INDEX,...",
        help="the model DoFs the columns are (default: matched by name, else all)",
    )
    p.add_argument("--duration", type=_positive_float, metavar="T", help="known total duration (s)")
    p.add_argument(
        "--steps", type=_positive_int, default=100, metavar="M", help="output steps (default 100)"
    )
    p.set_defaults(func=_cmd_predict)


def _fit_mixture(args: argparse.Namespace, data: Demonstrations, basis: Any) -> int:
    from .mixture import ProMPMixture

    if args.method != "em":
        raise CLIError("--components needs --method em (a mixture is learned by EM)")
    if args.components > data.n_demos:
        raise CLIError(f"--components {args.components} exceeds the {data.n_demos} demonstrations")
    if data.times is None:  # _cmd_fit refuses files without times before it gets here
        raise CLIError("--components needs sample times (a 't' column, --time-column or --dt)")
    mix = ProMPMixture.fit(
        list(data.demos),
        basis,
        args.components,
        times=list(data.times),
        rng=args.seed,
        dof_names=data.dof_names,
    )
    mix.save(args.output)
    info = mix.fit_info or {}
    weights = ", ".join(f"{w:.3g}" for w in mix.weights)
    print(
        f"wrote {args.output}: {data.n_demos} demonstrations, {_dof_label(mix.components[0])}, "
        f"mixture of {mix.n_components} (weights {weights}), {info.get('n_iter')} EM iterations"
    )
    return EXIT_OK


def _cmd_predict(args: argparse.Namespace) -> int:
    from .mixture import ProMPMixture
    from .primitive import ProMP

    _check_output(args.output, (".csv",))
    if not os.path.exists(args.model):
        raise CLIError(f"model file not found: {args.model!r}")
    model = load(args.model)
    if not isinstance(model, (ProMP, ProMPMixture)):
        raise CLIError(
            f"{args.model!r} holds a {type(model).__name__}; predict needs a ProMP "
            "or a ProMP mixture"
        )
    first = model if isinstance(model, ProMP) else model.components[0]
    _unbatched(first, args.model, "predict")
    data = _read(args, [args.observed])
    if data.times is None:
        raise CLIError(
            f"{args.observed}: no sample times (no 't' or 'time' column); give "
            "--time-column NAME or --dt DT"
        )
    y, t = data.demos[0], data.times[0]
    if args.dofs is not None:
        dofs: list[int | str] | None = _resolve_dofs(first, args.dofs)
    elif data.dof_names is not None and first.dof_names is not None:
        unknown = [n for n in data.dof_names if n not in first.dof_names]
        if unknown:
            raise CLIError(
                f"{args.observed}: column {unknown[0]!r} is no DoF of the model "
                f"({', '.join(first.dof_names)}); select columns with --columns or give --dofs"
            )
        dofs = list(data.dof_names)
    else:
        dofs = None
    n_sel = first.n_dofs if dofs is None else len(dofs)
    if y.shape[1] != n_sel:
        raise CLIError(
            f"{args.observed}: {y.shape[1]} DoF column(s), expected {n_sel} "
            f"({_dof_label(first)}; select with --columns/--dofs)"
        )
    if args.duration is None:
        est = model.estimate_phase(y, t, dofs=dofs)
        duration = est.duration
        spread = est.durations[est.posterior > 1e-3]
        _status(
            f"estimated duration {duration:.4g} s (posterior mass over {spread.min():.4g}.."
            f"{spread.max():.4g} s; phase {est.phase:.3g} reached at t={t[-1]:.4g} s)"
        )
    else:
        duration = args.duration
        _status(f"duration {duration:.4g} s (given)")
    cond = model.condition_on_observation(y, t, dofs=dofs, duration=duration)
    if args.steps < 2:
        raise CLIError(f"--steps must be >= 2, got {args.steps}")
    grid = np.linspace(0.0, duration, args.steps)
    if isinstance(cond, ProMP):
        traj = cond.trajectory(grid)
        mean, std = traj.position_mean, traj.position_std
    else:
        mean, std = cond.moments(grid)
        _status("component weights " + ", ".join(f"{w:.3g}" for w in cond.weights))
    names = first.dof_names or tuple(f"q{i}" for i in range(first.n_dofs))
    table = np.concatenate([grid[:, None], np.stack([mean, std], axis=2).reshape(len(grid), -1)], 1)
    header = ["t"] + [f"{n}_{k}" for n in names for k in ("mean", "std")]
    import csv

    with open(args.output, "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerow(header)
        np.savetxt(f, table, delimiter=",", fmt="%.12g")
    print(f"wrote {args.output}: {args.steps} steps x {first.n_dofs} DoFs (mean, std)")
    return EXIT_OK


def _cmd_reproduce(argv: list[str]) -> int:
    name = "promp.experiments.reproduce"
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name not in ("promp.experiments", name):
            raise
        raise CLIError(
            f"'promp reproduce' is not available: this installation has no {name} module yet"
        ) from None
    code = module.main(argv)
    return EXIT_OK if code is None else int(code)


# --------------------------------------------------------------------------- entry point
def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        msg = f"{exc.filename}: {exc.strerror or exc}"
    else:
        msg = str(exc) or type(exc).__name__
    return " ".join(msg.split())


def main(argv: list[str] | None = None) -> int:
    """Run the ``promp`` command line and return its exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for bad input (after one ``promp: error:`` line on stderr), 130 when
        interrupted.

    Examples
    --------
    >>> main(["info", "no-such-model.json"])
    2
    """
    args = list(sys.argv[1:] if argv is None else argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = _run(args)
        except MemoryError:
            print(
                "promp: error: not enough memory for this request (fewer samples or steps)",
                file=sys.stderr,
            )
            return EXIT_ERROR
        except (CLIError, ValueError, TypeError, OSError, ImportError) as exc:
            _print_warnings(caught)
            print(f"promp: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_ERROR
        except KeyboardInterrupt:
            _print_warnings(caught)
            print("promp: interrupted", file=sys.stderr)
            return 130
    _print_warnings(caught)
    return code


def _run(args: list[str]) -> int:
    if args and args[0] == "reproduce":
        return _cmd_reproduce(args[1:])
    parser = build_parser()
    try:
        ns = parser.parse_args(_attach_negative_values(args))
    except SystemExit as exc:  # --help and --version print, then exit 0
        return int(exc.code) if isinstance(exc.code, int) else EXIT_OK
    if ns.command is None:
        raise CLIError(
            "choose a command: fit, info, condition, sample, plot, export, predict or "
            "reproduce (see 'promp --help')"
        )
    return int(ns.func(ns))


def _print_warnings(caught: list[warnings.WarningMessage] | None) -> None:
    seen: set[str] = set()
    for w in caught or ():
        line = f"promp: warning: {' '.join(str(w.message).split())}"
        if line not in seen:
            seen.add(line)
            print(line, file=sys.stderr)


if __name__ == "__main__":
    raise SystemExit(main())
