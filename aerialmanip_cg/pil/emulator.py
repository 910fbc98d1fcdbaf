"""The image on an emulated Cortex-M4 (Unicorn's model of the core, FPv4-SP included), and the same
harness on the host: one interface, `Harness`, so that the loop cannot tell them apart.

The emulator counts instructions exactly: a hook at the start of every translated block adds the
block's instructions (decoded once, aerialmanip_cg/pil/timing.py), so a step's count is the sum over
the blocks it ran, by function, and the same in every run. The stack is painted before each step;
the lowest word no longer paint after it is the step's high-water mark.
"""

import bisect
import ctypes
import os
import signal
import threading
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aerialmanip_cg.core import LAYOUTS
from aerialmanip_cg.pil import timing
from aerialmanip_cg.pil.image import CODE_BASE, CODE_SIZE, HARNESS_FUNCTIONS, RAM_BASE, RAM_SIZE, STACK_SIZE

RETURN = CODE_BASE + CODE_SIZE - 16  # a bkpt the calls return to; never part of the image
PAINT = b"\xa5"
STEP_TIMEOUT_US = 20_000_000  # one step that runs 20 s has looped


class TargetFault(ValueError):
    """The code on the target faulted or did not return; the message names the address and function."""


@dataclass
class StepCost:
    """One step on the target: its instructions (the harness's own aside), by function, its cycle
    bounds and the stack it used (bytes below the harness's frame)."""

    instructions: int
    by_function: dict[str, int]
    cycles_lower: int
    cycles_upper: int
    stack_bytes: int


@dataclass
class Trace:
    """One step traced: {routine: (instructions, calls)} and the unit's own instructions by address."""

    routines: dict[str, tuple[int, int]]
    unit_instructions: Counter


@contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM recorded while the emulator runs, and acted on once it has returned.

    A signal that arrives while Unicorn runs C code is raised at the next Python frame, which is
    the next hook's. Raised there as the ctypes callback begins, before Unicorn's own guard, it is
    printed and dropped ("Exception ignored on calling ctypes callback function"), and a Ctrl-C
    would be lost. The handlers here only record it; the previous handler then runs (a Ctrl-C
    becomes KeyboardInterrupt) outside the emulator."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if caught:
        handler = previous[caught[0]]
        if callable(handler):
            handler(caught[0], None)
        elif handler == signal.SIG_DFL:
            os.kill(os.getpid(), caught[0])


N_INPUT, N_DIAGNOSTICS = len(LAYOUTS["input"]), len(LAYOUTS["diagnostics"])


class Harness:
    """The harness's interface: reset, then step(y, r, dt) -> (code, u, diagnostics); states() the
    controller's own states as they are. real is the unit's "float" or "double"."""

    def __init__(self, real: str, n_states: int):
        self.dtype = np.float32 if real == "float" else np.float64
        self.n_states = n_states

    def step(self, y: np.ndarray, r: np.ndarray, dt: float):
        self._write("pil_x", y)
        self._write("pil_r", r)
        if self.n_states:  # a stateless unit takes no period: its harness has no pil_dt
            self._write("pil_dt", np.array([dt]))
        self._call("pil_step")
        code = int(self._read("pil_code", 1, np.int32)[0])
        u = self._read("pil_u", N_INPUT, self.dtype).astype(np.float64)
        diag = self._read("pil_diag", N_DIAGNOSTICS, self.dtype).astype(np.float64)
        return code, u, diag

    def states(self) -> np.ndarray:
        if not self.n_states:
            return np.zeros(0)
        return self._read("pil_state", self.n_states, self.dtype).astype(np.float64)

    def reset(self) -> int:
        """params_default and state_reset, then params_check's code."""
        self._call("pil_init")
        return self._call("pil_check")

    def _write(self, name: str, values: np.ndarray) -> None:
        raise NotImplementedError

    def _read(self, name: str, n: int, dtype) -> np.ndarray:
        raise NotImplementedError

    def error_name(self, code: int) -> str:
        """The unit's name of a return code (<prefix>_error_name)."""
        raise NotImplementedError

    def _call(self, name: str, argument: int = 0) -> int:
        """Run the harness's function name on an int argument; its int return value."""
        raise NotImplementedError


class Host(Harness):
    """The harness and unit built for the host (image.host_library), through ctypes."""

    def __init__(self, library: Path, real: str, n_states: int):
        super().__init__(real, n_states)
        self.lib = ctypes.CDLL(str(library))

    def _address(self, name: str) -> int:
        return ctypes.addressof(ctypes.c_char.in_dll(self.lib, name))

    def _write(self, name: str, values: np.ndarray) -> None:
        data = np.ascontiguousarray(values, dtype=self.dtype).tobytes()
        ctypes.memmove(self._address(name), data, len(data))

    def _read(self, name: str, n: int, dtype) -> np.ndarray:
        size = n * np.dtype(dtype).itemsize
        return np.frombuffer(ctypes.string_at(self._address(name), size), dtype=dtype).copy()

    def _call(self, name: str, argument: int = 0) -> int:
        return int(getattr(self.lib, name)())  # ctypes reads an int return by default; none takes an argument

    def error_name(self, code: int) -> str:
        self.lib.pil_error_name.restype = ctypes.c_char_p
        return self.lib.pil_error_name(code).decode()


class Target(Harness):
    """The image on Unicorn's Cortex-M4, counting what each step costs (costs, one StepCost a step)."""

    def __init__(self, elf: Path, real: str, n_states: int):
        from elftools.elf.elffile import ELFFile
        from unicorn import UC_ARCH_ARM, UC_HOOK_BLOCK, UC_MODE_MCLASS, UC_MODE_THUMB, Uc
        from unicorn.arm_const import UC_CPU_ARM_CORTEX_M4

        super().__init__(real, n_states)
        self.uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
        self.uc.ctl_set_cpu_model(UC_CPU_ARM_CORTEX_M4)
        self.uc.mem_map(CODE_BASE, CODE_SIZE)
        self.uc.mem_map(RAM_BASE, RAM_SIZE)
        with open(elf, "rb") as f:
            image = ELFFile(f)
            for seg in image.iter_segments():
                if seg["p_type"] == "PT_LOAD" and seg["p_filesz"]:
                    self.uc.mem_write(seg["p_vaddr"], seg.data())  # .data in place: there is no start-up code
            symbols = list(image.get_section_by_name(".symtab").iter_symbols())
            text = image.get_section_by_name(".text")
            self._text = (text["sh_addr"], text.data())
        self.symbols = {s.name: s["st_value"] for s in symbols if s["st_info"]["type"] in ("STT_OBJECT", "STT_FUNC")}
        # One name per address: a public one before a toolchain's internal alias (compiler_rt.mulf3.__aeabi_dmul).
        named: dict[int, tuple[str, int]] = {}
        for sym in symbols:
            if sym["st_info"]["type"] == "STT_FUNC":
                start, name = sym["st_value"] & ~1, sym.name
                if start not in named or ("." in named[start][0], named[start][0]) > ("." in name, name):
                    named[start] = (name, sym["st_size"])
        self.functions = [timing.Function(name, start, size) for start, (name, size) in sorted(named.items())]
        self._starts = [f.start for f in self.functions]
        self.uc.mem_write(RETURN, b"\x00\xbe\x00\xbe")  # bkpt #0
        self.stack_top = RAM_BASE + RAM_SIZE
        self.uc.mem_write(self.stack_top - STACK_SIZE, PAINT * STACK_SIZE)
        self._blocks: dict[tuple[int, int], tuple[timing.Block, str]] = {}
        self._counts: Counter = Counter()
        self.uc.hook_add(UC_HOOK_BLOCK, self._on_block)
        self.costs: list[StepCost] = []
        self.harness_frame: int | None = None  # measured at the first step

    def function_at(self, address: int) -> str:
        """The name of the function whose code holds address ('?' outside every function)."""
        i = bisect.bisect_right(self._starts, address & ~1) - 1
        if i < 0:
            return "?"
        f = self.functions[i]
        return f.name if address < f.start + max(f.size, 1) else "?"

    def code_of(self, f: timing.Function) -> bytes:
        start, data = self._text
        return data[f.start - start : f.start - start + f.size]

    def _on_block(self, uc, address: int, size: int, _data) -> None:
        self._counts[address, size] += 1

    def _describe(self, key: tuple[int, int]) -> tuple[timing.Block, str]:
        address, size = key
        if key not in self._blocks:
            code = bytes(self.uc.mem_read(address, size))
            self._blocks[key] = (timing.block(code, address), self.function_at(address))
        return self._blocks[key]

    def _call(self, name: str, argument: int = 0) -> int:
        from unicorn import UcError
        from unicorn.arm_const import UC_ARM_REG_LR, UC_ARM_REG_PC, UC_ARM_REG_R0, UC_ARM_REG_SP

        self._counts.clear()
        self.uc.reg_write(UC_ARM_REG_R0, argument & 0xFFFFFFFF)
        self.uc.reg_write(UC_ARM_REG_SP, self.stack_top)
        self.uc.reg_write(UC_ARM_REG_LR, RETURN | 1)
        first = name == "pil_step" and self.harness_frame is None
        hook = self._watch_entry() if first else None
        try:
            with signals_held():
                self.uc.emu_start(self.symbols[name] | 1, RETURN, timeout=STEP_TIMEOUT_US)
        except UcError as exc:
            pc = self.uc.reg_read(UC_ARM_REG_PC)
            raise TargetFault(f"the target faulted ({exc}) at {pc:#010x} in {self.function_at(pc)}") from None
        pc = self.uc.reg_read(UC_ARM_REG_PC)
        if pc & ~1 != RETURN:
            where = f"{pc:#010x} in {self.function_at(pc)}"
            raise TargetFault(f"{name} did not return within {STEP_TIMEOUT_US / 1e6:g} s: stopped at {where}")
        if hook is not None:
            self._unhook(hook)
            self.harness_frame = self.stack_top - self._entry_sp[0]
        if name == "pil_step":
            self.costs.append(self._cost())
        return int(np.int32(np.uint32(self.uc.reg_read(UC_ARM_REG_R0))))

    def _cost(self) -> StepCost:
        by_function: Counter = Counter()
        lower = upper = 0
        for key, n in self._counts.items():
            blk, fn = self._describe(key)
            if fn in HARNESS_FUNCTIONS:
                continue
            by_function[fn] += n * blk.instructions
            lower += n * blk.cycles_lower
            upper += n * blk.cycles_upper
        return StepCost(sum(by_function.values()), dict(by_function), lower, upper, self._stack_used())

    def _stack_used(self) -> int:
        """Bytes below the harness's frame the step wrote, and the paint laid again over them."""
        base = self.stack_top - STACK_SIZE
        region = bytes(self.uc.mem_read(base, STACK_SIZE))
        untouched = len(region) - len(region.lstrip(PAINT))
        used = STACK_SIZE - untouched
        if untouched == 0:
            raise TargetFault(f"the step used all {STACK_SIZE} bytes of the stack region")
        self.uc.mem_write(base + untouched, PAINT * used)
        return max(0, used - (self.harness_frame or 0))

    def _unit_step(self) -> str:
        return next(n for n in self.symbols if n.endswith("_controller_step_diagnostics"))

    def _watch_entry(self):
        """A hook on the unit's first instruction that records the stack pointer there (the harness's
        frame lies above it)."""
        from unicorn import UC_HOOK_CODE
        from unicorn.arm_const import UC_ARM_REG_SP

        entry = self.symbols[self._unit_step()] & ~1
        self._entry_sp: list[int] = []
        return self._hook(
            UC_HOOK_CODE, lambda uc, a, s, d: self._entry_sp.append(uc.reg_read(UC_ARM_REG_SP)), begin=entry, end=entry
        )

    def _hook(self, kind: int, callback, **where) -> int:
        """A hook on code already translated too: the translation cache holds the hooks a block calls."""
        hook = self.uc.hook_add(kind, callback, **where)
        self.uc.ctl_flush_tb()
        return hook

    def _unhook(self, hook: int) -> None:
        self.uc.hook_del(hook)
        self.uc.ctl_flush_tb()

    def _write(self, name: str, values: np.ndarray) -> None:
        self.uc.mem_write(self.symbols[name], np.ascontiguousarray(values, dtype=self.dtype).tobytes())

    def _read(self, name: str, n: int, dtype) -> np.ndarray:
        size = n * np.dtype(dtype).itemsize
        return np.frombuffer(bytes(self.uc.mem_read(self.symbols[name], size)), dtype=dtype).copy()

    def error_name(self, code: int) -> str:
        address = self._call("pil_error_name", code) & 0xFFFFFFFF
        return bytes(self.uc.mem_read(address, 64)).split(b"\0", 1)[0].decode()

    def trace(self, y: np.ndarray, r: np.ndarray, dt: float, c: np.ndarray, unit_functions: frozenset[str]) -> "Trace":
        """One step again on (y, r, dt) from the controller states c, with what it cost charged to the
        routine the unit called (each routine with the runtime calls it made), the unit's own code
        under its function's name, and the unit's own instructions by address. The flight's costs
        are kept."""
        from unicorn import UC_HOOK_BLOCK

        order: list[tuple[int, int]] = []
        hook = self._hook(UC_HOOK_BLOCK, lambda uc, a, s, d: order.append((a, s)))
        try:
            if self.n_states:
                self._write("pil_state", c)
            self.step(y, r, dt)
            self.costs.pop()
        finally:
            self._unhook(hook)
        out: dict[str, list[int]] = {}
        own: Counter = Counter()
        current, in_unit = None, False
        for key in order:
            blk, fn = self._describe(key)
            if fn in HARNESS_FUNCTIONS:
                continue
            unit = fn in unit_functions
            if unit or in_unit or current is None:  # the unit's code, or a call it made
                current = fn
                out.setdefault(fn, [0, 0])[1] += not unit
            out[current][0] += blk.instructions
            if unit:
                own.update(blk.addresses)
            in_unit = unit
        return Trace({name: (n, calls) for name, (n, calls) in out.items()}, own)

    def static_stack(self) -> int | None:
        """The static bound of the unit's step (timing.static_stack), libm and runtime included."""
        return timing.static_stack(self.code_of, self.functions, self._unit_step())
