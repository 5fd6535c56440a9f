"""The optional compiled kernels: every ``voroskel/_native/*.pyx``, by Cython.

Everything else is in pyproject.toml. Each ``.pyx`` file becomes the extension module of
its name in :mod:`voroskel._native`; they are ``optional``: where no C compiler is at
hand the install goes on without them and voroskel runs its numpy code instead (the
same outputs within rounding, slower).
"""

from pathlib import Path

from setuptools import Extension, setup

try:
    from Cython.Build import cythonize
except ImportError:  # the build needs Cython (pyproject.toml); a plain sdist use has none
    cythonize = None

#: Optimize, but keep IEEE rounding (no -ffast-math, no fused multiply-add): the kernels
#: agree with their numpy counterparts to rounding on every machine. sqrt without errno
#: only drops a branch, not a bit of any result.
COMPILE_ARGS = ["-O3", "-ffp-contract=off", "-fno-math-errno"]
#: Checks left out of the compiled loops: every index is checked by the Python caller.
DIRECTIVES = {"language_level": 3, "boundscheck": False, "wraparound": False,
              "cdivision": True, "initializedcheck": False}


def native_extensions() -> list[Extension]:
    """One optional extension per ``.pyx`` file of ``voroskel/_native``."""
    sources = sorted(Path("voroskel/_native").glob("*.pyx"))
    if cythonize is None or not sources:
        return []
    exts = [Extension(f"voroskel._native.{p.stem}", [p.as_posix()], optional=True,
                      extra_compile_args=COMPILE_ARGS) for p in sources]
    built = cythonize(exts, compiler_directives=DIRECTIVES, quiet=True)
    for ext in built:
        ext.optional = True
    return built


setup(ext_modules=native_extensions())
