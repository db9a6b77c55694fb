"""The FMUs' log messages reach Python (cosim/fmu_log.py): each instance's to its own sink,
FMI 2.0 (through fmpy's native proxy, told apart by componentEnvironment) and FMI 3.0 alike,
the default sink the cosim.fmu logger; without fmpy's proxy library, fmpy's own callbacks."""

from __future__ import annotations

import logging
import sys

import pytest

from cosim import fmu_log
from cosim.fmu import FmuInstance, load_fmu
from cosim.paths import fmu_dir


@pytest.mark.parametrize("name", ["rac_controller", "rac_controller_fmi3"])
def test_each_instance_gets_its_own_messages(name: str, caplog: pytest.LogCaptureFixture
                                             ) -> None:
    fmu = load_fmu(fmu_dir() / f"{name}.fmu")
    said: dict[str, list[tuple[int, str]]] = {"a": [], "b": []}
    try:
        a = FmuInstance(fmu, "a", sink=lambda s, m: said["a"].append((s, m)))
        b = FmuInstance(fmu, "b", sink=lambda s, m: said["b"].append((s, m)))
        c = FmuInstance(fmu, "c")                  # the default: the cosim.fmu logger
        for inst, kp in ((a, -1.0), (b, -2.0), (c, -3.0)):
            with pytest.raises(Exception, match="ExitInitializationMode"):
                inst.initialize(parameters={"kp": kp})
            inst.close(terminate=False)
            inst.close(terminate=False)            # a second close does nothing
    finally:
        fmu.cleanup()
    assert [s for s, _ in said["a"]] == [3] and "kp (-1)" in said["a"][0][1]
    assert [s for s, _ in said["b"]] == [3] and "kp (-2)" in said["b"][0][1]
    records = [r for r in caplog.records if r.name == "cosim.fmu"]
    assert len(records) == 1 and records[0].levelno == logging.ERROR
    assert records[0].getMessage().startswith("c: kp (-3)")
    assert fmu._library is None                    # unloaded once, after the last instance


def test_without_fmpys_proxy_library_fmi2_instances_use_fmpys_callbacks(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "fmpy.logging", None)   # its import fails
    routes = fmu_log._Fmi2Routes()
    callbacks, number = routes.callbacks(lambda s, m: None)
    assert callbacks is fmu_log.defaultCallbacks and number == 0
    routes.release(number)
    assert routes._sinks == {}


def test_a_message_of_an_instance_it_does_not_route_is_printed_as_fmpy_does(
        capsys: pytest.CaptureFixture[str]) -> None:
    fmu_log.FMI2_ROUTES._log(None, b"x", 1, b"logAll", b"from fmpy's own instance")
    assert capsys.readouterr().out == "[WARNING] from fmpy's own instance\n"
