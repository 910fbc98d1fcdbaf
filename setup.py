"""Build the compiled core: generated/ (the model) and aerialmanip_cg/_native/ (the binding).

The extension carries the SHA-256 of the C it was built from (aerialmanip_cg._core.code_hash()),
so that processes that must run the same code (campaign workers) can check that they do.
"""

import hashlib
import shutil
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

SOURCES = ["generated/amcg_model.c", "aerialmanip_cg/_native/simulate.c", "aerialmanip_cg/_native/core.c"]
HEADERS = ["generated/amcg_model.h", "aerialmanip_cg/_native/simulate.h"]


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


setup(
    cmdclass={"build_py": BuildWithData},
    ext_modules=[
        Extension(
            "aerialmanip_cg._core",
            sources=SOURCES,
            include_dirs=["generated", "aerialmanip_cg/_native"],
            define_macros=[("AMCG_CODE_HASH", f'"{code_hash(SOURCES + HEADERS)}"')],
            extra_compile_args=["-O2", "-std=c99", "-fno-math-errno"],
            depends=HEADERS,
        )
    ],
)
