"""The firmware controller units: strict C99, really single precision, safe on bad input, on the target ISA."""

import re
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

import aerialmanip_cg as am
from aerialmanip_cg.core import LAYOUTS

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wdouble-promotion", "-Werror"]
ARM = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2"]
UNITS = ("amcg", "amcg32")
# Every pair's units: the paper's keep the names above, arm A's with the paper's controller are
# amcg_A and amcg32_A, with controller C amcg_A_C and amcg32_A_C.
INTEGRAL_UNITS = (
    ("amcg_paper_integral", "amcg32_paper_integral"),
    ("amcg_hanging_integral", "amcg32_hanging_integral"),
)
ALL_UNITS = UNITS + ("amcg_hanging", "amcg32_hanging") + tuple(u for pair in INTEGRAL_UNITS for u in pair)
LIBM = {f"{name}{suffix}" for name in ("sin", "cos", "atan2", "sqrt", "ceil") for suffix in ("", "f")}
DOUBLE_SYMBOLS = {
    "sin",
    "cos",
    "tan",
    "atan2",
    "asin",
    "acos",
    "sqrt",
    "pow",
    "ceil",
    "floor",
    "fabs",
    "fmin",
    "fmax",
    "exp",
    "log",
}


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, check=True, **kw)


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return tmp_path_factory.mktemp("firmware")


@pytest.fixture(scope="module")
def arm_objects(root, build):
    assert shutil.which("arm-none-eabi-gcc"), "arm-none-eabi-gcc missing: run `make firmware-deps`"
    objs = {}
    for unit in ALL_UNITS:
        obj = build / f"{unit}_arm.o"
        run(
            [
                "arm-none-eabi-gcc",
                *STRICT,
                *ARM,
                "-fstack-usage",
                "-fcallgraph-info=su",
                f"-I{root / 'generated'}",
                "-c",
                str(root / "generated" / f"{unit}_controller.c"),
                "-o",
                str(obj),
            ],
            cwd=build,
        )
        objs[unit] = obj
    return objs


@pytest.mark.parametrize("unit", ALL_UNITS)
def test_host_compile_has_no_warnings(root, build, unit):
    res = run(
        [
            "gcc",
            *STRICT,
            "-O2",
            f"-I{root / 'generated'}",
            "-c",
            str(root / "generated" / f"{unit}_controller.c"),
            "-o",
            str(build / f"{unit}.o"),
        ]
    )
    assert res.stderr == ""


def worst_case_stack(callgraph: str, root: str) -> tuple[int, set[str]]:
    """Deepest stack from root in gcc's -fcallgraph-info=su graph, and the external functions
    (libm) on the way, whose own frames it cannot include."""
    frames = {t: int(b) for t, b in re.findall(r'node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes', callgraph)}
    calls: dict[str, set[str]] = {}
    for source, target in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', callgraph):
        calls.setdefault(source, set()).add(target)
    external: set[str] = set()

    def depth(f: str, seen: frozenset[str]) -> int:
        assert f not in seen, f"recursion through {f}: no static bound on the stack"
        if f not in frames:
            external.add(f)
            return 0
        return frames[f] + max((depth(g, seen | {f}) for g in calls.get(f, ())), default=0)

    return depth(root, frozenset()), external


def test_cross_compile_sizes_stack_and_symbols(arm_objects, build, firmware_report):
    undefined_in = {}
    for unit, obj in arm_objects.items():
        text, data, bss = (int(v) for v in run(["arm-none-eabi-size", str(obj)]).stdout.splitlines()[1].split()[:3])
        su = {
            line.split("\t")[0].split(":")[-1]: int(line.split("\t")[1])
            for line in obj.with_suffix(".su").read_text().splitlines()
        }
        assert all("dynamic" not in line for line in obj.with_suffix(".su").read_text().splitlines())
        worst, external = worst_case_stack(obj.with_suffix(".ci").read_text(), f"{unit}_controller_step")
        assert worst >= su[f"{unit}_controller_step"] + su[f"{unit}_controller_step_diagnostics"]
        firmware_report[f"{unit} Cortex-M4F"] = (
            f".text {text} B, .data {data} B, .bss {bss} B, worst-case stack "
            f"{worst} B plus the frames of what it calls outside the unit ({', '.join(sorted(external))})"
        )
        assert data == 0 and bss == 0  # no static mutable state
        undefined_in[unit] = set(run(["arm-none-eabi-nm", "-u", str(obj)]).stdout.split()) - {"U"}
        outside_libm = {s for s in undefined_in[unit] if not s.startswith("__aeabi_")} - LIBM
        assert not outside_libm, f"{unit} needs more than libm: {outside_libm}"
    for unit in (u for u in ALL_UNITS if u.startswith("amcg32")):  # the float units use no double arithmetic
        undefined = undefined_in[unit]
        assert not undefined & DOUBLE_SYMBOLS, undefined & DOUBLE_SYMBOLS
        assert not [s for s in undefined if s.startswith("__aeabi_d") or s.startswith("__aeabi_f2d")], undefined
        assert {"sinf", "cosf", "atan2f"} <= undefined


def test_sanitizer_fuzz(root, build, firmware_report):
    exe = build / "fuzz"
    run(
        [
            "gcc",
            "-std=c99",
            "-O1",
            "-g",
            "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all",
            f"-I{root / 'generated'}",
            str(root / "tests/firmware/fuzz.c"),
            str(root / "generated/amcg_controller.c"),
            str(root / "generated/amcg32_controller.c"),
            "-lm",
            "-o",
            str(exe),
        ]
    )
    res = subprocess.run([str(exe), "1000000"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr
    assert "iterations 1000000" in res.stdout
    firmware_report["fuzz"] = " ".join(res.stdout.split("\n")[1:]).strip()


def build_evaluator(root, build, units: tuple[str, str] = UNITS):
    """tests/firmware/eval_states.c on the double and float units named (the paper arm's by default)."""
    exe = build / f"eval_states_{units[0]}"
    macros = []
    if units != UNITS:  # eval_states.c includes the paper arm's units unless told otherwise
        macros = [f"-DUNIT_{k}={u}" for k, u in zip("DF", units, strict=True)]
        macros += [f'-DUNIT_HEADER_{k}="{u}_controller.h"' for k, u in zip("DF", units, strict=True)]
    run(
        [
            "gcc",
            *STRICT,
            "-O2",
            *macros,
            f"-I{root / 'generated'}",
            str(root / "tests/firmware/eval_states.c"),
            *(str(root / f"generated/{u}_controller.c") for u in units),
            "-lm",
            "-o",
            str(exe),
        ]
    )

    def evaluate(x, r, *gains):
        rows = "\n".join(" ".join(repr(float(v)) for v in [*xi, *ri]) for xi, ri in zip(x, r, strict=True))
        out = run([str(exe), *gains], input=f"{len(x)}\n{rows}\n").stdout.split("\n")[:-1]
        table = np.array([[float(v) for v in line.split()] for line in out])
        return table[:, 0].astype(int), table[:, 1:8], table[:, 8].astype(int), table[:, 9:16]

    return evaluate


@pytest.fixture(scope="module")
def evaluator(root, build):
    return build_evaluator(root, build)


def test_hanging_arm_units_are_its_controller_along_its_run(root, build, firmware_report):
    """The hanging arm's units (amcg_hanging, amcg32_hanging) carry scenarios/hanging.toml's values
    and compute the core's hanging controller along its run: double to 1e-12, float to 1e-4."""
    s = am.load_scenario("hanging")
    evaluate = build_evaluator(root, build, ("amcg_hanging", "amcg32_hanging"))
    res = am.simulate(s, output_every=5)
    code_d, u_d, code_f, u_f = evaluate(res.x, res.r)
    assert (code_d == 0).all() and (code_f == 0).all()
    expected = am.control(res.x, res.r, s.gains, s.plant, s.limits, arm="hanging")
    span = expected.max(axis=0) - expected.min(axis=0)
    assert np.abs(u_d - expected).max() <= 1e-12 * np.abs(expected).max()
    rel = np.abs(u_f - expected).max(axis=0) / span
    firmware_report["hanging arm: float vs core along its run (max |error| / range)"] = f"{rel.max():.1e}"
    assert rel.max() <= 1e-4
    straight = res.x[:1].copy()
    straight[0, 8] = 0.0  # elbow straight: J singular for this arm too
    assert evaluate(straight, res.r[:1])[0][0] == 3


@pytest.mark.parametrize("units", INTEGRAL_UNITS, ids=lambda u: u[0])
def test_integral_units_keep_their_states_as_the_sampled_run_does(root, build, units, firmware_report):
    """The integral controller's units, each with its state struct owned by the caller and stepped
    by the control period, along the core's sampled run: u and the integrators after each step
    are the run's, double to 1e-12, float to 1e-4 of their range."""
    arm = units[0].split("_")[1]
    s = am.load_scenario("integral" if arm == "paper" else "hanging").with_controller("integral")
    s = replace(s, simulation=replace(s.simulation, control="sampled", duration=6.0))
    res = am.simulate(s, output_every=1)
    exe = build / f"eval_{units[0]}"
    macros = [f"-DUNIT_{k}={u}" for k, u in zip("DF", units, strict=True)]
    macros += [f'-DUNIT_HEADER_{k}="{u}_controller.h"' for k, u in zip("DF", units, strict=True)]
    sources = [str(root / f"generated/{u}_controller.c") for u in units]
    run(
        [
            "gcc",
            *STRICT,
            "-O2",
            *macros,
            f"-I{root / 'generated'}",
            str(root / "tests/firmware/eval_integral.c"),
            *sources,
            "-lm",
            "-o",
            str(exe),
        ]
    )
    rows = "\n".join(" ".join(repr(float(v)) for v in [*x, *r]) for x, r in zip(res.x, res.r, strict=True))
    out = run([str(exe)], input=f"{len(res.x)} {s.simulation.step!r}\n{rows}\n").stdout.splitlines()
    table = np.array([[float(v) for v in line.split()] for line in out])
    code_d, u_d, c_d = table[:, 0], table[:, 1:8], table[:, 8:11]
    code_f, u_f, c_f = table[:, 11], table[:, 12:19], table[:, 19:22]
    assert (code_d == 0).all() and (code_f == 0).all()
    assert np.abs(u_d - res.u).max() <= 1e-12 * np.abs(res.u).max()
    assert np.abs(c_d[:-1] - res.controller_states[1:]).max() <= 1e-12 * np.abs(res.controller_states).max()
    u_rel = (np.abs(u_f - res.u).max(axis=0) / np.ptp(res.u, axis=0)).max()
    c_rel = (np.abs(c_f[:-1] - res.controller_states[1:]).max(axis=0) / np.ptp(res.controller_states, axis=0)).max()
    firmware_report[f"{units[1]}: float vs the core's sampled run (max |error| / range)"] = (
        f"u {u_rel:.1e}, integrators {c_rel:.1e}"
    )
    assert u_rel <= 1e-4 and c_rel <= 1e-4


def test_downward_v_c_is_an_error_with_the_safe_output(default, evaluator):
    """UAV 5 m above p* with kappa_z saturated at lambda2 = 20 N > (M + m) g: v_c points down."""
    x = default.initial.nominal[None]
    r = default.reference.at_rest()
    r[9:12] = [0.0, 0.0, -5.0]
    code, u, code_f, u_f = evaluator(x, r[None], "eps=1", "lambda2_star=20", "eps_bar=0.01")
    hover = (default.plant.M + default.plant.m) * default.plant.g
    assert code[0] == code_f[0] == 6
    assert np.array_equal(u[0], [0, 0, 0, hover, 0, 0, 0]) and u_f[0, 3] == pytest.approx(hover, rel=1e-6)
    code, _, code_f, _ = evaluator(x, r[None])  # the default gains: lambda2 = 0.5 N, v_c stays up
    assert code[0] == code_f[0] == 0


@pytest.fixture(scope="module")
def check_params(root, build):
    """tests/firmware/check_params.c as C (gcc) and as C++ (g++), both linked against gcc-built units."""
    objects = []
    for unit in ("amcg_controller", "amcg32_controller"):
        obj = build / f"{unit}.o"
        run(["gcc", *STRICT, "-O2", f"-I{root / 'generated'}", "-c", str(root / f"generated/{unit}.c"), "-o", str(obj)])
        objects.append(str(obj))
    source = str(root / "tests/firmware/check_params.c")
    exe_c, exe_cpp = build / "check_params", build / "check_params_cpp"
    run(["gcc", *STRICT, f"-I{root / 'generated'}", source, *objects, "-lm", "-o", str(exe_c)])
    cxx = ["g++", "-x", "c++", "-std=c++11", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{root / 'generated'}"]
    run([*cxx, source, "-x", "none", *objects, "-lm", "-o", str(exe_cpp)])
    return exe_c, exe_cpp


# (the field of amcg_params, its value, the scenario line that holds the same value)
BAD_PARAMS = [
    ("J_yy=-0.0082", r"^J_uav = .*$", "J_uav = [[0.0082, 0.0, 0.0], [0.0, -0.0082, 0.0], [0.0, 0.0, 0.0164]]"),
    ("J_xy=0.01", r"^J_uav = .*$", "J_uav = [[0.0082, 0.01, 0.0], [0.01, 0.0082, 0.0], [0.0, 0.0, 0.0164]]"),
    ("K_Q=0.5", r"^K_Q = .*$", "K_Q = 0.5"),
    ("M=-1.05", r"^M = .*$", "M = -1.05"),
    ("eps=0", r"^eps = .*$", "eps = 0.0"),
    ("v_c_min=-1", r"^v_c_min = .*$", "v_c_min = -1.0"),
]


@pytest.mark.parametrize("field, pattern, line", BAD_PARAMS)
def test_params_check_refuses_what_load_scenario_refuses(root, tmp_path, check_params, field, pattern, line):
    text = re.sub(pattern, line, (root / "scenarios/default.toml").read_text(), count=1, flags=re.M)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(am.ScenarioError):
        am.load_scenario(path)
    for exe in check_params:
        assert run([str(exe), field]).stdout.split() == ["2", "2"], exe


def test_cpp_caller_links_the_c_units(check_params):
    """extern "C" in the headers: a C++ program calls the gcc-built units (and accepts the defaults)."""
    for exe in check_params:
        assert run([str(exe)]).stdout.split() == ["0", "0"]


def test_gyro_rates_become_euler_rates(root, build, rng):
    """amcg_theta_dot_from_body_rates against the independent Omega of tests/oracle.py; the
    singular pitch and non-finite input get their codes and a zero output."""
    from oracle import euler_rates

    exe = build / "body_rates"
    run(
        [
            "gcc",
            *STRICT,
            "-O2",
            f"-I{root / 'generated'}",
            str(root / "tests/firmware/body_rates.c"),
            str(root / "generated/amcg_controller.c"),
            str(root / "generated/amcg32_controller.c"),
            "-lm",
            "-o",
            str(exe),
        ]
    )
    theta = rng.uniform([-1.2, -1.4, -3.1], [1.2, 1.4, 3.1], (200, 3))
    omega = rng.normal(0, 2.0, (200, 3))
    rows = np.vstack([np.hstack([theta, omega]), [0.1, np.pi / 2, 0.2, 1, 1, 1], [np.nan, 0, 0, 1, 1, 1]])
    text = "\n".join(" ".join(repr(float(v)) for v in r) for r in rows)
    out = np.array(
        [
            [float(v) for v in line.split()]
            for line in run([str(exe)], input=f"{len(rows)}\n{text}\n").stdout.splitlines()
        ]
    )
    expected = np.array([np.linalg.solve(euler_rates(t), w) for t, w in zip(theta, omega, strict=True)])
    assert (out[:200, 0] == 0).all() and (out[:200, 4] == 0).all()
    np.testing.assert_allclose(out[:200, 1:4], expected, rtol=1e-12, atol=1e-12)
    scale = np.abs(expected).max(axis=1, keepdims=True)
    assert (np.abs(out[:200, 5:8] - expected) / scale).max() < 2e-4  # float, with 1/cos pitch up to 6
    assert out[200, 0] == out[200, 4] == 7 and not out[200, [1, 2, 3, 5, 6, 7]].any()
    assert out[201, 0] == out[201, 4] == 1 and not out[201, [1, 2, 3, 5, 6, 7]].any()


def test_params_default_are_default_toml(default, evaluator):
    x = default.initial.draw()[None]
    r = default.reference.at_rest()[None]
    code, u, _, _ = evaluator(x, r)
    assert code[0] == 0
    np.testing.assert_allclose(
        u[0], am.control(x[0], r[0], default.gains, default.plant, default.limits), rtol=1e-13, atol=1e-13
    )


def test_error_codes_and_safe_output(default, evaluator):
    x0 = default.initial.draw()
    r0 = default.reference.at_rest()
    xs, rs = [], []
    nan_x = x0.copy()
    nan_x[4] = np.nan
    xs.append(nan_x), rs.append(r0)  # 1: input not finite
    straight = x0.copy()
    straight[8] = 0.0
    xs.append(straight), rs.append(r0)  # 3: elbow straight, J singular
    falling = r0.copy()
    p = default.plant
    falling[8] = -p.g * (p.M + p.m) / p.m  # p_e*'' cancels the weight: v_c -> 0
    xs.append(x0), rs.append(falling)  # 4: |v_c| below v_c_min
    code_d, u_d, code_f, u_f = evaluator(np.array(xs), np.array(rs))
    assert list(code_d) == [1, 3, 4] and list(code_f) == [1, 3, 4]
    hover = min((p.M + p.m) * p.g, default.limits.T_max)
    for u in (*u_d, *u_f):
        np.testing.assert_allclose(u, [0, 0, 0, hover, 0, 0, 0], rtol=1e-6)


def test_single_precision_accuracy_along_the_default_run(default, evaluator, firmware_report):
    res = am.simulate(default, output_every=1)
    code_d, u_d, code_f, u_f = evaluator(res.x, res.r)
    assert (code_d == 0).all() and (code_f == 0).all()
    span = u_d.max(axis=0) - u_d.min(axis=0)
    rel = np.abs(u_f - u_d).max(axis=0) / span
    firmware_report["float vs double along the default run (max |error| / range)"] = " ".join(
        f"{n} {v:.1e}" for n, v in zip(LAYOUTS["input"], rel, strict=True)
    )
    assert rel.max() <= 1e-4


def example_summary(exe, steps, scenario_file):
    out = run([str(exe), str(steps), str(scenario_file)]).stdout
    return {line.split()[0]: np.array([float(v) for v in line.split()[1:]]) for line in out.splitlines()}


def test_firmware_example_matches_simulate(root, default, firmware_report):
    run(["make", "-s", "firmware-example", f"PY={sys.executable}"], cwd=root)
    sampled = replace(default, simulation=replace(default.simulation, control="sampled"))
    res = am.simulate(sampled, output_every=1)
    after = res.t >= default.simulation.transient - 1e-9
    ee = np.linalg.norm(res.end_effector_error[after], axis=1)
    steps = res.steps
    double = example_summary(root / "build/firmware-example", steps, root / "build/firmware_scenario.txt")
    single = example_summary(root / "build/firmware-example-f32", steps, root / "build/firmware_scenario.txt")
    apart = max(
        np.abs(double["p_final"] - res.x[-1, 0:3]).max(),
        np.abs(double["p_e_final"] - res.p_e[-1]).max(),
        abs(double["ee_error_max"][0] - ee.max()),
        abs(double["ee_error_rms"][0] - np.sqrt(np.mean(ee**2))),
    )
    assert apart < 1e-9
    extra = single["ee_error_max"][0] - double["ee_error_max"][0]
    firmware_report["firmware example"] = (
        f"double controller vs simulate(control='sampled'): {apart:.1e} m apart; float controller in the loop:"
        f" end-effector error max {single['ee_error_max'][0] * 1e3:.6f} mm vs"
        f" {double['ee_error_max'][0] * 1e3:.6f} mm in double ({extra * 1e3:+.2e} mm)"
    )
    assert extra < 1e-3


def test_single_precision_on_emulated_cortex_m4f(root, evaluator, firmware_report):
    assert shutil.which("qemu-system-arm"), "qemu-system-arm missing: run `make firmware-deps`"
    run(["make", "-s", "build/firmware-qemu.elf", f"PY={sys.executable}"], cwd=root)
    size = run(["arm-none-eabi-size", str(root / "build/firmware-qemu.elf")]).stdout.splitlines()[1].split()
    out = subprocess.run(
        [
            "qemu-system-arm",
            "-M",
            "mps2-an386",
            "-nographic",
            "-semihosting-config",
            "enable=on,target=native",
            "-kernel",
            str(root / "build/firmware-qemu.elf"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0 and out.stdout.rstrip().endswith("done"), out.stdout[-500:] + out.stderr
    rows = [line.split() for line in out.stdout.splitlines() if line.startswith("row")]
    codes = np.array([int(r[3]) for r in rows])
    u_arm = np.array([[np.frombuffer(bytes.fromhex(h)[::-1], dtype=np.float32)[0] for h in r[4:11]] for r in rows])
    header = (root / "build/qemu_states.h").read_text()
    tables = (
        re.findall(r"\{([^{}]*)\}", header.split("recorded_r")[0]),
        re.findall(r"\{([^{}]*)\}", header.split("recorded_r")[1]),
    )
    x, r = ([[float(v.rstrip("f")) for v in row.split(",")] for row in t] for t in tables)
    code_d, u_d, _, _ = evaluator(np.array(x), np.array(r))
    assert (codes == 0).all() and (code_d == 0).all() and len(rows) == len(x)
    span = u_d.max(axis=0) - u_d.min(axis=0)
    rel = np.abs(u_arm - u_d).max(axis=0) / span
    firmware_report["QEMU mps2-an386 vs host double (max |error| / range)"] = (
        f"{rel.max():.1e}; image .text {size[0]} B, .data {size[1]} B, .bss {size[2]} B"
    )
    assert rel.max() <= 1e-4
