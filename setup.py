"""The optional compiled kernels (voroskel/_native/_kernels.c, _crestfit.c); everything else is in pyproject.toml.

``optional=True``: where no C compiler is at hand the install goes on without them and
voroskel runs its numpy code instead (the same outputs, slower).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "voroskel._native._kernels",
            ["voroskel/_native/_kernels.c", "voroskel/_native/_crestfit.c"],
            # no fused multiply-add: the kernels must round exactly as numpy does
            extra_compile_args=["-O3", "-ffp-contract=off"],
            depends=["voroskel/_native/_crestfit.h"],
            optional=True,
        )
    ]
)
