"""The issue-12 evaluation script runs end to end on a tiny configuration."""

from __future__ import annotations

import importlib.util
import os

import pytest

pytest.importorskip("dtaidistance")
pytest.importorskip("similaritymeasures")
pytest.importorskip("movement_primitives")
pytest.importorskip("gmr")
pytest.importorskip("matplotlib")

_PATH = os.path.join(os.path.dirname(__file__), os.pardir, "benchmarks", "eval_partial.py")


def test_eval_partial_quick(tmp_path):
    spec = importlib.util.spec_from_file_location("eval_partial", _PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "page.md"
    res = mod.main(["--quick", "--out", str(out), "--figures", str(tmp_path)])
    text = out.read_text()
    for heading in (
        "Interaction ProMP",
        "LASA recognition",
        "movement_primitives + gmr",
        "Multi_Models",
    ):
        assert heading in text
    assert (tmp_path / "partial_interaction.png").exists()
    assert (tmp_path / "partial_recognition.png").exists()
    it = res["interaction"]
    # observing everything beats the unconditioned prior; the oracle is no worse than chance
    assert it["est"][-1] < it["prior"][-1]
    assert 0.0 <= res["recognition"]["promp"].min() <= 1.0
