"""Build step that pyproject.toml cannot declare: the C hydrodynamics callback.

It is compiled against the MuJoCo headers of the ``mujoco-core`` wheel in the build
environment. ``optional=True``: without a C compiler the install still succeeds, and
lfmujoco then falls back to its Python callback (the same results, about three times
slower), and says so.
"""

import importlib.util
import os

from setuptools import Extension, setup


def _mujoco_include() -> list[str]:
    spec = importlib.util.find_spec("mujoco")  # finds the package without importing it
    if spec is None or not spec.submodule_search_locations:
        return []
    for root in spec.submodule_search_locations:
        include = os.path.join(root, "include")
        if os.path.isfile(os.path.join(include, "mujoco", "mujoco.h")):
            return [include]
    return []


setup(
    ext_modules=[
        Extension(
            "lfmujoco._hydro",
            ["lfmujoco/_hydro.c"],
            include_dirs=_mujoco_include(),
            extra_compile_args=["-O2"],
            optional=True,
        )
    ]
)
