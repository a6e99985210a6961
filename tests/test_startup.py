"""Start-up cost: the ``promp`` command and ``import promp`` load no heavy dependency.

Not a timing test (timings are noisy): each check runs a fresh interpreter and looks at
``sys.modules``. ``promp --help`` must not import numpy or the library; ``promp info`` and
``promp export`` of a stored model must not import scipy, matplotlib, mujoco or tqdm.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import promp

SRC = Path(__file__).resolve().parents[1] / "src"
HEAVY = ("scipy", "matplotlib", "mujoco", "tqdm")


def _modules_after(code: str) -> set[str]:
    env = dict(os.environ, PYTHONPATH=str(SRC))
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    proc = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def _top(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_import_promp_cli_is_light() -> None:
    mods = _modules_after("import promp.cli")
    assert not _top(mods) & {*HEAVY, "numpy"}, sorted(_top(mods) & {*HEAVY, "numpy"})
    assert {m for m in mods if m.startswith("promp")} == {"promp", "promp._lazy", "promp.cli"}


def test_help_is_light() -> None:
    mods = _modules_after(
        "import contextlib, io\nfrom promp.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['--help']) == 0"
    )
    assert not _top(mods) & {*HEAVY, "numpy"}


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    model = promp.ProMP(
        basis=promp.GaussianBasis(5),
        weight_mean=np.zeros(10),
        weight_cov=np.eye(10),
        duration=1.0,
        dof_names=("a", "b"),
    )
    path = str(tmp_path_factory.mktemp("startup") / "m.json")
    model.save(path)
    return path


@pytest.mark.parametrize(
    "argv",
    [["info", "{model}"], ["export", "{model}", "--dt", "0.1", "-o", "{out}"]],
)
def test_info_and_export_import_no_scipy(model_file: str, tmp_path: Path, argv: list[str]) -> None:
    args = [a.format(model=model_file, out=tmp_path / "plan.csv") for a in argv]
    mods = _modules_after(
        "import contextlib, io\nfrom promp.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main({args!r}) == 0"
    )
    assert not _top(mods) & set(HEAVY), sorted(_top(mods) & set(HEAVY))
    assert "numpy" in _top(mods)  # it did the work


def test_import_promp_loads_nothing_else() -> None:
    mods = _modules_after("import promp")
    assert {m for m in mods if m.startswith("promp")} == {"promp"}
    assert "scipy" not in _top(mods)


def test_lazy_names_behave_like_eager_imports() -> None:
    import promp.primitive

    assert promp.ProMP is promp.primitive.ProMP
    assert set(promp.__all__) <= set(dir(promp))
    assert len(promp.__all__) == len(set(promp.__all__))
    for name in promp.__all__:  # every public name resolves
        assert getattr(promp, name) is not None
    ns: dict[str, object] = {}
    exec("from promp import *", ns)
    assert set(promp.__all__) <= set(ns)
    assert promp.gaussian.__name__ == "promp.gaussian"  # submodules, as eager imports gave
    with pytest.raises(AttributeError, match=r"module 'promp' has no attribute 'nope'"):
        _ = promp.nope  # type: ignore[attr-defined]


def test_lazy_load_registers_the_model_kind(model_file: str) -> None:
    mods = _modules_after(f"import promp\nm = promp.load({model_file!r})\nassert m.n_dofs == 2")
    assert "promp.primitive" in mods
    data = json.loads(Path(model_file).read_text())
    assert data["format"] == "promp-model"
