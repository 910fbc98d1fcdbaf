"""The image that runs on the target, and the same harness built for the host.

A firmware unit (aerialmanip_cg/firmware.py) and a small harness, `pil_harness.c`, written here,
are cross-compiled for a Cortex-M4F (thumbv7em, FPv4-SP, hard-float ABI) and linked at the
addresses of the memory map below. The harness owns the unit's inputs and outputs as globals, so
that the emulator writes x, r and dt into the target's memory by symbol, calls `pil_step`, and
reads u, the diagnostics, the return code and the controller's states back:

    pil_init()    params_default, state_reset
    pil_check()   params_check, as firmware calls it before arming
    pil_error_name(code)  the unit's own name of a return code
    pil_step()    pil_code = <unit>_controller_step_diagnostics(&pil_params, [&pil_state,] pil_x, pil_r,
                  [pil_dt,] pil_u, pil_diag)

Two toolchains, each with its math library:
- "zig" (the `pil` extra, from pip): the clang in the ziglang wheel, with musl's headers. Its
  libm is compiler-rt's (sinf, cosf, ceilf: ports of musl's, which compute in double) and, for
  the routines compiler-rt lacks (atan2f, atan2), Zig's standard library (ports of musl's atan2f,
  in single precision); or, with libm="newlib" where arm-none-eabi-gcc's newlib is installed,
  newlib's libm.a, linked by the same clang.
- "gcc": arm-none-eabi-gcc with newlib's libm (the system's: Debian's gcc-arm-none-eabi and
  libnewlib-arm-none-eabi), the libm most Cortex-M firmware links.
"""

import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

# The target's memory map: code (flash) at 0, RAM from 0x20000000; the stack grows down from RAM's end.
CODE_BASE, CODE_SIZE = 0x00000000, 1 << 20
RAM_BASE, RAM_SIZE = 0x20000000, 256 << 10
STACK_SIZE = 16 << 10  # the region the stack is measured in: far beyond any unit's frame
CPUS = ("cortex-m4f",)
DEFAULT_CLOCK_MHZ = 168.0  # an STM32F405/F407's
DEFAULT_BUDGET = 0.5  # the step's share of the period; the rest is the estimator's, the mixer's, the OS's
TOOLCHAINS = ("zig", "gcc")
PIP = "pip install 'aerialmanip-cg[pil]'"  # what a missing piece of the pil extra asks for
LIBMS = {"zig": ("compiler-rt", "newlib"), "gcc": ("newlib",)}

# Every toolchain compiles with the unit's documented flags (docs/firmware.md): -O2, never
# -ffast-math, -fno-math-errno (sqrtf becomes vsqrt.f32). -g gives the source lines of a step's path.
C_FLAGS = ("-O2", "-std=c99", "-g", "-fno-math-errno", "-ffunction-sections", "-fdata-sections", "-Wall")
GCC_TARGET = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
ZIG_CPU = "-mcpu=cortex_m4+vfp4d16sp"
# Compiled as for a hosted target (musl's headers; math calls are builtins, so sqrtf is an
# instruction), linked freestanding: the objects are plain AAPCS-VFP code either way.
ZIG_COMPILE = ("-target", "thumb-linux-musleabihf", ZIG_CPU, "-fno-unwind-tables", "-fno-asynchronous-unwind-tables")
ZIG_LINK = ("-target", "thumb-freestanding-eabihf", ZIG_CPU)
# What compiler-rt does not provide on a freestanding Arm target, from Zig's standard library.
ZIG_LIBM = """// What compiler-rt lacks, from Zig's standard library (written by aerialmanip_cg/pil/image.py).
const std = @import("std");
export fn atan2f(y: f32, x: f32) f32 {
    return std.math.atan2(y, x);
}
export fn atan2(y: f64, x: f64) f64 {
    return std.math.atan2(y, x);
}
"""
LINKER_SCRIPT = f"""/* The processor-in-the-loop image (aerialmanip_cg/pil/image.py): no start-up code; the emulator
   loads the segments and calls the harness's functions. */
MEMORY {{
  CODE (rx) : ORIGIN = {CODE_BASE:#x}, LENGTH = {CODE_SIZE:#x}
  RAM (rwx) : ORIGIN = {RAM_BASE:#x}, LENGTH = {RAM_SIZE:#x}
}}
ENTRY(pil_init)
SECTIONS {{
  .text : {{ *(.text*) *(.rodata*) . = ALIGN(4); }} > CODE
  .ARM.exidx : {{ *(.ARM.exidx*) }} > CODE
  .data : {{ *(.data*) . = ALIGN(4); }} > RAM AT > CODE
  .bss : {{ *(.bss*) *(COMMON) . = ALIGN(4); }} > RAM
  end = .;
  _end = .;
}}
"""
HARNESS_FUNCTIONS = ("pil_init", "pil_check", "pil_step", "pil_error_name")
# The compiler's runtime: software floating point (libgcc's and compiler-rt's), by name.
_RUNTIME = re.compile(
    r"^(__aeabi_\w+|__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|un|extend|trunc|fix|fixuns|float|floatun)"
    r"\w*[sdt]f\w*|compiler_rt\.(addf3|mulf3|divsf3|divdf3|extendf|truncf|comparef|int_from_float|float_from_int"
    r"|fixdfsi|shift)\..*)$"
)

_IDENTIFIER = re.compile(r"[a-z][a-z0-9_]*")


class ToolchainError(ValueError):
    """A toolchain that is missing or that could not build the image; the message says which and why."""


@dataclass(frozen=True)
class Unit:
    """A firmware unit on disk: its folder and prefix (amcg32_... for float), and whether it keeps states."""

    folder: Path
    prefix: str
    stateful: bool

    @property
    def source(self) -> Path:
        return self.folder.resolve() / f"{self.prefix}_controller.c"


@dataclass(frozen=True)
class Image:
    """A linked target image and how it was built."""

    elf: Path
    toolchain: str
    compiler: str  # the compiler's own version line
    flags: tuple[str, ...]
    libm: str
    text_bytes: int
    data_bytes: int
    bss_bytes: int
    unit_functions: frozenset[str]  # the functions the unit's object defines


def kind_of(name: str, unit_functions: frozenset[str]) -> str:
    """Whose code a function is: the unit's (defined in its object), the harness's, the compiler's
    runtime (software floating point), or the math library's."""
    if name in unit_functions:
        return "unit"
    if name in HARNESS_FUNCTIONS:
        return "harness"
    return "runtime" if _RUNTIME.match(name) else "libm"


def harness(unit: Unit) -> str:
    """The harness's C for the unit. The prefix is the only text of the pair in it, an identifier
    the firmware writer made (docs/firmware.md), checked here again."""
    p = unit.prefix
    if not _IDENTIFIER.fullmatch(p):
        raise ValueError(f"not a unit prefix: {p!r}")
    P = p.upper()
    state = f"{p}_state pil_state;\n" if unit.stateful else ""
    reset = f" {p}_state_reset(&pil_state);" if unit.stateful else ""
    args = "&pil_params, &pil_state, pil_x, pil_r, pil_dt" if unit.stateful else "&pil_params, pil_x, pil_r"
    return (
        "/* The processor-in-the-loop harness (written by aerialmanip_cg/pil/image.py): the emulator or the host\n"
        "   writes pil_x, pil_r and pil_dt, calls pil_step and reads pil_u, pil_diag, pil_code and pil_state. */\n"
        f'#include "{p}_controller.h"\n\n'
        f"{p}_real pil_x[{P}_N_STATE], pil_r[{P}_N_REFERENCE], pil_u[{P}_N_INPUT], pil_diag[{P}_N_DIAGNOSTICS];\n"
        f"{p}_real pil_dt;\nint pil_code;\n{p}_params pil_params;\n{state}\n"
        f"void pil_init(void) {{ {p}_params_default(&pil_params);{reset} }}\n"
        f"int pil_check(void) {{ return {p}_params_check(&pil_params); }}\n"
        f"const char *pil_error_name(int code) {{ return {p}_error_name(code); }}\n"
        f"void pil_step(void) {{ pil_code = {p}_controller_step_diagnostics({args}, pil_u, pil_diag); }}\n"
    )


def _run(command: list[str], what: str, cwd: Path) -> str:
    try:
        done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=600)
    except FileNotFoundError:
        raise ToolchainError(f"{what}: {command[0]} not found") from None
    if done.returncode != 0:
        lines = [line for line in (done.stderr + done.stdout).splitlines() if line.strip()]
        first = next((line for line in lines if "error" in line), lines[0] if lines else "no message")
        raise ToolchainError(f"{what} failed ({Path(command[0]).name} exited {done.returncode}): {first.strip()}")
    return done.stdout


def zig() -> list[str]:
    """The command of the ziglang wheel's zig; ToolchainError naming the pip command without it."""
    try:
        import ziglang  # noqa: F401 - only to find it
    except ImportError:
        raise ToolchainError(f"processor-in-the-loop needs the pil extra: {PIP}") from None
    return [sys.executable, "-m", "ziglang"]


def _gcc() -> str:
    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        raise ToolchainError(
            "--toolchain gcc and --libm newlib need arm-none-eabi-gcc with newlib "
            "(Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"
        )
    return gcc


def newlib_archives() -> list[str]:
    """newlib's libm.a and libc.a (for errno) of the Cortex-M4F hard-float multilib."""
    gcc = _gcc()
    paths = [
        subprocess.run([gcc, *GCC_TARGET, f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()
        for name in ("libm.a", "libc.a")
    ]
    if not all(Path(p).is_absolute() and Path(p).is_file() for p in paths):
        raise ToolchainError("arm-none-eabi-gcc has no newlib for cortex-m4 hard float (libnewlib-arm-none-eabi)")
    return paths


def version(command: list[str]) -> str:
    """The compiler's first version line."""
    out = subprocess.run([*command, "--version"], capture_output=True, text=True).stdout
    return out.splitlines()[0].strip() if out else "unknown"


def chosen(toolchain: str, libm: str | None) -> str:
    """The libm the toolchain builds with (its first by default); ToolchainError for a pair it has not."""
    if toolchain not in TOOLCHAINS:
        raise ToolchainError(f"--toolchain must be one of {', '.join(TOOLCHAINS)}, got {toolchain!r}")
    libm = libm or LIBMS[toolchain][0]
    if libm not in LIBMS[toolchain]:
        choices = ", ".join(LIBMS[toolchain])
        raise ToolchainError(f"--libm {libm} is not a libm of the {toolchain} toolchain ({choices})")
    return libm


def build(unit: Unit, folder: Path, toolchain: str = "zig", libm: str | None = None) -> Image:
    """Cross-compile the unit and the harness into folder/pil.elf with the toolchain and its libm."""
    libm = chosen(toolchain, libm)
    (folder / "pil_harness.c").write_text(harness(unit))
    (folder / "pil.ld").write_text(LINKER_SCRIPT)
    sources = [folder / "pil_harness.c", unit.source]
    include = f"-I{unit.folder.resolve()}"
    keep = [f"-Wl,-u,{name}" for name in HARNESS_FUNCTIONS]
    link = ["-Wl,-T,pil.ld", "-Wl,--gc-sections", *keep, "-o", "pil.elf"]
    if toolchain == "gcc":
        cc = [_gcc()]
        flags = (*GCC_TARGET, *C_FLAGS)
        objects = _compile(cc, flags, include, sources, folder, "arm-none-eabi-gcc")
        _run([*cc, *GCC_TARGET, "-nostartfiles", *objects, *link, "-lm", "-lc"], "linking the image", folder)
    else:
        cc = [*zig(), "cc"]
        flags = (*ZIG_COMPILE, *C_FLAGS)
        objects = _compile(cc, flags, include, sources, folder, "zig cc")
        if libm == "newlib":
            objects += newlib_archives()
        else:
            (folder / "pil_libm.zig").write_text(ZIG_LIBM)
            _run([*zig(), "build-obj", "pil_libm.zig", *ZIG_LINK, "-O", "ReleaseFast", "-femit-bin=pil_libm.o"],
                 "building Zig's atan2f", folder)  # fmt: skip
            objects.append("pil_libm.o")
        _run([*cc, *ZIG_LINK, *objects, *link], "linking the image", folder)
    text, data, bss = sizes(folder / "pil.elf")
    own = defined(folder / f"{unit.source.stem}.o")
    return Image(folder / "pil.elf", toolchain, version(cc), flags, libm, text, data, bss, own)


def _compile(cc: list[str], flags: tuple[str, ...], include: str, sources: list[Path], folder: Path, what: str):
    objects = []
    for src in sources:
        obj = f"{src.stem}.o"
        _run([*cc, *flags, include, "-c", str(src), "-o", obj], f"compiling {src.name} with {what}", folder)
        objects.append(obj)
    return objects


def defined(obj: Path) -> frozenset[str]:
    """The functions an object file defines."""
    from elftools.elf.elffile import ELFFile

    with open(obj, "rb") as f:
        table = ELFFile(f).get_section_by_name(".symtab")
        return frozenset(
            s.name for s in table.iter_symbols() if s["st_info"]["type"] == "STT_FUNC" and s["st_shndx"] != "SHN_UNDEF"
        )


def source_lines(elf: Path, source: Path) -> dict[int, int]:
    """The line of source (the unit's .c) each of its instructions in the image comes from, by
    address, from the image's DWARF line table (-g)."""
    from elftools.elf.elffile import ELFFile

    lines: dict[int, int] = {}
    with open(elf, "rb") as f:
        dwarf = ELFFile(f).get_dwarf_info()
        for cu in dwarf.iter_CUs():
            if Path(cu.get_top_DIE().get_full_path()).name != source.name:
                continue
            program = dwarf.line_program_for_CU(cu)
            # A file's name may carry a directory of the line table's (its include_directory)
            names = [Path(entry.name.decode()).name for entry in program.header["file_entry"]]
            offset = 0 if program.header["version"] >= 5 else 1  # DWARF 4 counts files from 1
            rows = [e.state for e in program.get_entries() if e.state is not None]
            for row, after in zip(rows, rows[1:], strict=False):
                if row.end_sequence or names[row.file - offset] != source.name:
                    continue
                for address in range(row.address, after.address, 2):  # Thumb: every halfword
                    lines.setdefault(address, row.line)
    return lines


def sizes(elf: Path) -> tuple[int, int, int]:
    """(.text with .rodata, .data, .bss) of the image, in bytes, from its section headers."""
    from elftools.elf.elffile import ELFFile

    with open(elf, "rb") as f:
        sections = {s.name: s["sh_size"] for s in ELFFile(f).iter_sections()}
    return sections.get(".text", 0) + sections.get(".ARM.exidx", 0), sections.get(".data", 0), sections.get(".bss", 0)


def host_library(unit: Unit, folder: Path) -> Path:
    """The same harness and unit built for the host as a shared library (the host's cc, -O2)."""
    (folder / "pil_harness.c").write_text(harness(unit))
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise ToolchainError("the host run needs a C compiler (cc)")
    out = folder / "pil_host.so"
    include = f"-I{unit.folder.resolve()}"
    sources = ["pil_harness.c", str(unit.source)]
    command = [cc, "-O2", "-std=c99", "-fPIC", "-shared", include, *sources, "-lm", "-o", str(out)]
    _run(command, "compiling the host harness", folder)
    return out
