"""Every config dataclass's defaults equal its YAML, and its YAML holds every one of its fields.

The config classes are found, not listed: every ``load_*`` function of the package (all
arguments defaulted, returning a frozen dataclass) is a loader of a params file, and its
class, with every dataclass nested in it, is checked against what the loader read:

- a field with a default: the loaded value equals the default (``GPConfig()`` is what
  ``params/gp.yaml`` says), so code that builds a class without a file gets the file's values;
- a field without a default (``Timing``): the class is built only from the file, and the
  loaded value is the file's;
- every field with a default is written in the file, or derives from ``params/timing.yaml``
  (the module's ``TIMING_KEYS``) or from a vehicle type of ``params/vehicles.yaml`` (the
  module's ``VEHICLE_KEYS``): no parameter lives in code alone.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import typing
from typing import Any, Mapping

import pytest

import lingp_mpc_ros
import sim_bridge
from lingp_mpc_ros.params import node_params

#: Loaders the discovery must find at least (a floor, not the list that is checked).
EXPECTED_AT_LEAST = {"GPConfig", "GapParams", "FlyParams", "FlightDataParams", "TableParams", "MpcParams",
                     "SimConfig", "Timing", "BoParams", "PlannerParams", "NmpcParams", "QuadrotorParams"}


def _modules():
    for package in (lingp_mpc_ros, sim_bridge):
        for info in pkgutil.walk_packages(package.__path__, f"{package.__name__}."):
            if info.name.endswith("__main__") or ".nodes." in info.name or info.name.endswith("bridge_node"):
                continue  # the CLI entry point runs at import; the nodes declare ROS parameters (test_node_parameters)
            yield importlib.import_module(info.name)


def _loaders() -> dict[str, tuple[Any, type, Mapping[str, str]]]:
    """Class name -> (loader, class, the module's keys derived from timing.yaml or vehicles.yaml)."""
    found = {}
    for module in _modules():
        for name, fn in vars(module).items():
            if not (name.startswith("load_") and inspect.isfunction(fn) and fn.__module__ == module.__name__):
                continue
            if any(p.default is inspect.Parameter.empty for p in inspect.signature(fn).parameters.values()):
                continue  # needs a path: a data importer, not a params loader
            cls = typing.get_type_hints(fn).get("return")
            if inspect.isclass(cls) and dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen:
                derived = {**getattr(module, "TIMING_KEYS", {}), **getattr(module, "VEHICLE_KEYS", {})}
                found[cls.__name__] = (fn, cls, derived)
    return found


LOADERS = _loaders()


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _section(fn) -> Mapping[str, Any]:
    """The file section a loader reads: its defaulted path and node name, as node_params finds it."""
    args = {p.name: p.default for p in inspect.signature(fn).parameters.values()}
    if "node_name" not in args:  # load_timing: its own file
        from lingp_mpc_ros.timing import SECTION, timing_path

        return node_params(timing_path(), SECTION)
    return node_params(args["path"], args["node_name"])


def _block(cls: type, section: Mapping[str, Any]) -> Mapping[str, Any]:
    """The mapping of ``section`` that ``cls`` is built from: the section, or the sub-mapping
    (``gp``, ``flight_data``, ``model``) with the most keys that are fields of ``cls``."""
    fields = {f.name for f in dataclasses.fields(cls)}
    candidates = [section] + [v for v in section.values() if isinstance(v, Mapping)]
    overlap = [len(set(c) & fields) for c in candidates]
    best = max(overlap)
    assert best > 0 and overlap.count(best) == 1, f"{cls.__name__}: no single mapping of its section fits its fields"
    return candidates[overlap.index(best)]


def _check(obj: Any, reference: Any, cls: type, block: Mapping[str, Any], timing_keys: Mapping[str, str], prefix: str,
           problems: list[str]) -> None:
    """``reference``: the default instance the loaded ``obj`` must equal (None: the fields' defaults), e.g.
    BoParams().force_gp, which is not GPConfig()."""
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        value = getattr(obj, f.name)
        default = _default(f) if reference is None else getattr(reference, f.name)
        in_file = f.name in block
        if default is dataclasses.MISSING:
            # Built only from the file: the loaded value is the file's (mappings are built into dataclasses).
            if in_file and not isinstance(block[f.name], Mapping):
                written = block[f.name]
                if (tuple(written) if isinstance(written, list) else written) != value:
                    problems.append(f"{name}: loaded {value!r}, the file says {written!r}")
            continue
        if value != default:
            problems.append(f"{name}: the file gives {value!r}, the dataclass default is {default!r}")
        if not in_file and name not in timing_keys:
            problems.append(f"{name}: not in the file (default {default!r} lives in code only)")
        if dataclasses.is_dataclass(default) and in_file and isinstance(block[f.name], Mapping):
            _check(value, default, type(default), block[f.name], timing_keys, f"{name}.", problems)


def test_discovery_finds_every_loader_named_in_the_issue():
    assert EXPECTED_AT_LEAST <= set(LOADERS), sorted(EXPECTED_AT_LEAST - set(LOADERS))


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_defaults_equal_the_file_and_the_file_holds_every_field(name):
    fn, cls, timing_keys = LOADERS[name]
    problems: list[str] = []
    _check(fn(), None, cls, _block(cls, _section(fn)), timing_keys, "", problems)
    assert problems == []


def test_a_default_that_differs_from_the_file_is_caught():
    # The check itself: GPConfig with another default restart count must be reported.
    fn, cls, timing_keys = LOADERS["GPConfig"]
    changed = dataclasses.replace(fn(), restarts=7)
    problems: list[str] = []
    _check(changed, None, cls, _block(cls, _section(fn)), timing_keys, "", problems)
    assert problems == ["restarts: the file gives 7, the dataclass default is 1"]
