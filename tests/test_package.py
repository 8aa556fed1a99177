"""The package's public surface: curated, documented, defined in the package."""

from __future__ import annotations

import importlib
import inspect

import pytest

import planner

PACKAGES = (
    "planner",
    "planner.model",
    "planner.world",
    "planner.collision",
    "planner.kinematics",
    "planner.constraints",
    "planner.planning",
    "planner.planning.ompl",
    "planner.trajectory",
    "planner.io",
    "planner.bench",
)


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_is_defined_documented_and_listed_once(name):
    module = importlib.import_module(name)
    assert module.__doc__ and module.__doc__.strip(), f"{name} has no docstring"
    exported = module.__all__
    assert len(exported) == len(set(exported)), f"{name}.__all__ lists a name twice"
    missing = [n for n in exported if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ lists names it lacks: {missing}"
    for n in exported:
        obj = getattr(module, n)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__.startswith("planner."), f"{name}.{n} is not ours"
            assert inspect.getdoc(obj), f"{name}.{n} has no docstring"


def test_version():
    assert planner.__version__.count(".") == 2
