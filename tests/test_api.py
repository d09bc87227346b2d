"""The public API: every advertised name resolves, and ``import trackopt`` stays light."""

import subprocess
import sys

import pytest

import trackopt


@pytest.mark.parametrize("name", sorted(trackopt._LAZY) + sorted(trackopt.__all__))
def test_every_exported_name_resolves_to_the_object_not_a_module(name):
    """Importing every submodule first: a submodule named like an export would shadow it."""
    import importlib
    import pkgutil
    import types
    for m in pkgutil.walk_packages(trackopt.__path__, "trackopt."):
        if not m.name.startswith("trackopt.cli") and m.name != "trackopt.__main__":
            importlib.import_module(m.name)
    obj = getattr(trackopt, name)
    assert obj is not None and not isinstance(obj, types.ModuleType)


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        trackopt.nope


def test_import_trackopt_does_not_import_heavy_optional_parts():
    code = ("import sys, trackopt; heavy = [m for m in ('ompl', 'dask', 'distributed', "
            "'matplotlib.pyplot', 'scipy.optimize') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
