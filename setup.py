"""Build of the optional compiled dump parser (postproc/io/_fastparse.c); everything else is in
pyproject.toml. ``pip install -e .`` (scripts/setup.sh) compiles it in place; if it is missing,
postproc.io.dump falls back to its numpy/pandas parser (same tables, slower)."""

from setuptools import Extension, setup

setup(ext_modules=[Extension("postproc.io._fastparse", ["postproc/io/_fastparse.c"],
                             extra_compile_args=["-O3"], optional=True)])
