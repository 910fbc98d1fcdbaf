"""Build the compiled core: generated/ (the model) and aerialmanip_cg/_native/ (the binding)."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "aerialmanip_cg._core",
            sources=[
                "generated/amcg_model.c",
                "aerialmanip_cg/_native/simulate.c",
                "aerialmanip_cg/_native/core.c",
            ],
            include_dirs=["generated", "aerialmanip_cg/_native"],
            extra_compile_args=["-O2", "-std=c99", "-fno-math-errno"],
            depends=["generated/amcg_model.h", "aerialmanip_cg/_native/simulate.h"],
        )
    ]
)
