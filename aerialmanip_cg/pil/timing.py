"""What the image's code costs on a Cortex-M4F: cycles per instruction and a static stack bound.

Cycles follow the instruction timings of the Cortex-M4 Technical Reference Manual (ARM DDI
0439B, table 3-1 for the integer core, table 7-1 for the FPU), as a lower and an upper bound per
instruction. P is the pipeline refill of a taken branch, 1 to 3 cycles; a conditional branch costs
1 cycle when not taken; neighbouring loads and stores pipeline (1 cycle instead of 2); division
takes 2 to 12 cycles by its operands; IT folds into its neighbour or takes one. The bounds assume
zero-wait-state memory: they leave out flash wait states, caches and prefetch (an STM32F4's ART,
a Cortex-M7's caches), bus contention, interrupts and their latency, FPU lazy stacking and the
write buffer. A real part at a high clock runs slower than the upper bound if its flash stalls.

The static stack bound is read off the image, for every toolchain alike: each function's frame from
its prologue (push, vpush, sub sp), the calls and tail calls from its code, and the deepest chain
of frames from the step. A call through a register or a cycle in the call graph has no bound.
"""

from dataclasses import dataclass
from functools import cache

import capstone
from capstone import arm

_P = (1, 3)  # pipeline refill of a taken branch
_FIXED = {
    # (lower, upper) cycles by mnemonic stem, the TRM's tables
    "sdiv": (2, 12),
    "udiv": (2, 12),
    "mla": (1, 2),
    "mls": (1, 2),
    "smull": (1, 1),
    "umull": (1, 1),
    "smlal": (1, 1),
    "umlal": (1, 1),
    "it": (0, 1),
    "ldrd": (2, 3),
    "strd": (2, 3),
    "vmla": (3, 3),
    "vmls": (3, 3),
    "vnmla": (3, 3),
    "vnmls": (3, 3),
    "vfma": (3, 3),
    "vfms": (3, 3),
    "vfnma": (3, 3),
    "vfnms": (3, 3),
    "vdiv": (14, 14),
    "vsqrt": (14, 14),
    "vldr": (1, 2),
    "vstr": (1, 2),
}
_SINGLE_LOADS = ("ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "str", "strb", "strh", "ldrex", "strex")
_MULTIPLE = ("push", "pop", "ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb")
_FP_MULTIPLE = ("vpush", "vpop", "vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb")
_BRANCHES = ("b", "bl", "bx", "blx", "cbz", "cbnz")
_CONDITIONS = ("eq", "ne", "hs", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "cs", "cc", "al")


@cache
def disassembler() -> capstone.Cs:
    md = capstone.Cs(capstone.CS_ARCH_ARM, capstone.CS_MODE_THUMB | capstone.CS_MODE_MCLASS)
    md.detail = True
    return md


def _stem(insn) -> str:
    """The mnemonic without its width qualifier, data type and (for instructions inside an IT
    block, which capstone prints with it) condition: 'vmovmi.f32' -> 'vmov', 'bne.w' -> 'b'."""
    name = insn.mnemonic.split(".")[0]
    if insn.cc not in (arm.ARM_CC_AL, arm.ARM_CC_INVALID) and name[-2:] in _CONDITIONS and len(name) > 2:
        name = name[:-2]
    return name


def _registers(insn) -> int:
    """Registers a load/store-multiple moves (a D register is two words); the base register aside."""
    regs = [op for op in insn.operands if op.type == arm.ARM_OP_REG]
    if insn.mnemonic.split(".")[0] not in ("push", "pop", "vpush", "vpop"):
        regs = regs[1:]
    words = 0
    for op in regs:
        name = insn.reg_name(op.reg)
        words += 2 if name.startswith("d") else 1
    return words


def _writes_pc(insn) -> bool:
    return any(op.type == arm.ARM_OP_REG and op.reg == arm.ARM_REG_PC for op in insn.operands[:1]) or (
        _stem(insn) in ("pop", "ldm", "ldmia") and any(op.reg == arm.ARM_REG_PC for op in insn.operands)
    )


def cycles(insn) -> tuple[int, int]:
    """(lower, upper) cycles of one instruction by the TRM's timings (module docstring)."""
    stem = _stem(insn)
    conditional = insn.cc not in (arm.ARM_CC_AL, arm.ARM_CC_INVALID) or stem in ("cbz", "cbnz")
    if stem in _BRANCHES:
        return (1 if conditional else 1 + _P[0]), 1 + _P[1]
    if stem in ("tbb", "tbh"):
        return 2 + _P[0], 2 + _P[1]
    if stem in _MULTIPLE or stem in _FP_MULTIPLE:
        n = 1 + _registers(insn)
        return (n + _P[0], n + _P[1]) if _writes_pc(insn) else (n, n)
    if stem in _SINGLE_LOADS:
        return (2 + _P[0], 2 + _P[1]) if _writes_pc(insn) else (1, 2)
    if _writes_pc(insn):  # mov pc, add pc
        return 1 + _P[0], 1 + _P[1]
    if stem == "vmov" and sum(op.type == arm.ARM_OP_REG for op in insn.operands) >= 3:
        return 2, 2  # two core registers to or from two singles or a double
    return _FIXED.get(stem, (1, 1))


@dataclass(frozen=True)
class Block:
    """A straight run of instructions the emulator executes as one: how many, their cycles and addresses."""

    instructions: int
    cycles_lower: int
    cycles_upper: int
    addresses: tuple[int, ...]


def block(code: bytes, address: int) -> Block:
    """The block of Thumb code at address; every instruction decoded (an undecodable one is an error)."""
    insns = list(disassembler().disasm(code, address))
    if sum(i.size for i in insns) != len(code):
        raise ValueError(f"undecodable Thumb code at {address + sum(i.size for i in insns):#x}")
    bounds = [cycles(i) for i in insns]
    return Block(len(insns), sum(lo for lo, _ in bounds), sum(hi for _, hi in bounds), tuple(i.address for i in insns))


def _frame(insns) -> int:
    """Bytes a function's prologue takes off the stack: push, vpush, str ...[sp, #-n]!, sub sp."""
    total = 0
    for insn in insns[:24]:
        stem = _stem(insn)
        ops = insn.operands
        if stem in ("push", "vpush") or (stem in ("stmdb",) and ops and ops[0].reg == arm.ARM_REG_SP):
            total += 4 * _registers(insn)
        elif stem == "str" and insn.writeback and len(ops) > 1 and ops[1].type == arm.ARM_OP_MEM:
            if ops[1].mem.base == arm.ARM_REG_SP and ops[1].mem.disp < 0:
                total += -ops[1].mem.disp
        elif stem in ("sub", "subw") and ops and ops[0].type == arm.ARM_OP_REG and ops[0].reg == arm.ARM_REG_SP:
            imm = [op.imm for op in ops if op.type == arm.ARM_OP_IMM]
            if imm:
                total += imm[0]
    return total


@dataclass(frozen=True)
class Function:
    name: str
    start: int
    size: int


def static_stack(code_of, functions: list[Function], root: str) -> int | None:
    """The deepest chain of frames from root, in bytes: each frame from the prologue, each callee
    from a bl or a b to a function's start (a tail call counted as a call: an upper bound). None
    when a call goes through a register or the call graph has a cycle. code_of(function) gives
    its bytes, with literal pools left as they are (their words decode as whatever they decode to,
    and a bl among them only adds a callee: the bound can only grow)."""
    by_start = {f.start: f for f in functions}
    graph: dict[str, tuple[int, set[str], bool]] = {}
    for f in functions:
        insns = list(disassembler().disasm(code_of(f), f.start))
        callees, indirect = set(), False
        for insn in insns:
            stem = _stem(insn)
            if stem in ("bl", "b") and insn.operands and insn.operands[0].type == arm.ARM_OP_IMM:
                target = by_start.get(insn.operands[0].imm)
                if target is not None and target.name != f.name:
                    callees.add(target.name)
            elif stem == "blx":
                indirect = True
        graph[f.name] = (_frame(insns), callees, indirect)
    depth: dict[str, int | None] = {}
    visiting: set[str] = set()

    def deepest(name: str) -> int | None:
        if name in depth:
            return depth[name]
        if name in visiting or name not in graph:
            return None
        visiting.add(name)
        frame, callees, indirect = graph[name]
        below = [deepest(c) for c in callees]
        visiting.discard(name)
        result = None if indirect or any(b is None for b in below) else frame + max(below, default=0)
        depth[name] = result
        return result

    return deepest(root)
