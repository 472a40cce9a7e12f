"""One exception root for the repository: every exception class defined in lingp_mpc_ros/ or
sim_bridge/ derives from LingpError, so ``except LingpError`` is the only catch a caller needs."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

from lingp_mpc_ros.errors import LingpError, ParameterError
from sim_bridge.errors import SimBridgeError, SimConfigError


def defined_exception_classes() -> dict[str, type]:
    """Every BaseException subclass defined (not just imported) in the two packages, nested ones too."""
    found: dict[str, type] = {}

    def visit(owner, module_name: str) -> None:
        for _, obj in inspect.getmembers(owner, inspect.isclass):
            if obj.__module__ != module_name or obj.__qualname__ in found:
                continue
            if issubclass(obj, BaseException):
                found[f"{module_name}.{obj.__qualname__}"] = obj
            visit(obj, module_name)

    for package_name in ("lingp_mpc_ros", "sim_bridge"):
        package = importlib.import_module(package_name)
        names = [package_name] + [info.name for info in pkgutil.walk_packages(package.__path__, prefix=package_name + ".")]
        for name in names:
            if name.endswith("__main__"):  # runs the CLI on import
                continue
            visit(importlib.import_module(name), name)
    return found


def test_every_exception_class_derives_from_lingp_error():
    classes = defined_exception_classes()
    # The walk really reaches the known classes of both packages (and of subpackages).
    assert {"lingp_mpc_ros.errors.ParameterError", "lingp_mpc_ros.bag.errors.BagError",
            "sim_bridge.errors.SimConfigError", "sim_bridge.state.UnknownDroneError"} <= set(classes)
    outside = sorted(name for name, cls in classes.items() if not issubclass(cls, LingpError))
    assert outside == []


def test_simulator_config_errors_are_parameter_errors():
    # A bad sim parameter is caught wherever a bad parameter is (nodes, CLI), and stays a ValueError.
    assert issubclass(SimConfigError, ParameterError) and issubclass(SimConfigError, ValueError)
    assert issubclass(SimBridgeError, LingpError)
