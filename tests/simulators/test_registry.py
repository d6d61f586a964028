"""The plugin layer: lookup by name, duplicate names, failing plugins, support checks."""

import types

import pytest

from simulators.errors import DuplicateSimulatorError, UnknownSimulatorError, UnsupportedError
from simulators.hookspecs import hookimpl
from simulators.interface import Simulator
from simulators.registry import Registry


class _Echo(Simulator):
    name = "echo-test"
    version = "1.2"
    dims = (2,)
    tests = ("fixed_lateral",)
    can_pack = False

    def run_test(self, packing, test, params, progress=None):  # pragma: no cover - never run
        raise NotImplementedError


def _plugin(*classes):
    mod = types.ModuleType("fake_plugin")

    @hookimpl
    def stiffcal_register_simulators(register):
        for c in classes:
            register(c)

    mod.stiffcal_register_simulators = stiffcal_register_simulators
    return mod


def test_unknown_name_lists_valid_choices():
    reg = Registry(entry_points=False)
    reg.add_plugin(_plugin(_Echo), source="test")
    with pytest.raises(UnknownSimulatorError) as err:
        reg.get("nope")
    assert "'nope'" in str(err.value) and "echo-test" in str(err.value)


def test_registered_plugin_is_found_with_its_source():
    reg = Registry(entry_points=False)
    reg.add_plugin(_plugin(_Echo), source="fake-dist 9.9")
    entry = {e.name: e for e in reg.entries()}["echo-test"]
    assert entry.source == "fake-dist 9.9"
    assert entry.describe()["dims"] == [2] and entry.describe()["version"] == "1.2"
    assert isinstance(reg.get("echo-test"), _Echo)


def test_duplicate_name_is_an_error():
    class _Twin(_Echo):
        pass

    reg = Registry(entry_points=False)
    reg.add_plugin(_plugin(_Echo), source="a", name="plugin_a")
    with pytest.raises(DuplicateSimulatorError, match="'echo-test' is registered twice: by a and by b"):
        reg.add_plugin(_plugin(_Twin), source="b", name="plugin_b")


def test_failing_plugin_is_reported_by_name_not_raised():
    mod = types.ModuleType("broken_plugin")

    @hookimpl
    def stiffcal_register_simulators(register):
        raise ImportError("needs libfoo")

    mod.stiffcal_register_simulators = stiffcal_register_simulators
    reg = Registry(entry_points=False)
    reg.add_plugin(mod, source="broken", name="broken_plugin")
    assert [f.plugin for f in reg.failures] == ["broken_plugin"]
    assert "libfoo" in reg.failures[0].error


def test_unsupported_dimension_and_test_raise_before_work():
    sim = _Echo()
    with pytest.raises(UnsupportedError, match="dim = 3"):
        sim.check_dim(3)
    with pytest.raises(UnsupportedError, match="constant_stress"):
        sim.check_test("constant_stress")
    with pytest.raises(UnsupportedError, match="cannot make packings"):
        sim.make_packing(None)
