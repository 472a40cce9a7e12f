"""Load parameters from ``params/*.yaml`` files in the ROS 2 ``ros__parameters`` layout.

A file looks like::

    /mpc_controller:
      ros__parameters:
        horizon: 20
        weights:
          q_position: [10.0, 10.0, 20.0]

The same files feed the rclpy nodes (``--ros-args --params-file``) and the in-process
core, so a value is written once. Nested mappings are kept as nested dicts here; ROS
flattens them to dotted names (``weights.q_position``), see :func:`flatten`.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

from lingp_mpc_ros.errors import ParameterError

T = TypeVar("T")


def params_dir() -> Path:
    """Return the directory holding the parameter files.

    ``LINGP_PARAMS_DIR`` overrides the default, which is ``params/`` at the
    repository root (the package is installed editable).
    """
    override = os.environ.get("LINGP_PARAMS_DIR")
    if override:
        return Path(override)
    return Path(__file__).resolve().parent.parent / "params"


def load_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read one YAML file into a dict, with an error that names the file."""
    path = Path(path)
    try:
        with path.open("r", encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except FileNotFoundError:
        raise ParameterError(f"parameter file {path} does not exist") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file {path}: expected a mapping at top level, got {type(data).__name__}")
    return data


def node_params(path: str | os.PathLike, node_name: str) -> dict[str, Any]:
    """Return the ``ros__parameters`` mapping of ``node_name`` in a params file.

    Parameters
    ----------
    path
        A YAML file, or a bare file name looked up in :func:`params_dir`.
    node_name
        The node's name with or without the leading ``/``.
    """
    path = Path(path)
    if not path.is_absolute() and not path.exists():
        path = params_dir() / path
    data = load_yaml(path)
    bare = node_name.lstrip("/")
    for key in (f"/{bare}", bare, f"/**/{bare}", "/**"):
        if key in data:
            block = data[key]
            if not isinstance(block, dict) or "ros__parameters" not in block:
                raise ParameterError(f"{path}: section {key!r} has no 'ros__parameters' mapping")
            return dict(block["ros__parameters"] or {})
    raise ParameterError(f"{path}: no section for node {node_name!r}; sections are {sorted(data)}")


def flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings to ROS-style dotted parameter names."""
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, prefix=f"{name}."))
        else:
            flat[name] = value
    return flat


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Nest ROS-style dotted parameter names back into mappings (the inverse of :func:`flatten`)."""
    nested: dict[str, Any] = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        block = nested
        for part in parents:
            block = block.setdefault(part, {})
        block[leaf] = value
    return nested


def build_nested_dataclass(cls: type[T], values: Mapping[str, Any], where: str,
                           nested: Mapping[str, Any] | None = None,
                           error: type[ParameterError] = ParameterError) -> T:
    """Build a (frozen) dataclass from a nested mapping, rejecting unknown keys at every level.

    A field whose default is a dataclass (a default instance or a ``default_factory``
    that is a dataclass type) is built, recursively, from the mapping under its name; keys
    it does not mention keep that class's defaults, and an empty YAML section (``None``)
    means all defaults. Nested fields add ``/<name>`` to ``where`` in error messages
    (e.g. ``"params/sim.yaml:/sim_bridge/effects/wind"``).

    Parameters
    ----------
    cls, values, where, error
        As for :func:`build_dataclass` (``error``: e.g. the simulator's SimConfigError).
    nested
        Field name -> dataclass type, or callable ``(mapping, where) -> value`` for fields
        that need their own checks; takes precedence over the automatic choice above.
    """
    builders = dict(nested or {})
    for f in dataclasses.fields(cls):
        sub = _dataclass_default_type(f)
        if sub is not None:
            builders.setdefault(f.name, sub)
    flat = dict(values)
    for key, build in builders.items():
        if key not in flat:
            continue
        value = {} if flat[key] is None else flat[key]
        if not isinstance(value, Mapping):
            raise error(f"{where}: '{key}' = {value!r}: expected a mapping")
        sub_where = f"{where}/{key}"
        flat[key] = (build_nested_dataclass(build, value, sub_where, error=error) if dataclasses.is_dataclass(build)
                     else build(value, sub_where))
    return build_dataclass(cls, flat, where, error)


def _dataclass_default_type(f: dataclasses.Field) -> type | None:
    """The dataclass type of a field's default (instance or ``default_factory``), else None."""
    if dataclasses.is_dataclass(f.default):
        return type(f.default)
    if f.default_factory is not dataclasses.MISSING and dataclasses.is_dataclass(f.default_factory):
        return f.default_factory
    return None


def build_dataclass(cls: type[T], values: Mapping[str, Any], where: str,
                    error: type[ParameterError] = ParameterError) -> T:
    """Build a (frozen) dataclass from a mapping, rejecting unknown keys.

    Missing keys keep the dataclass defaults. Lists are turned into tuples so
    the result stays hashable and immutable.

    Parameters
    ----------
    cls
        The dataclass type.
    values
        Parameter values, e.g. one section of :func:`node_params`.
    where
        Where the values came from, used in error messages (e.g. ``"params/sim.yaml:/sim_bridge"``).
    error
        The :class:`ParameterError` subclass raised for bad input.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise error(f"{where}: unknown parameter(s) {unknown} for {cls.__name__}; allowed: {sorted(fields)}")
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise error(f"{where}: cannot build {cls.__name__}: {exc}") from None
