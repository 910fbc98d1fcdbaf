"""The lane core against the scalar core: the same statuses and steps, metrics to 1e-9, runs that
stop at different times and a NaN in one lane, results that do not depend on the lane; the
dispatch on this machine and the scalar fallback."""

import json
import math
import re
import subprocess
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg import _core
from aerialmanip_cg.campaign import CampaignError, load_campaign, run_campaign
from aerialmanip_cg.campaign.engine import lane_cores, lane_plan
from aerialmanip_cg.simulation import METRICS, initial_state, metrics, plan, run_metrics

CORES = lane_cores()


def cpu_flags() -> set[str]:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def test_dispatch_picks_what_this_cpu_has():
    flags = cpu_flags()
    expected = {}
    if {"avx512f", "avx512dq"} <= flags:
        expected[8] = "avx512"
    if {"avx2", "fma"} <= flags:
        expected[4] = "avx2"
    assert CORES == expected
    assert next(iter(CORES), None) == max(expected, default=None)  # widest first


def dispersed_runs(default, n: int, rng):
    """n runs of the default scenario with dispersed plant, wind and K_Q (some leave Q early, at
    different times), the initial states drawn; one NaN initial state."""
    scenarios, states = [], []
    for _ in range(n):
        s = default.with_changes(
            plant=replace(default.plant, M=default.plant.M * rng.uniform(0.9, 1.1), m=rng.uniform(0.08, 0.12)),
            wind=replace(default.wind, force_uav=rng.uniform(0.0, 0.8)),
            limits=replace(default.limits, K_Q=rng.choice([2.5, 2.5, 2.2, 2.1])),
        )
        scenarios.append(s)
        states.append(s.initial.draw_with(rng))
    states[3] = states[3].copy()
    states[3][13] = math.nan
    return scenarios, np.array(states)


def lane_states(lanes, scenarios, states, duration=None):
    """The lane core's final driver states and last states of the runs (the plant's and the
    controller's), and their plans."""
    plans = [plan(s, duration) for s in scenarios]
    params = np.array([p.params for p in plans])
    states = np.ascontiguousarray([initial_state(s, x) for s, x in zip(scenarios, states, strict=True)], dtype=float)
    last = np.empty_like(states)
    return plans, _core.simulate_lanes(lanes, plans[0].step, plans[0].config, params, states, last), last


@pytest.mark.parametrize("lanes", sorted(CORES))
@pytest.mark.parametrize("control", ["continuous", "sampled"])
@pytest.mark.parametrize("controller", ["paper", "integral"])
def test_lane_core_agrees_with_the_scalar_core(default, rng, lanes, control, controller):
    base = replace(default, simulation=replace(default.simulation, control=control)).with_controller(controller)
    scenarios, states = dispersed_runs(base, 3 * lanes + 3, rng)
    plans, got, last = lane_states(lanes, scenarios, states)
    # run_metrics leaves each run's last state in its x
    finals = np.array([initial_state(s, x) for s, x in zip(scenarios, states, strict=True)])
    expected = [run_metrics(p, x) for p, x in zip(plans, finals, strict=True)]
    codes = [s["code"] for s in expected]
    assert len(set(codes)) >= 3 and codes[3] == am.simulation.NOT_FINITE  # completed, left_q, the NaN
    assert len({s["step"] for s in expected}) > 3  # runs end at different times
    for a, b in zip(got, expected, strict=True):
        assert (a["code"], a["step"], a["thrust_saturated"], a["count"]) == (
            b["code"],
            b["step"],
            b["thrust_saturated"],
            b["count"],
        )
        assert a["t"] == b["t"]
        ma, mb = metrics(a), metrics(b)
        for key in METRICS:
            assert (math.isnan(ma[key]) and math.isnan(mb[key])) or ma[key] == pytest.approx(mb[key], rel=1e-9), key


@pytest.mark.parametrize("lanes", sorted(CORES))
def test_lane_state_over_the_default_run(default, lanes):
    """The default run's last state on the lane core is the scalar core's to 1e-12."""
    _, (got,), last = lane_states(lanes, [default], default.initial.draw()[None])
    res = am.simulate(default, output_every=5000)
    assert got["code"] == res.status.code == am.simulation.COMPLETED and got["step"] == res.steps == 5000
    np.testing.assert_allclose(last[0], res.x[-1], rtol=0, atol=1e-12)
    assert not np.array_equal(last[0], res.x[-1])  # the vector math rounds differently: really the lane core


@pytest.mark.parametrize("lanes", sorted(CORES))
def test_a_run_does_not_depend_on_its_lane_or_neighbours(default, rng, lanes):
    """The same runs in another order, and a run alone with idle lanes, give the same bits."""
    scenarios, states = dispersed_runs(default, 2 * lanes + 1, rng)
    _, got, last = lane_states(lanes, scenarios, states, duration=4.0)
    order = rng.permutation(len(scenarios))
    _, shuffled, shuffled_last = lane_states(lanes, [scenarios[k] for k in order], states[order], duration=4.0)
    for i, k in enumerate(order):
        assert shuffled[i] == got[k]
        np.testing.assert_array_equal(shuffled_last[i], last[k])
    for k in (0, 3, len(scenarios) - 1):  # 3 is the NaN run: it stays in its lane
        _, (alone,), alone_last = lane_states(lanes, [scenarios[k]], states[k : k + 1], duration=4.0)
        assert alone == got[k]
        np.testing.assert_array_equal(alone_last[0], last[k])


def test_lane_plan_and_the_scalar_fallback(root, tmp_path, monkeypatch):
    campaign = load_campaign(root / "campaigns" / "wind_and_model_error.toml")
    assert lane_plan(campaign, 1) == (1, "scalar")
    widest = next(iter(CORES.items()), (1, "scalar"))
    assert lane_plan(campaign, None) == widest
    with pytest.raises(CampaignError, match="no 3-lane core"):
        lane_plan(campaign, 3)
    truth = load_campaign(root / "campaigns" / "truth_plant.toml")
    assert lane_plan(truth, None) == (1, "scalar")
    with pytest.raises(CampaignError, match="rk4 only: use --lanes 1"):
        lane_plan(truth, 8)
    monkeypatch.setenv("AMCG_NO_LANES", "1")  # a machine without the vector units
    assert lane_plan(campaign, None) == (1, "scalar")


def test_campaigns_on_the_lane_core(root, tmp_path):
    campaign = replace(load_campaign(root / "campaigns" / "wind_and_model_error.toml"), runs=70)
    campaign = replace(
        campaign,
        scenario=replace(
            campaign.scenario, simulation=replace(campaign.scenario.simulation, duration=3.0, transient=1.0)
        ),
    )
    scalar = run_campaign(campaign, workers=2, lanes=1, chunk_size=16)
    lanes = run_campaign(campaign, workers=2, chunk_size=9, out=tmp_path / "out", figures=False)
    again = run_campaign(campaign, workers=1, chunk_size=31)
    assert (lanes.lanes, lanes.instruction_set) == next(iter(CORES.items()), (1, "scalar"))
    meta = json.loads((tmp_path / "out" / "campaign.json").read_text())
    assert (meta["lanes"], meta["instruction_set"]) == (lanes.lanes, lanes.instruction_set)
    assert lanes.runs.equals(again.runs)  # bit-identical across workers and chunk sizes
    assert (lanes.runs["status"] == scalar.runs["status"]).all() and lanes.runs["failed"].equals(scalar.runs["failed"])
    for key in METRICS:
        np.testing.assert_allclose(lanes.runs[key], scalar.runs[key], rtol=1e-9)


def test_cli_lanes(root, tmp_path):
    import subprocess
    import sys

    cli = [sys.executable, "-m", "aerialmanip_cg.cli", "campaign", "wind_and_model_error", "--runs", "16", "--quiet"]
    bad = subprocess.run([*cli, "--lanes", "3", "--out", str(tmp_path / "a")], capture_output=True, text=True)
    assert bad.returncode == 2 and "no 3-lane core" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    one = subprocess.run(
        [*cli, "--lanes", "1", "--no-plots", "--out", str(tmp_path / "b")], capture_output=True, text=True
    )
    assert one.returncode in (0, 1) and "ran on the scalar core" in one.stdout, one.stderr


LANE_MAIN = """
#include <stdio.h>
#pragma GCC target("avx2,fma")
{code}
int main(void) {{
  double x[3][8], y[2][8], unused[1][8] = {{{{0}}}}, out0[4][8], out1[3][8];
  int i, l;
  for (l = 0; l < 8; ++l) {{
    for (i = 0; i < 3; ++i) if (scanf("%lf", &x[i][l]) != 1) return 2;
    for (i = 0; i < 2; ++i) if (scanf("%lf", &y[i][l]) != 1) return 2;
  }}
  tricky_lanes(x, y, unused, out0, out1);
  for (l = 0; l < 8; ++l) {{
    for (i = 0; i < 4; ++i) printf("%.17g ", out0[i][l]);
    for (i = 0; i < 3; ++i) printf("%.17g ", out1[i][l]);
  }}
  return 0;
}}
"""


@pytest.mark.skipif(4 not in CORES, reason="the lane core needs AVX2 and glibc's libmvec (setup.py)")
def test_lane_function_vectorizes_and_keeps_each_lane(tmp_path):
    """The emitter's lane form of a small function with shared subexpressions, a clip, sin and atan2:
    GCC vectorizes its loop, each lane equals the scalar function's value, a NaN stays in its lane."""
    from derive.c_emitter import emit_lane_function, lane_math_declarations

    x, y, unused = ca.SX.sym("x", 3), ca.SX.sym("y", 2), ca.SX.sym("unused", 1)
    s = ca.sin(x[0] * y[0])
    shared = s * x[1] + y[1]
    out0 = ca.vertcat(shared, shared * shared + s, 3.5, x[2])
    out1 = ca.vertcat(ca.fmin(ca.fmax(shared, -0.5), 0.5), shared, ca.atan2(out0[1], x[1]) / (1 + ca.cos(x[0] * y[0])))
    f = ca.Function("tricky", [x, y, unused], [out0, out1], ["x", "y", "unused"], ["out0", "out1"])
    code = "#include <math.h>\n" + lane_math_declarations() + "\n" + emit_lane_function(f, "tricky_lanes", "8").code
    src, exe = tmp_path / "t.c", tmp_path / "t"
    src.write_text(LANE_MAIN.format(code=code))
    built = subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O3",
            "-fno-math-errno",
            "-fno-trapping-math",
            "-fopenmp-simd",
            "-Wall",
            "-Werror",
            "-fopt-info-vec-optimized",
            str(src),
            "-lmvec",
            "-lm",
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "loop vectorized" in built.stderr
    rng = np.random.default_rng(8)
    inputs = rng.uniform(-2, 2, (8, 5))
    inputs[5, 1] = math.nan
    got = np.array(
        subprocess.run(
            [str(exe)], input=" ".join(map(repr, inputs.ravel().tolist())), capture_output=True, text=True, check=True
        ).stdout.split(),
        dtype=float,
    ).reshape(8, 7)
    for lane in range(8):
        expected = np.concatenate(
            [np.asarray(v, dtype=float).ravel() for v in f(inputs[lane, :3], inputs[lane, 3:], 0)]
        )
        if lane == 5:
            assert np.isnan(got[lane][[0, 1, 4, 5, 6]]).all() and got[lane][2] == 3.5
        else:
            np.testing.assert_allclose(got[lane], expected, rtol=1e-14, atol=1e-15)


@pytest.fixture(scope="module")
def vectorization_reports(root):
    """GCC's vectorization report of lanes_<isa>.c for both instruction sets, compiled side by side."""
    procs = {
        isa: subprocess.Popen(
            [
                "gcc",
                "-std=c99",
                "-O2",
                "-fno-math-errno",
                "-fopenmp-simd",
                "-DAMCG_LANE_BUILD=1",
                "-fopt-info-vec-optimized",
                "-c",
                str(root / f"aerialmanip_cg/_native/lanes_{isa}.c"),
                f"-I{root / 'generated'}",
                f"-I{root / 'aerialmanip_cg/_native'}",
                "-o",
                "/dev/null",
            ],
            stderr=subprocess.PIPE,
            text=True,
        )
        for isa in ("avx512", "avx2")
    }
    reports = {isa: proc.communicate()[1] for isa, proc in procs.items()}
    assert all(proc.returncode == 0 for proc in procs.values()), reports
    return reports


@pytest.mark.skipif(not CORES, reason="the lane core needs GCC on x86-64 with glibc's libmvec (setup.py)")
@pytest.mark.parametrize("isa", ["avx512", "avx2"])
def test_every_generated_lane_step_vectorizes(vectorization_reports, isa):
    """Each lane function of every pair's generated/amcg*_lanes.c compiles to one vectorized loop for both instruction
    sets: a new operation that GCC cannot if-convert or vectorize would silently make it scalar."""
    out = vectorization_reports[isa]
    # The compiled pairs' lane functions: a user's pair loaded earlier in this process adds its own.
    functions = sum(tuple(n.split("/")[:2]) in am.core.COMPILED_PAIRS for n in _core.lane_cores()[0][2])
    lane_loops = [
        line for line in out.splitlines() if re.search(r"amcg_(\w+_)?lanes\.c", line) and "loop vectorized" in line
    ]
    assert len(lane_loops) == functions, out
