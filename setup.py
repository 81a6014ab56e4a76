"""Packaging: everything is in pyproject.toml except the package list, which needs one mapping that
pyproject's automatic discovery cannot express: the dashboard (``static/``, at the top of the
checkout) is shipped inside the wheel as ``app/static``, where ``app.main`` looks for it first."""
from setuptools import find_namespace_packages, setup

# Every package under app/ and core/, found anew at each build (new sub-packages need no entry here).
PACKAGES = find_namespace_packages(include=["app*", "core*"], exclude=["*.__pycache__"])

setup(packages=[*PACKAGES, "app.static"], package_dir={"app.static": "static"})
