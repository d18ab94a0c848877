"""YAML -> validated, frozen dataclasses.

Every error is a :class:`ConfigError` whose text is one line naming the file,
the key path and what was expected, e.g.::

    configs/vehicle.yaml: vehicle.mass: expected a number > 0 (kg), got -1

The loader is generic: it walks the type hints of a dataclass, so a new
section or gain file is a new dataclass, not new parsing code.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import reprlib
import types
import typing
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import yaml

from .params import (
    Config,
    HomeParams,
    MagneticField,
    SensorParams,
    SimulationParams,
    VehicleParams,
    WindParams,
)

__all__ = [
    "shipped_or_path",
    "ConfigError",
    "CONFIG_DIR",
    "SECTION_FILES",
    "read_yaml",
    "build",
    "load_dataclass",
    "load_config",
    "parse_set",
    "apply_sets",
    "to_plain",
    "add_config_args",
    "config_from_args",
]

#: The configs/ folder that ships with the project (next to the package).
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"

#: section name -> (dataclass, file name in configs/)
SECTION_FILES: dict[str, tuple[type, str]] = {
    "vehicle": (VehicleParams, "vehicle.yaml"),
    "sensors": (SensorParams, "sensors.yaml"),
    "magnetic_field": (MagneticField, "magnetic_field.yaml"),
    "wind": (WindParams, "wind.yaml"),
    "home": (HomeParams, "home.yaml"),
    "simulation": (SimulationParams, "simulation.yaml"),
}

#: ``--set plant.KEY=VALUE``: the vehicle that flies differs from the laws' model (``vehicle``) in KEY.
PLANT = "plant"

#: Files larger than this are refused before parsing (a YAML bomb guard).
MAX_FILE_BYTES = 1 << 20
#: Nesting deeper than this is refused.
MAX_DEPTH = 32


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 2, 4, 4, 40, 40


class ConfigError(ValueError):
    """A configuration value is wrong; ``str(err)`` is one line.

    Parameters
    ----------
    file : str
        The file the value came from (or ``--set`` for the command line).
    key : str
        Dotted key path, e.g. ``vehicle.mass``.
    expected : str
        What was expected, in words.
    got : object, optional
        The offending value, shown with ``repr`` (truncated).
    """

    def __init__(self, file: str, key: str, expected: str, got: Any = dataclasses.MISSING):
        self.file, self.key, self.expected = str(file), key, expected
        text = f"{self.file}: {key or '<top>'}: expected {expected}"
        if got is not dataclasses.MISSING:
            r = _REPR.repr(got)  # bounded: an alias bomb must not be expanded to print it
            text += f", got {r if len(r) <= 60 else r[:57] + '...'}"
        super().__init__(text.replace("\n", " "))


def shipped_or_path(name_or_path: str | os.PathLike[str], folder: Path, kind: str) -> Path:
    """A shipped file by name (``folder/NAME.yaml``) or a path as given (one with a suffix).

    A name that is not shipped is a :class:`ConfigError` listing the shipped ones, ``kind`` its key.
    """
    p = Path(name_or_path)
    if p.suffix:
        return p
    p = folder / f"{name_or_path}.yaml"
    if not p.exists():
        names = ", ".join(sorted(q.stem for q in folder.glob("*.yaml")))
        raise ConfigError(str(name_or_path), kind, f"a {kind} name (one of: {names}) or a YAML path")
    return p


def read_yaml(path: str | os.PathLike[str]) -> Any:
    """Read a YAML file with ``yaml.safe_load``; errors become ConfigError.

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    object
        The parsed document (``{}`` for an empty file).
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(str(p), "", f"a file of at most {MAX_FILE_BYTES} bytes", size)
        text = p.read_text(encoding="utf-8")
    except ConfigError:
        raise
    except FileNotFoundError:
        raise ConfigError(str(p), "", "an existing file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(str(p), "", f"a readable UTF-8 file ({exc.__class__.__name__})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "document"
        problem = getattr(exc, "problem", None) or exc.__class__.__name__
        raise ConfigError(str(p), where, f"valid YAML ({problem})") from None
    except RecursionError:
        raise ConfigError(str(p), "", "YAML nested less deeply") from None
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. !!float 'x' raises ValueError
        raise ConfigError(str(p), "document", f"valid YAML values ({exc.__class__.__name__})") from None
    return {} if data is None else data


def _unit(meta: Mapping[str, Any]) -> str:
    u = meta.get("unit")
    return f" ({u})" if u and u != "-" else ""


def _check_number(value: Any, meta: Mapping[str, Any], file: str, key: str, kind: type) -> Any:
    if kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        word = "an integer"
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        word = "a number"
    bounds = []
    for name, sym in (("gt", ">"), ("ge", ">="), ("le", "<=")):
        if meta.get(name) is not None:
            bounds.append(f"{sym} {meta[name]:g}")
    expected = word + (" " + " and ".join(bounds) if bounds else "") + _unit(meta)
    if ok and isinstance(value, int) and abs(value) > 2**1023:  # math.isfinite would overflow
        raise ConfigError(file, key, "a finite " + expected.removeprefix("a ").removeprefix("an "), value)
    if not ok or not math.isfinite(value):
        raise ConfigError(file, key, "a finite " + expected.removeprefix("a ").removeprefix("an "), value)
    if kind is int and abs(value) > 2**53:
        raise ConfigError(file, key, expected, value)
    gt, ge, le = meta.get("gt"), meta.get("ge"), meta.get("le")
    if (gt is not None and not value > gt) or (ge is not None and not value >= ge) or (
        le is not None and not value <= le
    ):
        raise ConfigError(file, key, expected, value)
    return kind(value)


def build(cls: type, data: Any, file: str, key: str = "", _depth: int = 0) -> Any:
    """Build a dataclass (or a typed value) from parsed YAML, validating it.

    Parameters
    ----------
    cls : type
        A dataclass, or a type hint such as ``float``, ``tuple[float, float]``,
        ``Literal["a", "b"]``.
    data : object
        The parsed YAML value.
    file : str
        Named in errors.
    key : str
        Dotted key path of ``data``, named in errors.

    Returns
    -------
    object
        An instance of ``cls``.

    Raises
    ------
    ConfigError
        On unknown or missing keys, wrong types, non-finite numbers, values
        out of bounds.
    """
    return _build(cls, data, file, key, {}, _depth)


def _build(tp: Any, data: Any, file: str, key: str, meta: Mapping[str, Any], depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise ConfigError(file, key, "a structure nested less deeply")
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build_dataclass(tp, data, file, key, depth)
    if tp is float or tp is int:
        return _check_number(data, meta, file, key, tp)
    if tp is bool:
        if not isinstance(data, bool):
            raise ConfigError(file, key, "true or false", data)
        return data
    if tp is str:
        if not isinstance(data, str):
            raise ConfigError(file, key, "a string", data)
        return data
    if origin is Literal:
        choices = typing.get_args(tp)
        if data not in choices or isinstance(data, bool):
            raise ConfigError(file, key, "one of " + ", ".join(map(str, choices)), data)
        return data
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if data is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _build(arg, data, file, key, meta, depth + 1)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(data, (list, tuple)):
            raise ConfigError(file, key, "a list", data)
        if len(args) == 2 and args[1] is Ellipsis:
            items = [args[0]] * len(data)
        else:
            items = list(args)
            if len(items) != len(data):
                raise ConfigError(file, key, f"a list of {len(items)} items", data)
        return tuple(
            _build(a, v, file, f"{key}[{i}]", meta, depth + 1)
            for i, (a, v) in enumerate(zip(items, data))
        )
    if origin is dict:
        kt, vt = typing.get_args(tp)
        if not isinstance(data, Mapping):
            raise ConfigError(file, key, "a mapping", data)
        return {
            _build(kt, k, file, f"{key}.{k}", {}, depth + 1): _build(vt, v, file, f"{key}.{k}", meta, depth + 1)
            for k, v in data.items()
        }
    raise TypeError(f"config loader cannot build {tp!r}")  # a programming error, not bad input


def _build_dataclass(cls: type, data: Any, file: str, key: str, depth: int) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(file, key, f"a mapping of {cls.__name__} keys", data)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for k in data:
        if k not in fields:
            known = ", ".join(fields)
            raise ConfigError(file, _join(key, str(k)), f"a known key (one of: {known})", "unknown key")
    kwargs = {}
    for name, f in fields.items():
        sub = _join(key, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(file, sub, "this key (it is required)")
            continue
        kwargs[name] = _build(hints[name], data[name], file, sub, f.metadata, depth + 1)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except ValueError as exc:  # cross-field checks in __post_init__: "key: expected ..."
        sub, _, what = str(exc).partition(": expected ")
        raise ConfigError(file, _join(key, sub) if what else key, what or str(exc)) from None


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def load_dataclass(cls: type, path: str | os.PathLike[str], key: str = "") -> Any:
    """Load one YAML file into ``cls`` (see :func:`build`)."""
    return build(cls, read_yaml(path), str(path), key)


def parse_set(item: str) -> tuple[str, Any]:
    """Parse a ``--set section.key=value`` item; the value is read as YAML.

    Raises
    ------
    ConfigError
        If the item is not of the form ``key=value``.
    """
    k, sep, v = item.partition("=")
    if not sep or not k.strip():
        raise ConfigError("--set", item, "key=value, e.g. vehicle.mass=1.0")
    try:
        value = yaml.safe_load(v) if v.strip() else ""
    except yaml.YAMLError:
        raise ConfigError("--set", k.strip(), "a YAML scalar value", v) from None
    return k.strip(), value


def apply_sets(data: dict[str, Any], sets: list[tuple[str, Any]], section: str | None = None) -> dict[str, Any]:
    """Apply ``--set`` overrides to parsed YAML dicts, returning a new dict.

    Parameters
    ----------
    data : dict
        ``{section: parsed YAML}`` (or a single document when ``section`` is given).
    sets : list of (str, object)
        From :func:`parse_set`.
    """
    out = _deepcopy(data)
    for k, v in sets:
        parts = k.split(".")
        cur = out
        for p in parts[:-1]:
            nxt = cur.get(p) if isinstance(cur, dict) else None
            if not isinstance(nxt, dict):
                raise ConfigError("--set", k, "a key path into the configuration")
            cur = nxt
        cur[parts[-1]] = v
    return out


def _deepcopy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _deepcopy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_deepcopy(v) for v in d]
    return d


def load_config(
    config_dir: str | os.PathLike[str] | None = None,
    files: Mapping[str, str | os.PathLike[str]] | None = None,
    sets: list[str] | None = None,
) -> Config:
    """Load and validate the whole configuration.

    Parameters
    ----------
    config_dir : path-like, optional
        Folder with one YAML file per section (default: the shipped ``configs/``).
    files : mapping, optional
        ``{section: path}`` replacing a section's file (``--config vehicle=my.yaml``).
    sets : list of str, optional
        ``section.key=value`` overrides (``--set vehicle.mass=1.0``).

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
    """
    base = Path(config_dir) if config_dir is not None else CONFIG_DIR
    files = dict(files or {})
    for name in files:
        if name not in SECTION_FILES:
            raise ConfigError("--config", name, "a section (one of: " + ", ".join(SECTION_FILES) + ")")
    parsed = [parse_set(s) for s in (sets or [])]
    plant_sets = [(k.split(".", 1)[1], v) for k, v in parsed if k.split(".")[0] == PLANT and "." in k]
    parsed = [(k, v) for k, v in parsed if k.split(".")[0] != PLANT]
    for k, _ in parsed:
        if k.split(".")[0] not in SECTION_FILES:
            raise ConfigError("--set", k, "a key starting with a section (one of: "
                              + ", ".join((*SECTION_FILES, PLANT)) + ")")
    sections = {}
    for name, (cls, fname) in SECTION_FILES.items():
        path = Path(files.get(name, base / fname))
        if name == "simulation" and name not in files and not path.exists():
            raw: Any = {}
        else:
            raw = read_yaml(path)
        mine = [(k.split(".", 1)[1], v) for k, v in parsed if k.split(".")[0] == name and "." in k]
        if mine:
            if not isinstance(raw, dict):
                raise ConfigError(str(path), name, "a mapping", raw)
            raw = apply_sets(raw, mine)
        src = str(path) + (" (with --set)" if mine else "")
        sections[name] = build(cls, raw, src, name)
    plant_overrides = ()
    if plant_sets:
        names = {f.name for f in dataclasses.fields(VehicleParams)}
        for k, _ in plant_sets:
            if k not in names:
                raise ConfigError("--set", f"{PLANT}.{k}", "a vehicle key (one of: " + ", ".join(sorted(names)) + ")")
        raw = apply_sets(to_plain(sections["vehicle"]), plant_sets)
        plant = build(VehicleParams, raw, "--set", PLANT)  # validated as a vehicle: plant.mass=-1 is refused
        plant_overrides = tuple((k, getattr(plant, k)) for k in dict(plant_sets))
    return Config(**sections, plant_overrides=plant_overrides)


def to_plain(obj: Any) -> Any:
    """A dataclass tree -> plain dicts/lists/scalars (for JSON and YAML output)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    return obj


def add_config_args(p: argparse.ArgumentParser) -> None:
    """The options every command that loads the configuration takes (px4-smc and the sitl tools)."""
    p.add_argument("--config-dir", metavar="DIR", help="folder of section YAML files (default: configs/)")
    p.add_argument(
        "--config", metavar="SECTION=FILE", action="append", default=[],
        help="replace one section's file, e.g. --config vehicle=my_vehicle.yaml (repeatable)",
    )
    p.add_argument(
        "--set", metavar="KEY=VALUE", action="append", default=[], dest="sets",
        help="override one key, e.g. --set vehicle.mass=1.0 (repeatable)",
    )


def config_from_args(args: argparse.Namespace, extra_sets: Sequence[str] = ()):
    """Load the configuration named by :func:`add_config_args` options; :class:`ConfigError` on bad input."""
    files = {}
    for item in args.config:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ConfigError("--config", item, "SECTION=FILE, e.g. vehicle=my_vehicle.yaml")
        files[name] = path
    return load_config(args.config_dir, files, list(args.sets) + list(extra_sets))
