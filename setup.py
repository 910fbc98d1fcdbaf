"""Build the compiled core: generated/ (the model) and aerialmanip_cg/_native/ (the binding).

The extension carries the SHA-256 of the C it was built from (aerialmanip_cg._core.code_hash()),
so that processes that must run the same code (campaign workers) can check that they do.
"""

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

NATIVE = "aerialmanip_cg/_native"
# Every pair's model (amcg_model.c is the first pair's, amcg_<arm>[_<controller>]_model.c the others') and
# registry, as derive/codegen.py writes them.
MODELS = sorted(str(p) for p in Path("generated").glob("amcg*_model.c"))
SOURCES = [
    *MODELS,
    "generated/amcg_registry.c",
    f"{NATIVE}/simulate.c",
    f"{NATIVE}/core.c",
    f"{NATIVE}/lanes_avx512.c",
    f"{NATIVE}/lanes_avx2.c",
]
HEADERS = [
    *sorted(str(p) for p in Path("generated").glob("amcg*_model.h")),
    *sorted(str(p) for p in Path("generated").glob("amcg*_lanes.c")),
    "generated/amcg_registry.h",
    "generated/amcg_lane_registry.c",
    f"{NATIVE}/simulate.h",
    f"{NATIVE}/lanes.h",
    f"{NATIVE}/lane_driver.c",
]

# The lane core needs GCC on x86-64 Linux and glibc's vector math library with atan2 (2.35 and
# later); elsewhere the extension is built without it and campaigns use the scalar core.
_PROBE = """
typedef double v8 __attribute__((vector_size(64)));
typedef double v4 __attribute__((vector_size(32)));
extern v8 _ZGVeN8vv_atan2(v8, v8);
extern v4 _ZGVdN4vv_atan2(v4, v4);
int main(void) { return (_ZGVeN8vv_atan2 == 0) + (_ZGVdN4vv_atan2 == 0); }
"""


def lane_core_buildable() -> bool:
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        return False
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text(_PROBE)
        try:
            version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
            built = subprocess.run([cc, str(src), "-o", str(Path(tmp) / "probe"), "-lmvec", "-lm"], capture_output=True)
        except (OSError, subprocess.CalledProcessError):
            return False
    return built.returncode == 0 and "clang" not in version.lower()


LANES = lane_core_buildable()

# -O1: the straight-line model files compile in 15 s instead of 23 s at -O2 and run as fast
# (closed-loop RHS 268-280 ns at either level, benchmarks/bench_build.py); C99 without fast-math
# gives the same bits at any level. The lane files set their own level (lanes_<isa>.c).
OPTIMIZATION = "-O1"


def code_hash(paths: list[str]) -> str:
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.encode() + b"\0" + Path(path).read_bytes() + b"\0")
    return digest.hexdigest()


class BuildWithData(build_py):
    """Also copy scenarios/ and campaigns/ into the package (aerialmanip_cg/data/), so that
    `aerialmanip-cg simulate default` works from any folder."""

    def run(self):
        super().run()
        for kind in ("scenarios", "campaigns"):
            target = Path(self.build_lib) / "aerialmanip_cg" / "data" / kind
            target.mkdir(parents=True, exist_ok=True)
            for path in sorted(Path(kind).glob("*.toml")):
                shutil.copyfile(path, target / path.name)


class ParallelBuildExt(build_ext):
    """Compile the extension's sources one compiler process per core (setuptools compiles one
    file at a time), the largest first so that the long ones do not finish last."""

    def build_extension(self, ext):
        compile_one = self.compiler.compile

        def compile_all(sources, *args, **kwargs):
            order = sorted(sources, key=lambda src: -Path(src).stat().st_size)
            with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
                built = pool.map(lambda src: compile_one([src], *args, **kwargs), order)
                objects = dict(zip(order, built, strict=True))
            return [obj for src in sources for obj in objects[src]]

        self.compiler.compile = compile_all
        try:
            super().build_extension(ext)
        finally:
            del self.compiler.compile


setup(
    cmdclass={"build_py": BuildWithData, "build_ext": ParallelBuildExt},
    ext_modules=[
        Extension(
            "aerialmanip_cg._core",
            sources=SOURCES,
            include_dirs=["generated", "aerialmanip_cg/_native"],
            define_macros=[("AMCG_CODE_HASH", f'"{code_hash(SOURCES + HEADERS)}"')]
            + ([("AMCG_LANE_BUILD", "1")] if LANES else []),
            extra_compile_args=[OPTIMIZATION, "-std=c99", "-fno-math-errno"] + (["-fopenmp-simd"] if LANES else []),
            # dl: the loader of the build cache's pair libraries (in libc itself from glibc 2.34 on).
            libraries=(["mvec", "m"] if LANES else []) + (["dl"] if sys.platform == "linux" else []),
            depends=HEADERS,
        )
    ],
)
