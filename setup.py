"""Build of the native part: the passive plugin `sloshval.wall` (native/sloshval_wall.c) as the
extension module ``sloshval.engines.mujoco._native``, compiled against the MuJoCo headers and library of the
build environment (``mujoco-core`` in ``[build-system] requires``, the same version as the
runtime ``mujoco``: the plugin ABI follows the MuJoCo version).

The extension is optional: if MuJoCo's headers cannot be found or the compiler fails, the
install goes on without it and the MuJoCo engine uses the Python callback (it says so once on
stderr when it is first used). Metadata lives in pyproject.toml.
"""

import os
import sys

from setuptools import Extension, setup


def _native_extension():
    try:
        import mujoco  # noqa: PLC0415  (the build environment may lack mujoco: the extension is optional)
    except ImportError as exc:
        print(f"sloshval: not building the native plugin: mujoco is not importable at build time ({exc})",
              file=sys.stderr)
        return []
    headers = os.path.dirname(mujoco.HEADERS_DIR)  # headers are included as <mujoco/mujoco.h>
    libdir = os.path.dirname(mujoco.__file__)
    libname = f"libmujoco.so.{mujoco.__version__}"
    if not os.path.exists(os.path.join(mujoco.HEADERS_DIR, "mujoco.h")) or not os.path.exists(
            os.path.join(libdir, libname)):
        print(f"sloshval: not building the native plugin: no MuJoCo headers or {libname} in {libdir}",
              file=sys.stderr)
        return []
    return [Extension(
        "sloshval.engines.mujoco._native",
        sources=["native/sloshval_wall.c"],
        include_dirs=[headers],
        library_dirs=[libdir],
        libraries=[f":{libname}"],
        extra_compile_args=["-O2", "-std=c11", "-D_DEFAULT_SOURCE", "-ffp-contract=off"],
        optional=True,
    )]


setup(ext_modules=_native_extension())
