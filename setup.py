"""The install's build step: the closed-loop kernel compiled ahead of time (issue 13).

Everything else about the package is in ``pyproject.toml``. ``build_ext`` here compiles
:func:`aocs.core.closed_loop.run_closed_loop` with ``numba.pycc`` into the extension
``aocs._closed_loop_<key>`` (:mod:`aocs.compiled_kernel`), in a subprocess that imports
only ``aocs.core`` and what it needs (numpy and numba: the build requirements). If that
fails, the install goes on without it and runs compile the kernel at first use.
"""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

PACKAGE = Path(__file__).resolve().parent / "aocs"

# `aocs` as a bare namespace, so that its __init__ (pandas, scipy, ...) is not imported
_PRELUDE = """
import sys, types
package = types.ModuleType("aocs")
package.__path__ = [sys.argv[1]]
sys.modules["aocs"] = package
from aocs import compiled_kernel
"""


def _run(code: str, *args: str, cache: str) -> str:
    # numba's cache of the kernel's callees goes to a folder of its own, not the user's;
    # AOCS_KERNEL=jit: the package must not load the compiled kernel it is building
    env = dict(os.environ, AOCS_CACHE_DIR=cache, AOCS_KERNEL="jit")
    command = [sys.executable, "-c", _PRELUDE + code, str(PACKAGE), *args]
    return subprocess.run(command, check=True, env=env, stdout=subprocess.PIPE, text=True).stdout


def _warn(exc: Exception) -> None:
    why = (
        f"the compile exited with status {exc.returncode}; its messages are above"
        if isinstance(exc, subprocess.CalledProcessError)
        else str(exc)
    )
    print(
        f"warning: the closed-loop kernel was not compiled ahead of time ({why}); runs "
        "compile it at first use instead",
        file=sys.stderr,
    )


class BuildCompiledKernel(build_ext):
    """``build_ext`` of the one extension, made by numba.pycc rather than from sources."""

    def build_extension(self, ext: Extension) -> None:
        """Compile the kernel into the extension's folder; warn and go on if it fails."""
        built = Path(self.get_ext_fullpath(ext.name))
        target, name = built.parent, ext.name.rpartition(".")[2]
        # a rebuild replaces the kernels compiled before (for other sources, numba or CPU),
        # where it builds and in the source tree (where an editable install puts them)
        for folder in {target.resolve(), PACKAGE}:
            for old in folder.glob("_closed_loop_*"):
                if old.name != built.name:
                    old.unlink()
        try:
            with tempfile.TemporaryDirectory() as cache:
                code = "print(compiled_kernel.build(sys.argv[2], sys.argv[3]))"
                _run(code, str(target), name, cache=cache)
        except (OSError, subprocess.CalledProcessError) as exc:
            _warn(exc)


def _extensions() -> list[Extension]:
    """The compiled kernel's extension, named for this numba, CPU and kernel sources."""
    try:
        with tempfile.TemporaryDirectory() as cache:
            name = _run("print(compiled_kernel.extension_name())", cache=cache).split()[-1]
    except (OSError, subprocess.CalledProcessError, IndexError) as exc:
        _warn(exc)
        return []
    return [Extension(f"aocs.{name}", sources=[])]


setup(ext_modules=_extensions(), cmdclass={"build_ext": BuildCompiledKernel})
