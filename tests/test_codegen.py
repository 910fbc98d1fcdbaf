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
