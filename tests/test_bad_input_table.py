"""Every row of the bad-input table (``tests/bad_input_cases.py``), and its rendering in
``docs/bad_input.md`` (regenerated in memory and compared with the file)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from bad_input_cases import CASES, Case, run_case

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTED = (ValueError, TypeError, FileNotFoundError)  # Conditioning/ModelFile/DemoFileError


def _tool():
    spec = importlib.util.spec_from_file_location(
        "gen_bad_input_doc", ROOT / "tools" / "gen_bad_input_doc.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case: Case, tmp_path: Path) -> None:
    out = run_case(case, tmp_path)
    if case.raises is not None:
        assert out.error is not None, f"expected {case.raises.__name__}, got {out.value!r}"
        assert isinstance(out.error, case.raises), repr(out.error)
        assert isinstance(out.error, DOCUMENTED), repr(out.error)
        assert case.match is not None and re.search(case.match, str(out.error)), str(out.error)
    else:
        assert out.error is None, repr(out.error)
        assert case.check is not None
        case.check(out.value)
    # a payload that unpickling would run must never have run
    assert not (tmp_path / "pwned").exists()


def test_table_is_well_formed() -> None:
    assert len(CASES) >= 45
    ids = [c.id for c in CASES]
    assert len(set(ids)) == len(ids), "duplicate case ids"
    for c in CASES:
        assert re.fullmatch(r"[a-z0-9-]+", c.id), c.id
        assert c.input and c.area
        if c.raises is None:
            assert c.check is not None and c.result, c.id
        else:
            assert c.match is not None and c.check is None and not c.result, c.id


def test_table_covers_the_issue() -> None:
    """The categories of issue 7, each driven by at least one case."""
    need = {
        "lists and ints": "fit-int-lists",
        "0-d": "mean-0d",
        "3-d": "mean-3d",
        "NaN": "demo-nan",
        "inf": "times-inf",
        "empty": "demos-empty",
        "one demonstration": "one-demo-em",
        "identical demonstrations": "identical-demos-em",
        "fewer demonstrations than weights": "fewer-demos-em",
        "constant DoF": "constant-dof",
        "scale 1e6": "positions-1e6",
        "scale 1e-6": "positions-1e-6",
        "times out of range": "t-beyond-duration",
        "non-increasing": "t-non-increasing",
        "negative std": "std-negative",
        "zero std": "std-zero",
        "contradictory exact via-points": "exact-contradiction",
        "far outside the distribution": "far-outside-exact",
        "activations all zero": "blend-all-zero",
        "non-PSD": "cov-non-psd",
        "non-symmetric": "cov-non-symmetric",
        "corrupt file": "file-not-json",
        "truncated file": "file-truncated",
        "wrong types": "file-wrong-type",
        "absurd sizes": "file-absurd-shape",
        "newer format version": "file-newer-version",
        "pickle": "file-pickle",
        "CSV missing cells": "csv-missing-cell",
        "CSV text": "csv-text",
    }
    _assert_covered(need)


def test_table_covers_issue_12() -> None:
    """The bad inputs of issue 12's entry points, each driven by at least one case."""
    need = {
        "outside every candidate's support": "phase-beyond-support",
        "empty observation": "phase-empty",
        "t decreasing": "phase-t-decreasing",
        "t negative": "phase-t-negative",
        "unknown DoFs": "phase-unknown-dof-name",
        "condition_on_observation": "observe-beyond-support",
        "recognize, no model covers": "recognize-none-covers",
        "recognize, one model cannot cover": "recognize-one-cannot-cover",
        "demo_log_likelihood": "demo-loglik-one-sample",
        "n_components > demos": "mixture-more-components-than-demos",
        "a component collapses": "mixture-collapse",
        "ContextualProMP.fit": "contextual-rows",
        "ContextualProMP.given": "given-wrong-size",
    }
    _assert_covered(need)


def _assert_covered(need: dict[str, str]) -> None:
    ids = {c.id for c in CASES}
    missing = {k: v for k, v in need.items() if v not in ids}
    assert not missing, missing


def test_doc_is_up_to_date() -> None:
    text = _tool().render()
    doc = ROOT / "docs" / "bad_input.md"
    assert doc.exists(), "run tools/gen_bad_input_doc.py"
    assert doc.read_text(encoding="utf-8") == text, (
        "docs/bad_input.md is out of date: run PYTHONPATH=src python tools/gen_bad_input_doc.py"
    )
    for c in CASES:
        assert f"| `{c.id}` |" in text


def test_doc_tool_check_mode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    tool = _tool()
    stale = tmp_path / "bad_input.md"
    stale.write_text("stale\n", encoding="utf-8")
    monkeypatch.setattr(tool, "DOC", stale)
    assert tool.main(["--check"]) == 1
    assert "out of date" in capsys.readouterr().err
    assert tool.main([]) == 0 and tool.main(["--check"]) == 0
    assert stale.read_text(encoding="utf-8").startswith("# Bad input: what promp does")


def test_runner_turns_overflow_warnings_into_errors(tmp_path: Path) -> None:
    # the table would show a silent overflow as an error, not as a result
    case = Case(
        "overflow", "x", "x", lambda _: np.exp(np.array([1000.0])), check=lambda v: None, result="x"
    )
    out = run_case(case, tmp_path)
    assert isinstance(out.error, RuntimeWarning)
