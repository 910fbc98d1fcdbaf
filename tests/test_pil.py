"""Processor-in-the-loop: the firmware unit on an emulated Cortex-M4F in closed loop (aerialmanip_cg/pil/).

What holds it to something other than itself:
- the loop (plant on the host, the unit outside the core) with the double unit on the host is the
  compiled driver's sampled run (`simulate`, control = "sampled") bit for bit, on the truth plant
  with links, rotors, noise and delay, and with a controller that keeps states;
- the instruction counts of the block hook are those of a hook on every instruction, and those of
  capstone's decoding of the same code;
- Unicorn and QEMU (`make firmware-qemu`, a second emulator and a second image) give the same
  bits of u on the same recorded inputs;
- the cycle bounds are the Cortex-M4 TRM's numbers for instructions assembled by arm-none-eabi-as;
- the stack measured lies below the static bound, and that bound above gcc's own call-graph bound.
"""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import aerialmanip_cg as am
from aerialmanip_cg.builtin import resolve
from aerialmanip_cg.core import controller_states
from aerialmanip_cg.pil import emulator, image, loop, run, timing

EXE = str(Path(sys.executable).parent / "aerialmanip-cg")


@pytest.fixture(scope="module")
def default_unit(root, tmp_path_factory):
    """The shipped float unit (generated/, the values of default.toml) and its images."""
    folder = tmp_path_factory.mktemp("pil_units")
    unit = image.Unit(root / "generated", "amcg32", False)
    images = {}
    for toolchain in ("zig", "gcc"):
        (folder / toolchain).mkdir()
        images[toolchain] = image.build(unit, folder / toolchain, toolchain)
    return unit, images


@pytest.mark.parametrize("name", ["truth", "integral", "model_error"])
def test_the_loop_with_the_double_unit_on_the_host_is_simulate_bit_for_bit(name, tmp_path):
    """The double unit in pil's loop flies the compiled driver's sampled run exactly: the loop's
    sampling, sensing (noise and delay), rotors, links, controller states, guards and metrics."""
    path = resolve(name, "scenarios")
    s = am.load_scenario(path)
    unit = run._units(s, path, tmp_path / "units", double=True)
    (tmp_path / "host").mkdir()
    host = emulator.Host(image.host_library(unit, tmp_path / "host"), "double", len(controller_states(s.controller)))
    flight = loop.fly(s, host, duration=4.0).result
    model = run._model(s, 4.0, None).result
    assert flight.status == model.status and len(flight.t) == len(model.t) == 1001
    for field in ("x", "u", "w", "r", "diagnostics", "rotors", "rotor_commands", "measured", "controller_states"):
        a, b = getattr(flight, field), getattr(model, field)
        assert (a is None) == (b is None), field
        if a is not None:
            assert np.array_equal(a, b), (field, np.abs(a - b).max())
    assert flight.metrics == model.metrics and flight.guard_margins == model.guard_margins
    assert flight.rotor_saturated_steps == model.rotor_saturated_steps


def test_instruction_counts_are_exact_and_repeatable(root, default_unit):
    """Two targets on the same inputs count the same. A step's count is the instructions the core
    issues: those a hook on every instruction reports, and those inside an IT block whose condition
    failed, which QEMU's translator skips (and the hook with it) but a Cortex-M4 issues as a
    one-cycle no-op. Nothing else differs, instruction by instruction."""
    from collections import Counter

    from capstone import arm
    from unicorn import UC_HOOK_BLOCK, UC_HOOK_CODE

    unit, images = default_unit
    s = am.load_scenario("default")
    flights = []
    for _ in range(2):
        target = emulator.Target(images["zig"].elf, "float", 0)
        loop.fly(s, target, duration=0.4)
        flights.append([(c.instructions, c.cycles_lower, c.cycles_upper) for c in target.costs])
    assert flights[0] == flights[1] and len(flights[0]) == 101
    hooked, blocks = Counter(), []
    target._hook(UC_HOOK_CODE, lambda uc, a, size, d: hooked.update([a]))
    target._hook(UC_HOOK_BLOCK, lambda uc, a, size, d: blocks.append((a, size)))
    x = s.initial.draw(None).astype(np.float32)
    r = loop._Plant(s).at(0.0)[0]
    target.step(x, r, s.simulation.step)
    issued, insn_at = Counter(), {}
    for a, size in blocks:
        if target.function_at(a) in image.HARNESS_FUNCTIONS:
            continue
        for insn in timing.disassembler().disasm(bytes(target.uc.mem_read(a, size)), a):
            issued[insn.address] += 1
            insn_at[insn.address] = insn
    assert target.costs[-1].instructions == sum(issued.values())
    skipped = 0
    for address, n in issued.items():
        assert hooked[address] <= n
        if hooked[address] < n:
            insn = insn_at[address]
            assert insn.cc not in (arm.ARM_CC_AL, arm.ARM_CC_INVALID) and not insn.mnemonic.startswith("b"), insn
            skipped += n - hooked[address]
    own = sum(n for a, n in hooked.items() if target.function_at(a) not in image.HARNESS_FUNCTIONS)
    assert own + skipped == target.costs[-1].instructions and skipped < 0.05 * own
    traced = target.trace(x, r, 0.004, np.zeros(0), images["zig"].unit_functions)
    assert sum(n for n, _ in traced.routines.values()) == target.costs[-1].instructions  # the trace keeps no cost
    own = sum(n for f, (n, _) in traced.routines.items() if f in images["zig"].unit_functions)
    assert sum(traced.unit_instructions.values()) == own


def test_unicorn_and_qemu_give_the_same_bits(root, default_unit):
    """The recorded inputs of `make firmware-qemu` through the gcc image on Unicorn: u bit for bit
    as QEMU's mps2-an386 computes it from its own image (newlib, semihosting)."""
    assert shutil.which("qemu-system-arm"), "qemu-system-arm missing: run `make firmware-deps`"
    subprocess.run(["make", "-s", "build/firmware-qemu.elf", f"PY={sys.executable}"], cwd=root, check=True)
    out = subprocess.run(
        ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-semihosting-config", "enable=on,target=native",
         "-kernel", str(root / "build/firmware-qemu.elf")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    rows = [line.split() for line in out.stdout.splitlines() if line.startswith("row")]
    header = (root / "build/qemu_states.h").read_text()
    x_text, r_text = header.split("recorded_r")
    tables = [[[float(v.rstrip("f")) for v in row.split(",")] for row in re.findall(r"\{([^{}]*)\}", t)]
              for t in (x_text, r_text)]  # fmt: skip
    x, r = (np.array(t, dtype=np.float32) for t in tables)
    assert len(rows) == len(x) == 200
    target = emulator.Target(default_unit[1]["gcc"].elf, "float", 0)
    assert target.reset() == 0
    for k, row in enumerate(rows):
        code, u, _ = target.step(x[k], r[k], 0.004)
        bits = [f"{b:08x}" for b in u.astype(np.float32).view(np.uint32)]
        assert (code, bits) == (int(row[3]), row[4:11]), k


# Instructions assembled by arm-none-eabi-as and their cycles in the Cortex-M4 TRM (ARM DDI 0439B,
# tables 3-1 and 7-1): (lower, upper), P = 1..3 the refill of a taken branch.
TRM = [
    ("vadd.f32 s0, s1, s2", (1, 1)),
    ("vmla.f32 s0, s1, s2", (3, 3)),
    ("vfma.f32 s0, s1, s2", (3, 3)),
    ("vdiv.f32 s0, s1, s2", (14, 14)),
    ("vsqrt.f32 s0, s1", (14, 14)),
    ("vldr s0, [r0]", (1, 2)),  # 2, or 1 pipelined with a neighbouring load
    ("vpush {d8, d9}", (5, 5)),  # 1 + N, N = 4 words
    ("vmov r0, r1, d0", (2, 2)),
    ("push {r4, r5, r6, r7, lr}", (6, 6)),
    ("ldr r0, [r1]", (1, 2)),
    ("ldrd r0, r1, [r2]", (2, 3)),
    ("sdiv r0, r1, r2", (2, 12)),
    ("mul r0, r1, r2", (1, 1)),
    ("it eq", (0, 1)),
    ("moveq r0, r1", (1, 1)),
    ("beq.w 0f", (1, 4)),  # not taken: 1; taken: 1 + P
    ("0: b.w 1f", (2, 4)),
    ("1: bl 2f", (2, 4)),
    ("2: pop {r4, pc}", (4, 6)),  # 1 + N + P
    ("bx lr", (2, 4)),
]


def test_cycle_bounds_are_the_trms(tmp_path):
    assert shutil.which("arm-none-eabi-as"), "arm-none-eabi-as missing: run `make firmware-deps`"
    src = tmp_path / "t.s"
    src.write_text(".syntax unified\n.thumb\n" + "".join(f"{line}\n" for line, _ in TRM))
    obj = tmp_path / "t.o"
    subprocess.run(["arm-none-eabi-as", "-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", str(src), "-o", str(obj)], check=True)
    from elftools.elf.elffile import ELFFile

    with open(obj, "rb") as f:
        code = ELFFile(f).get_section_by_name(".text").data()
    insns = list(timing.disassembler().disasm(code, 0))
    assert len(insns) == len(TRM)
    assert [timing.cycles(i) for i in insns] == [c for _, c in TRM]
    whole = timing.block(code, 0)
    assert (whole.instructions, whole.cycles_lower, whole.cycles_upper) == (
        len(TRM),
        sum(c[0] for _, c in TRM),
        sum(c[1] for _, c in TRM),
    )


def test_the_stack_lies_below_its_static_bound(root, default_unit, tmp_path):
    """Measured high-water mark <= the bound read off the image; and that bound, libm included, is
    at least gcc's own worst case for the unit alone (-fcallgraph-info=su, tests/test_firmware.py)."""
    _, images = default_unit
    s = am.load_scenario("default")
    for toolchain, built in images.items():
        target = emulator.Target(built.elf, "float", 0)
        loop.fly(s, target, duration=1.0)
        measured = max(c.stack_bytes for c in target.costs)
        bound = target.static_stack()
        assert bound is not None and 0 < measured <= bound, toolchain
    su = tmp_path / "u.o"
    subprocess.run(
        ["arm-none-eabi-gcc", *image.GCC_TARGET, "-O2", "-std=c99", "-fstack-usage", f"-I{root / 'generated'}", "-c",
         str(root / "generated/amcg32_controller.c"), "-o", str(su)], check=True, cwd=tmp_path,
    )  # fmt: skip
    frames = {m[0]: int(m[1]) for m in re.findall(r":(\w+)\t(\d+)\t", (tmp_path / "u.su").read_text())}
    gcc_bound = frames["amcg32_controller_step_diagnostics"]
    target = emulator.Target(images["gcc"].elf, "float", 0)
    assert target.static_stack() >= gcc_bound


def test_pil_through_main(tmp_path, capsys):
    """`aerialmanip-cg pil default` as a user types it: the report's keys, the flight on the target
    within the float unit's accuracy of the host's and of the model's, the same verdict, the files."""
    import json

    from aerialmanip_cg.pil.report import text

    out = tmp_path / "pil"
    code, stdout, err = run_cli(["pil", "default", "--duration", "2", "--out", out, "--json", "--clock", "80"], capsys)
    assert code == 0, err
    s = json.loads(stdout)
    assert json.loads((out / "pil.json").read_text()) == s
    printed = text(s)
    assert "instructions per step" in printed and "same verdict: yes" in printed
    assert "flags: -target thumb-linux-musleabihf -mcpu=cortex_m4+vfp4d16sp" in printed
    ins = s["instructions_per_step"]
    assert ins["min"] <= ins["median"] <= ins["max"] and 0 <= ins["max_step"] < s["steps"] == 501
    assert "+" in ins["why"] and "sinf" in s["by_routine"] and s["by_routine"]["sinf"]["calls"] > 0
    assert s["by_function"] and sum(s["by_kind"].values()) == pytest.approx(
        np.mean(np.load(out / "results.npz")["instructions"])
    )
    assert 0 < s["stack_bytes"] <= s["stack_static_bytes"]
    assert (
        s["image_bytes"]["text"] > 0 and s["build"]["toolchain"] == "zig" and "-fno-math-errno" in s["build"]["flags"]
    )
    cyc = s["cycles_per_step"]
    assert cyc["lower"]["max"] <= cyc["upper"]["max"]
    assert s["max_rate_hz"] == pytest.approx(0.5 * 80e6 / cyc["upper"]["max"])
    # the float unit's documented accuracy: 1e-4 of each output's range along the run (docs/firmware.md)
    u = np.load(out / "results.npz")["u"]
    span = u.max(axis=0) - u.min(axis=0)
    for d in (s["difference"], s["model_difference"]):
        assert max(d["by_input"][n] / max(span[i], 1e-9) for i, n in enumerate(am.core.LAYOUTS["input"])) <= 1e-4
        assert d["x"] < 1e-4
    assert s["same_verdict"] and s["same_verdict_as_model"]
    npz = np.load(out / "results.npz")
    assert npz["instructions"].shape == (501,) and npz["x"].shape == (501, 18) and (npz["unit_code"] == 0).all()
    assert sorted(p.name for p in out.iterdir()) == ["pil.json", "pil_instructions.png", "results.npz"]


def test_pil_errors_are_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    (tmp_path / "bs23.toml").write_text(
        (Path(resolve("default", "scenarios"))).read_text().replace('integrator = "rk4"', 'integrator = "bs23"')
    )
    code, _, err = run_cli(["pil", tmp_path / "bs23.toml"], capsys)
    assert code == 2 and 'integrator = "rk4"' in err and "Traceback" not in err
    code, _, err = run_cli(["pil", "default", "--toolchain", "gcc", "--libm", "compiler-rt"], capsys)
    assert code == 2 and "not a libm of the gcc toolchain" in err
    code, _, err = run_cli(["pil", "default", "--budget", "1.5"], capsys)
    assert code == 2 and "a fraction of the period" in err
    monkeypatch.setitem(sys.modules, "unicorn", None)
    code, _, err = run_cli(["pil", "default"], capsys)
    assert code == 2 and "pip install 'aerialmanip-cg[pil]'" in err and len(err.strip().splitlines()) == 1


def test_a_fault_on_the_target_names_the_address_and_the_function(default_unit, tmp_path):
    """An undefined instruction in the unit's step: the fault says where, in which function."""
    built = default_unit[1]["gcc"]
    target = emulator.Target(built.elf, "float", 0)
    entry = target.symbols["amcg32_controller_step_diagnostics"] & ~1
    target.uc.mem_write(entry, b"\x00\xde")  # udf #0
    target.reset()
    with pytest.raises(emulator.TargetFault, match=rf"at {entry:#010x} in amcg32_controller_step_diagnostics"):
        target.step(np.zeros(18), np.zeros(13), 0.004)


def test_ctrl_c_exits_130_and_leaves_no_output(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = tmp_path / "out"
    proc = subprocess.Popen([EXE, "pil", "default", "--out", str(out)], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    time.sleep(10)  # inside the flight on the target (the units take about 5 s): nothing is written before the end
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (err, proc.stdout.read() if proc.stdout else "")
    assert "interrupted" in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_a_run_that_leaves_q_stops_on_the_target_as_in_the_model(root, tmp_path, capsys):
    """A cliff: K_Q = 2.1 puts the default run out of Q at t = 2.716 s. On the target it stops there
    too (the float unit may see it a step earlier), by the same guard; exit 1."""
    text = (root / "scenarios" / "default.toml").read_text()
    scenario = tmp_path / "tight.toml"
    scenario.write_text(re.sub(r"(?m)^K_Q = [0-9.]+", "K_Q = 2.1", text, count=1))
    import json

    code, stdout, err = run_cli(["pil", scenario, "--duration", "4", "--json"], capsys)
    assert code == 1, err
    s = json.loads(stdout)
    v = s["verdict"]
    assert v["target"]["status"] == v["host"]["status"] == v["model"]["status"] == "left_q"
    assert v["model"]["t_end"] == pytest.approx(2.716)
    assert abs(v["target"]["t_end"] - v["model"]["t_end"]) <= 0.004 + 1e-9
    assert s["same_verdict"] and s["same_verdict_as_model"]
    assert s["model_difference"]["u"] < 1e-3  # the safe output of a step that failed is not compared


def test_a_unit_that_does_not_compile_says_why(root, tmp_path):
    folder = tmp_path / "unit"
    folder.mkdir()
    shutil.copy(root / "generated" / "amcg32_controller.h", folder)
    source = (root / "generated" / "amcg32_controller.c").read_text()
    (folder / "amcg32_controller.c").write_text(source.replace("return AMCG32_OK;", "return AMCG32_OK", 1))
    (tmp_path / "build").mkdir()
    with pytest.raises(image.ToolchainError, match=r"compiling amcg32_controller.c with zig cc failed .*error"):
        image.build(image.Unit(folder, "amcg32", False), tmp_path / "build", "zig")


def test_every_toolchain_libm_and_precision_through_main(capsys):
    """--toolchain gcc with the double unit, --budget and --seed; --libm newlib with zig's clang.
    newlib's single-precision sinf makes the float step far shorter than compiler-rt's."""
    import json

    code, stdout, err = run_cli(
        ["pil", "default", "--duration", "1", "--toolchain", "gcc", "--double", "--budget", "0.25", "--seed", "3",
         "--json"], capsys,
    )  # fmt: skip
    assert code == 0, err
    s = json.loads(stdout)
    assert (
        s["build"]["toolchain"] == "gcc"
        and s["build"]["libm"] == "newlib"
        and "arm-none-eabi-gcc" in s["build"]["compiler"]
    )
    assert s["by_kind"]["runtime"] > s["by_kind"]["unit"]  # software double on a single-precision FPU
    assert s["max_rate_hz"] == pytest.approx(0.25 * 168e6 / s["cycles_per_step"]["upper"]["max"])
    assert s["difference"]["x"] < 1e-12 and s["same_verdict"]
    code, stdout, err = run_cli(["pil", "default", "--duration", "1", "--libm", "newlib", "--json"], capsys)
    assert code == 0, err
    s = json.loads(stdout)
    assert s["build"]["toolchain"] == "zig" and s["build"]["libm"] == "newlib"
    assert s["instructions_per_step"]["max"] < 2500 and s["by_routine"]["sinf"]["per_call"] < 100


def test_a_missed_requirement_is_exit_1_and_named(root, tmp_path, capsys):
    """The run completes, but after the transient the end-effector strays beyond a 0.1 mm bound."""
    text = (root / "scenarios" / "default.toml").read_text()
    scenario = tmp_path / "strict.toml"
    scenario.write_text(re.sub(r"(?m)^ee_error_max = [0-9.]+", "ee_error_max = 0.0001", text, count=1))
    code, stdout, err = run_cli(["pil", scenario, "--duration", "6"], capsys)
    assert code == 1, err
    assert "target: FAILED [requirements]: ee_error_max" in stdout and "same verdict: yes" in stdout


def test_the_why_of_a_longer_step_names_the_units_own_lines(root, default_unit):
    """A step the Q guard refuses (cond J > K_Q) against one it lets through: the one let through runs
    the unit's later checks, and the why names their lines of generated C."""
    from aerialmanip_cg.pil.report import _unit_lines

    unit, images = default_unit
    built = images["zig"]
    s = am.load_scenario("default")
    target = emulator.Target(built.elf, "float", 0)
    target.reset()
    x, r = s.initial.draw(None), loop._Plant(s).at(0.0)[0]
    straight = x.copy()
    straight[6:9] = [0.0, 0.0, 0.0]  # the elbow straight: J singular, outside Q
    through = target.trace(x, r, 0.004, np.zeros(0), built.unit_functions)
    refused = target.trace(straight, r, 0.004, np.zeros(0), built.unit_functions)
    assert target.step(straight, r, 0.004)[0] == 3
    why = _unit_lines(through, refused, image.source_lines(built.elf, unit.source), unit.source)
    assert "amcg32_controller.c:" in why and "v_c_min" in why, why
