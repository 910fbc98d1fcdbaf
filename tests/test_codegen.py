"""The committed C is what derive/ generates, and it computes what CasADi computes."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerialmanip_cg import _core
from aerialmanip_cg.core import ARMS, CONTROLLERS, FUNCTIONS

# Every file derive/ writes, as committed: each arm's model, lanes and firmware units, the registry.
GENERATED = sorted(p.name for p in (Path(__file__).resolve().parent.parent / "generated").iterdir())


@pytest.fixture(scope="module")
def regenerated(root, tmp_path_factory):
    """generated/ written twice, under two hash seeds, side by side (one process per core)."""
    outs, runs = [], []
    for seed in ("0", "4242"):
        out = tmp_path_factory.mktemp(f"gen{seed}")
        env = dict(os.environ, PYTHONHASHSEED=seed)
        runs.append(subprocess.Popen([sys.executable, "-m", "derive.codegen", "--out", str(out)], cwd=root, env=env))
        outs.append(out)
    assert [run.wait() for run in runs] == [0, 0]
    return outs


def test_generated_folder_is_what_derive_writes(regenerated):
    for out in regenerated:
        assert sorted(p.name for p in Path(out).iterdir()) == GENERATED


@pytest.mark.parametrize("name", GENERATED)
def test_generated_files_are_up_to_date_and_deterministic(root, regenerated, name):
    committed = (root / "generated" / name).read_bytes()
    for out in regenerated:
        fresh = (Path(out) / name).read_bytes()
        assert fresh == committed, (
            f"generated/{name} differs from what derive/ produces: run `make codegen` and commit generated/"
        )


def test_generated_header_names_its_origin(root):
    head = (root / "generated" / "amcg_model.c").read_text()[:3000]
    for needle in ("GENERATED FILE: DO NOT EDIT", "make codegen", "derive/dynamics.py", "CasADi 3.8.2", "SymPy 1.14.0"):
        assert needle in head


@pytest.fixture(scope="module")
def models(derived_model):
    """Each arm's derived model, derived once (the paper's is the session's)."""
    from derive.arms import ARMS_DIR, load
    from derive.dynamics import derive_model

    cache = {"paper": derived_model}

    def model(arm: str):
        if arm not in cache:
            cache[arm] = derive_model(load(ARMS_DIR / f"{arm}.toml"))
        return cache[arm]

    return model


@pytest.mark.parametrize("arm", list(ARMS))
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_compiled_core_agrees_with_casadi_virtual_machine(models, arm, controller):
    """Every pair's compiled functions compute what CasADi's virtual machine computes from derive/
    (the arm's own functions with its first controller)."""
    from derive.codegen import controller_functions, plant_functions
    from derive.controllers import load

    model = models(arm)
    rng = np.random.default_rng(7)
    first = controller == next(iter(CONTROLLERS))
    generated = (plant_functions(model) if first else []) + controller_functions(model, load(controller))
    prefix = f"{arm}/{controller}/"
    assert [prefix + g.name for g in generated] == [name for name in FUNCTIONS if name.startswith(prefix)]
    for g in generated:
        f = g.function
        index, in_sizes, out_sizes = FUNCTIONS[prefix + g.name]
        for _ in range(20):
            inputs = [rng.uniform(0.2, 1.2, size) for size in in_sizes]
            expected = [np.asarray(v, dtype=float).ravel(order="F") for v in f.call(inputs)]
            outputs = [np.empty(size) for size in out_sizes]
            _core.call(index, 1, tuple(inputs), tuple(outputs))
            for got, want in zip(outputs, expected, strict=True):
                np.testing.assert_allclose(
                    got, want, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(want).max()), err_msg=g.name
                )


def test_a_failed_codegen_leaves_the_output_as_it_was(tmp_path, monkeypatch, capsys):
    """A derivation that fails after writing part of its files (here: a missing scenario, as a
    new arm's first `make codegen` met it) changes nothing in the output folder and says why in
    one line, exit 2."""
    from derive import codegen

    out = tmp_path / "generated"
    out.mkdir()
    (out / "amcg_model.c").write_text("the committed file\n")

    def partial(staging, arm_names):
        (staging / "amcg_model.c").write_text("half of a new file")
        raise FileNotFoundError(2, "No such file or directory", "scenarios/wrist.toml")

    monkeypatch.setattr(codegen, "generate", partial)
    assert codegen.main(["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "scenarios/wrist.toml" in err and "as it was" in err
    assert [p.name for p in out.iterdir()] == ["amcg_model.c"]
    assert (out / "amcg_model.c").read_text() == "the committed file\n"
    assert not list(tmp_path.glob(".codegen-*"))


def test_codegen_replaces_only_the_files_that_changed(tmp_path):
    """An unchanged file keeps its time stamp (make recompiles nothing for it); a changed one is
    replaced; a file the generation no longer writes is removed."""
    import os

    from derive.codegen import install

    out, staged = tmp_path / "generated", tmp_path / "staged"
    out.mkdir()
    staged.mkdir()
    for name, text in (("amcg_same.c", "same"), ("amcg_changed.c", "old"), ("amcg_stale.c", "gone")):
        (out / name).write_text(text)
        os.utime(out / name, (1_000_000, 1_000_000))
    (staged / "amcg_same.c").write_text("same")
    (staged / "amcg_changed.c").write_text("new")
    assert sorted(install(staged, out, complete=True)) == ["amcg_changed.c", "amcg_stale.c"]
    assert sorted(p.name for p in out.iterdir()) == ["amcg_changed.c", "amcg_same.c"]
    assert (out / "amcg_same.c").stat().st_mtime == 1_000_000
    assert (out / "amcg_changed.c").read_text() == "new"
