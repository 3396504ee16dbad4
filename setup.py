"""Build hook: brdfdiff's wheel carries its kernels compiled (brdfdiff.precompute.prebuild).

Everything else about the package is declared in pyproject.toml.  After the package is copied
into the build folder, ``build_py`` compiles every numba kernel of that copy into
``brdfdiff/_kernels/`` (about a minute on two cores), so that the installed package answers its
first comparison in seconds instead of compiling for minutes.  The wheel is therefore tagged
for this Python and platform.  ``BRDFDIFF_PREBUILD_KERNELS=0`` builds a wheel without them (the
kernels then compile on first use, as in an editable install, which never prebuilds).
"""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution


class BuildPyWithKernels(build_py):
    """``build_py``, then the kernels of the built copy compiled into it."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        if os.environ.get("BRDFDIFF_PREBUILD_KERNELS", "1") == "0":
            print("brdfdiff: BRDFDIFF_PREBUILD_KERNELS=0, building without prebuilt kernels",
                  file=sys.stderr)
            return
        lib = Path(self.build_lib).resolve()
        target = lib / "brdfdiff" / "_kernels"
        shutil.rmtree(target, ignore_errors=True)  # nothing of an earlier build in this wheel
        with tempfile.TemporaryDirectory(prefix="brdfdiff-build-cache-") as cache:
            # the workers import the built copy, and write nothing under the user's home
            env = dict(os.environ, BRDFDIFF_CACHE_DIR=cache,
                       PYTHONPATH=os.pathsep.join(p for p in (str(lib),
                                                              os.environ.get("PYTHONPATH"))
                                                  if p))
            print(f"brdfdiff: prebuilding kernels into {target}", file=sys.stderr, flush=True)
            subprocess.run([sys.executable, "-m", "brdfdiff.precompute.prebuild", "build",
                            str(target)], env=env, check=True)


class PlatformDistribution(Distribution):
    """The prebuilt kernels are machine code: a platform wheel, not ``py3-none-any``."""

    def has_ext_modules(self):
        return os.environ.get("BRDFDIFF_PREBUILD_KERNELS", "1") != "0"


setup(cmdclass={"build_py": BuildPyWithKernels}, distclass=PlatformDistribution)
