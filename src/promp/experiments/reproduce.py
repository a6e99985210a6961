"""``promp reproduce``: re-run the seed paper's experiments and write a report.

Runs every experiment module of :data:`EXPERIMENTS` (each a ``run(*, quick, seed)`` returning an
:class:`~promp.experiments.common.ExperimentResult`) and writes into ``--out``:

``<name>.png``
    one figure per experiment (``<name>_<figure>.png`` if an experiment returns several);
``metrics.json``
    every number, see :func:`metrics_document` for the layout;
``report.md``
    the number of claims held and a one-line reason for each that did not, then per
    experiment the figures, each claim beside the measured number and its criterion, tables,
    the parameters that matter and the warnings;
``metrics.md``
    the meaning of every key of ``metrics.json``.

An experiment whose module is missing (or whose optional dependency is not installed) is
reported as "not available"; one that raises is reported as "failed" and makes the exit code 1.

Examples
--------
>>> [name for name, _ in EXPERIMENTS]
['viapoint', 'targets', 'rhythmic', 'combination', 'table_tennis']

From a shell: ``promp reproduce --out results`` (full, a few minutes) or ``--quick``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import re
import sys
import time
import traceback
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from .common import Claim, ExperimentResult, Table, fmt, jsonable

EXPERIMENTS: tuple[tuple[str, str], ...] = (
    ("viapoint", "Via-point task (Fig. 2)"),
    ("targets", "Generalisation to new targets (Fig. 4)"),
    ("rhythmic", "Rhythmic movement (Fig. 3a)"),
    ("combination", "Combination and blending (Fig. 3b-c)"),
    ("table_tennis", "Table tennis (Fig. 5-6)"),
)
"""``(module name in promp.experiments, title)`` of every experiment, in report order."""

SCHEMA_VERSION = 1
MAX_WARNINGS_SHOWN = 3  # per experiment in report.md; metrics.json keeps the count

TOP_LEVEL_DOCS = {
    "schema_version": "layout version of this file",
    "promp_version": "version of promp that produced the numbers",
    "seed": "the --seed value; every experiment derives its random streams from it",
    "quick": "true for --quick (fewer rollouts and samples)",
    "python": "Python version",
    "numpy": "NumPy version",
    "experiments": "one entry per experiment: status ('ok', 'not available', 'failed'), "
    "runtime_s, reason (if not ok), metrics, metric_docs, parameters, claims",
}


@dataclass
class Outcome:
    """What happened to one experiment."""

    name: str
    title: str
    status: str
    runtime_s: float = 0.0
    reason: str = ""
    result: ExperimentResult | None = None
    files: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="promp reproduce",
        description="Re-run the experiments of Paraschos et al. (Humanoids 2013) in simulation "
        "and write figures, metrics.json and report.md.",
    )
    p.add_argument(
        "--out",
        default="promp-reproduce",
        metavar="DIR",
        help="output directory (created if needed; default: %(default)s)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fewer rollouts and samples (about a minute; used by the tests)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of every random stream (default: %(default)s)",
    )
    names = [n for n, _ in EXPERIMENTS]
    p.add_argument(
        "--only",
        nargs="+",
        choices=names,
        metavar="NAME",
        help=f"run only these experiments ({', '.join(names)})",
    )
    return p


def _run_one(name: str, title: str, *, quick: bool, seed: int) -> Outcome:
    module_name = f"{__package__}.{name}"
    t0 = time.perf_counter()
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:  # the module, or an optional dependency of it, is missing
        missing = getattr(exc, "name", None)
        why = "module not present" if missing == module_name else f"import failed: {exc}"
        return Outcome(name, title, "not available", reason=why)
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = module.run(quick=quick, seed=seed)
    except ImportError as exc:  # an optional dependency (matplotlib, mujoco) is missing
        return Outcome(
            name,
            title,
            "not available",
            time.perf_counter() - t0,
            reason=f"needs {exc.name or exc}",
        )
    except Exception as exc:  # reported, not hidden: the run continues with the others
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return Outcome(name, title, "failed", time.perf_counter() - t0, reason=tb)
    if not isinstance(result, ExperimentResult):
        return Outcome(
            name,
            title,
            "failed",
            time.perf_counter() - t0,
            reason=f"run() returned {type(result).__name__}, not ExperimentResult",
        )
    # library warnings (e.g. a control noise larger than a distribution allows) go into the
    # report, once each, instead of the terminal
    # (messages that differ only in their numbers are counted as one)
    groups: dict[str, list[str]] = {}
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        groups.setdefault(re.sub(r"\d+(\.\d+)?", "#", text), []).append(text)
    seen = [
        v[0] if len(v) == 1 else f"{v[0]} (and {len(v) - 1} more like it)" for v in groups.values()
    ]
    return Outcome(name, title, "ok", time.perf_counter() - t0, result=result, warnings=seen)


def _save_figures(outcome: Outcome, out: str) -> None:
    if outcome.result is None:  # nothing ran, nothing to draw
        return
    figs = outcome.result.figures
    for key, fig in figs.items():
        fname = f"{outcome.name}.png" if len(figs) == 1 else f"{outcome.name}_{key}.png"
        fig.savefig(os.path.join(out, fname), dpi=130)
        outcome.files.append(fname)
        try:  # figures made through pyplot stay registered until closed
            import matplotlib.pyplot as plt

            plt.close(fig)
        except Exception:  # pragma: no cover - no pyplot, nothing to close
            pass


def metrics_document(outcomes: Sequence[Outcome], *, seed: int, quick: bool) -> dict[str, Any]:
    """The content of ``metrics.json`` (JSON-able).

    Layout: the keys of :data:`TOP_LEVEL_DOCS`; ``experiments[name]`` holds ``status``,
    ``runtime_s``, ``reason``, ``metrics`` (``{key: number or list}``), ``metric_docs``
    (``{key: meaning}``), ``parameters`` and ``claims`` (``text, measured, held, note``).
    """
    import numpy as np

    from promp import __version__

    exps: dict[str, Any] = {}
    for o in outcomes:
        entry: dict[str, Any] = {
            "status": o.status,
            "runtime_s": round(o.runtime_s, 3),
            "reason": o.reason,
            "figures": o.files,
        }
        if o.result is not None:
            r = o.result
            entry.update(
                metrics=jsonable(r.metrics),
                metric_docs=dict(r.metric_docs),
                parameters=jsonable(r.parameters),
                claims=[jsonable(vars(c)) for c in r.claims],
            )
        exps[o.name] = entry
    return {
        "schema_version": SCHEMA_VERSION,
        "promp_version": __version__,
        "seed": seed,
        "quick": quick,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "experiments": exps,
    }


def _md_cell(x: Any) -> str:
    return str(x).replace("|", "\\|").replace("\n", " ")


def _md_table(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = [
        "| " + " | ".join(_md_cell(c) for c in columns) + " |",
        "|" + "|".join("---" for _ in columns) + "|",
    ]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
    return lines


def _held(c: Claim) -> str:
    return "**held**" if c.held else "**not held**"


def _reason(c: Claim) -> str:
    """The one-line reason of a claim that did not hold (its ``reason``, else its criterion)."""
    if c.reason:
        return c.reason
    first = c.note.split(". ")[0].rstrip(".")
    return f"{first} (measured: {c.measured})" if first else f"measured: {c.measured}"


def report_markdown(
    outcomes: Sequence[Outcome], *, seed: int, quick: bool, argv: Sequence[str]
) -> str:
    """The content of ``report.md``: verdicts first, then one section per experiment.

    It opens with the number of claims held and a one-line reason for each claim that did not
    hold; figures, tables, claims with their criteria, parameters and warnings follow. The
    meaning of every key of ``metrics.json`` is in ``metrics.md`` (:func:`metrics_markdown`).

    Parameters
    ----------
    outcomes : Sequence[Outcome]
        What happened to each experiment, in report order.
    seed : int
        The ``--seed`` of the run.
    quick : bool
        Whether the run was ``--quick``.
    argv : Sequence[str]
        The command-line arguments (shown in the header).

    Returns
    -------
    str
        Markdown.
    """
    from promp import __version__

    mode = "quick (reduced rollouts and samples)" if quick else "full"
    n_claims = sum(len(o.result.claims) for o in outcomes if o.result is not None)
    n_held = sum(c.held for o in outcomes if o.result is not None for c in o.result.claims)
    lines = [
        "# promp: reproduction of the seed paper's experiments",
        "",
        f"**{n_held} of {n_claims} claims held.**",
        "",
    ]
    not_held = [
        (o.title, c)
        for o in outcomes
        if o.result is not None
        for c in o.result.claims
        if not c.held
    ]
    if not_held:
        lines += ["Not held, and why:", ""]
        lines += [f"- *{t}*: {c.text} — {_reason(c)}" for t, c in not_held]
        lines.append("")
    unavailable = [o for o in outcomes if o.result is None]
    if unavailable:
        lines += ["Not run:", ""]
        lines += [
            f"- *{o.title}*: {o.status}" + (f" ({o.reason})" if o.reason else "")
            for o in unavailable
        ]
        lines.append("")
    lines += [
        "A. Paraschos, G. Neumann, J. Peters, *A Probabilistic Approach to Robot Trajectory "
        "Generation* (Humanoids 2013), Sections II and IV, in simulation. "
        f"Command: `promp reproduce {' '.join(argv)}` · mode: {mode} · seed: {seed} · "
        f"promp {__version__} · Python {platform.python_version()}.",
        "",
        "Every number comes from this run; `metrics.json` holds all of them and `metrics.md` "
        "says what each key means. A claim is marked *held* only under the criterion written "
        "beside it; the criteria and the setups were fixed in the code before the runs, not "
        "adjusted to the results.",
        "",
        "## Summary",
        "",
    ]
    lines += _md_table(
        ("experiment", "claims held", "status", "runtime [s]", "warnings"),
        [
            (
                o.title,
                ""
                if o.result is None
                else f"{sum(c.held for c in o.result.claims)} of {len(o.result.claims)}",
                o.status,
                fmt(o.runtime_s),
                str(len(o.warnings)),
            )
            for o in outcomes
        ],
    )
    lines += [
        "",
        f"{n_held} of {n_claims} claims held; each claim, with its number and its "
        "criterion, is in the section of its experiment.",
        "",
    ]
    for o in outcomes:
        lines += ["", f"## {o.title}", ""]
        if o.result is None:
            lines += [f"*{o.status}*" + (f": {o.reason}" if o.reason else ""), ""]
            continue
        r = o.result
        if r.summary:
            lines += [r.summary, ""]
        for f in o.files:
            lines += [f"![{o.name}]({f})", ""]
        lines += ["### Claims", ""]
        lines += _md_table(
            ("claim of the seed", "measured", "result", "criterion and notes"),
            [(c.text, c.measured, _held(c), c.note) for c in r.claims],
        )
        lines.append("")
        for tb in r.tables:
            lines += _table_md(tb)
        if r.parameters:
            lines += ["### Parameters that matter", ""]
            lines += [f"- `{k}`: {_md_cell(jsonable(v))}" for k, v in r.parameters.items()]
            lines.append("")
        if o.warnings:
            lines += [f"### Warnings raised while it ran ({len(o.warnings)})", ""]
            shown = o.warnings[:MAX_WARNINGS_SHOWN]
            lines += [f"- {_md_cell(w)[:200]}" for w in shown]
            if len(o.warnings) > len(shown):
                lines.append(f"- ... and {len(o.warnings) - len(shown)} more")
            lines.append("")
    lines.append("")
    return "\n".join(lines)


def metrics_markdown(outcomes: Sequence[Outcome]) -> str:
    """The content of ``metrics.md``: the meaning (and value) of every key of ``metrics.json``.

    Parameters
    ----------
    outcomes : Sequence[Outcome]
        What happened to each experiment, in report order.

    Returns
    -------
    str
        Markdown, one section per experiment and the layout of the file.
    """
    lines = ["# Keys of `metrics.json`", ""]
    for o in outcomes:
        if o.result is None:
            continue
        r = o.result
        lines += [f"## `experiments.{o.name}.metrics` ({o.title})", ""]
        lines += _md_table(
            ("key", "value", "meaning"),
            [
                (f"`{k}`", _short(fmt(jsonable(v))), r.metric_docs.get(k, "(undocumented)"))
                for k, v in r.metrics.items()
            ],
        )
        lines.append("")
    lines += ["## Layout of `metrics.json`", ""]
    lines += _md_table(("key", "meaning"), [(f"`{k}`", v) for k, v in TOP_LEVEL_DOCS.items()])
    lines.append("")
    return "\n".join(lines)


def _short(text: str, limit: int = 160) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _table_md(tb: Table) -> list[str]:
    return [f"**{tb.title}**", "", *_md_table(tb.columns, tb.rows), ""]


class _Progress:
    """tqdm if installed, else one line per experiment on stderr."""

    def __init__(self, total: int) -> None:
        self.total, self.done = total, 0
        try:
            from tqdm import tqdm

            self.bar: Any = tqdm(
                total=total, desc="promp reproduce", unit="experiment", file=sys.stderr
            )
        except ImportError:
            self.bar = None

    def start(self, name: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(name)
        else:
            print(f"[{self.done + 1}/{self.total}] {name} ...", file=sys.stderr, flush=True)

    def finish(self, outcome: Outcome) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        else:
            print(
                f"[{self.done}/{self.total}] {outcome.name}: {outcome.status} "
                f"({outcome.runtime_s:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the experiments and write the figures, ``metrics.json`` and ``report.md``.

    Parameters
    ----------
    argv : ``[--out DIR] [--quick] [--seed S] [--only NAME ...]`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when every available experiment ran, 1 when one failed.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(args_list)
    os.makedirs(args.out, exist_ok=True)
    todo = [(n, t) for n, t in EXPERIMENTS if args.only is None or n in args.only]
    progress = _Progress(len(todo))
    outcomes = []
    for name, title in todo:
        progress.start(name)
        o = _run_one(name, title, quick=args.quick, seed=args.seed)
        if o.result is not None:
            try:
                _save_figures(o, args.out)
            except Exception as exc:
                o.status, o.reason = "failed", f"saving figures: {exc}"
        progress.finish(o)
        outcomes.append(o)
    progress.close()
    doc = metrics_document(outcomes, seed=args.seed, quick=args.quick)
    with open(os.path.join(args.out, "metrics.json"), "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
    with open(os.path.join(args.out, "report.md"), "w", encoding="utf-8") as fh:
        fh.write(report_markdown(outcomes, seed=args.seed, quick=args.quick, argv=args_list))
    with open(os.path.join(args.out, "metrics.md"), "w", encoding="utf-8") as fh:
        fh.write(metrics_markdown(outcomes))
    for o in outcomes:
        if o.status != "ok":
            print(
                f"promp reproduce: {o.name}: {o.status}" + (f" ({o.reason})" if o.reason else ""),
                file=sys.stderr,
            )
    print(f"wrote {os.path.join(args.out, 'report.md')}")
    return 1 if any(o.status == "failed" for o in outcomes) else 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
