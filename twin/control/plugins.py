"""User controllers: ``[controller] type = "python"``, loaded from a file, a module or an installed package's entry point.

``class`` names the controller class in one of three ways:

* ``"controllers/my_law.py:MyLaw"``: a Python file (relative paths start at the scenario's folder) and a class in it;
* ``"my_package.laws:MyLaw"``: an importable module and a class in it;
* ``"my-law"`` (no ``:``): an entry point of that name in the group ``twin.controllers`` (an installed package's
  ``[project.entry-points."twin.controllers"] my-law = "my_package.laws:MyLaw"``).

The class must subclass :class:`~twin.control.base.Controller` (one spring, one valve) or, on a described network
rig, :class:`~twin.control.rig_controller.RigController` (readings and commands by name); it is built as
``MyLaw(rate, **params)``.
``params`` (the ``[controller.params]`` table) are converted first: a parameter the class declares in its
``param_units`` mapping (name -> SI unit in pint syntax, e.g. ``{"c_sky": "N*s/m"}``) takes a bare SI number or a
quantity string (``"1.5 kN*s/m"``) and reaches the constructor as a float in that unit; any other parameter is
passed as TOML gave it (a number, string, boolean, array or table).

A file is executed afresh at every load (an edited plugin is what runs), as a module named after its path's hash,
so a sweep or compare worker, which receives only the scenario, loads it again from the file. Its folder is added at
the end of ``sys.path``, so helper modules beside it import by name (``import my_filters``; a name an installed
module has is that module's). A plugin that exits while it loads (``sys.exit``, an argument parser at import) is a
:class:`PluginError` too. Every problem raises
:class:`PluginError` naming the scenario key (``controller.class`` or ``controller.params.<name>``).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import inspect
import io
import math
import re
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

from ..util.units import UnitError, to_si
from .base import Controller
from .rig_controller import RigController

ENTRY_POINT_GROUP = "twin.controllers"


class PluginError(ValueError):
    """A user controller that cannot be loaded or built; ``key`` is the scenario key to blame."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key
        self.message = message


def split_spec(spec: str) -> tuple[str, str] | None:
    """``"where:Class"`` -> ``("where", "Class")``; None for an entry-point name (no ``:``)."""
    where, colon, name = spec.rpartition(":")
    return (where, name) if colon else None


def is_file_spec(where: str) -> bool:
    """Whether the part before ``:`` names a file (ends in ``.py`` or holds a path separator) rather than a module."""
    return where.endswith(".py") or "/" in where or "\\" in where


def plugin_file(where: str, base_dir: Path) -> Path:
    """The plugin file ``where`` names (relative to ``base_dir``)."""
    path = Path(where)
    return path if path.is_absolute() else base_dir / path


def _from_file(path: Path, name: str, base_dir: Path | None) -> Any:
    """``name`` of the file ``path``; ``base_dir``: where the spec's relative path started (None: it was absolute)."""
    try:
        is_file = path.is_file()
    except (OSError, ValueError):
        is_file = False
    if not is_file:
        start = f"; a relative path starts at {base_dir}" if base_dir is not None else ""
        raise PluginError("controller.class", f"expected a Python file and a class (file.py:Class{start}), {path} not found")
    module_name = "_twin_plugin_" + hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise PluginError("controller.class", f"{path} cannot be loaded as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # dataclasses and pickle look classes up by module
    folder = str(path.resolve().parent)
    if folder not in sys.path:  # the plugin's helper modules beside it import (after every installed module: none is shadowed)
        sys.path.append(folder)
    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said):  # an argument parser's usage text, say: in the one-line error if it fails
            spec.loader.exec_module(module)
    except (Exception, SystemExit) as err:  # noqa: BLE001 - any error in the user's file is this key's error, an exit too
        sys.modules.pop(module_name, None)
        last = said.getvalue().strip().splitlines()[-1:] or [""]
        quoted = f"; it wrote {last[0].strip()!r} to stderr" if last[0].strip() else ""
        raise PluginError("controller.class", f"{path} raised {_what(err)} while loading{_exit_hint(err)}{quoted}") from None
    sys.stderr.write(said.getvalue())  # what a plugin that loaded says goes where it meant it to
    return _attribute(module, name, str(path))


def _exit_hint(err: BaseException) -> str:
    """What to say of a plugin that exits while it loads (``sys.exit``, an argument parser at import)."""
    return " (a plugin must not exit: parse arguments under if __name__ == '__main__')" if isinstance(err, SystemExit) else ""


def _from_module(where: str, name: str) -> Any:
    try:
        module = importlib.import_module(where)
    except ImportError as err:
        raise PluginError("controller.class", f"expected an importable module:Class, cannot import {where!r}: {err}") from None
    except (Exception, SystemExit) as err:  # noqa: BLE001
        raise PluginError("controller.class", f"module {where!r} raised {_what(err)} while loading{_exit_hint(err)}") from None
    return _attribute(module, name, f"module {where!r}")


def _from_entry_point(name: str) -> Any:
    found = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        known = sorted({ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)})
        listing = f"installed: {', '.join(known)}" if known else "none is installed"
        raise PluginError(
            "controller.class", f"expected file.py:Class, module:Class or the name of a {ENTRY_POINT_GROUP!r} entry point, got {name!r} ({listing})"
        )
    try:
        return found[0].load()
    except (Exception, SystemExit) as err:  # noqa: BLE001
        raise PluginError("controller.class", f"entry point {name!r} ({found[0].value}) cannot be loaded: {_what(err)}") from None


def _attribute(module: Any, name: str, where: str) -> Any:
    if not name.isidentifier():
        raise PluginError("controller.class", f"expected a class name after ':', got {name!r}")
    try:
        return getattr(module, name)
    except AttributeError:
        raise PluginError("controller.class", f"{where} has no class {name!r}") from None


def _what(err: BaseException) -> str:
    return " ".join(f"{type(err).__name__}: {err}".split())


def load_class(spec: str, base_dir: Path) -> type[Controller] | type[RigController]:
    """The controller class ``spec`` names (module docstring), checked to subclass :class:`Controller` or
    :class:`~.rig_controller.RigController` (a described rig's many valves)."""
    parts = split_spec(spec)
    if parts is None:
        cls = _from_entry_point(spec)
    else:
        where, name = parts
        if not where:
            raise PluginError("controller.class", f"expected file.py:Class, module:Class or an entry-point name, got {spec!r}")
        cls = (
            _from_file(plugin_file(where, base_dir), name, None if Path(where).is_absolute() else base_dir)
            if is_file_spec(where)
            else _from_module(where, name)
        )
    if not (isinstance(cls, type) and issubclass(cls, (Controller, RigController))):
        raise PluginError("controller.class", f"expected a subclass of twin.control.Controller (or RigController), {spec!r} is {cls!r}")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(getattr(cls, "__abstractmethods__", ())))
        raise PluginError("controller.class", f"{cls.__name__} does not implement {missing}")
    return cls


def convert_params(cls: type, params: Mapping[str, Any]) -> dict[str, Any]:
    """``params`` as the constructor gets them: the ones in ``cls.param_units`` in SI floats, the others as given."""
    units = getattr(cls, "param_units", {}) or {}
    out: dict[str, Any] = {}
    for name, value in params.items():
        if name in units:
            try:
                out[name] = to_si(value, units[name])
            except UnitError as err:
                raise PluginError(f"controller.params.{name}", str(err)) from None
        else:
            out[name] = value
    return out


def si_params(cls: type, params: Mapping[str, Any]) -> dict[str, float]:
    """The ones of ``params`` that ``cls.param_units`` declares, in SI (as :func:`convert_params` hands them over)."""
    units = getattr(cls, "param_units", {}) or {}
    return {name: value for name, value in convert_params(cls, params).items() if name in units}


def build_plugin(spec: str, rate: float, params: Mapping[str, Any], base_dir: Path) -> Controller | RigController:
    """Load ``spec``'s class and build it as ``cls(rate, **params)`` (params converted: :func:`convert_params`)."""
    cls = load_class(spec, base_dir)
    kwargs = convert_params(cls, params)
    try:
        inspect.signature(cls).bind(rate, **kwargs)
    except TypeError as err:
        unknown = [name for name in kwargs if not _accepts(cls, name)]
        key = f"controller.params.{unknown[0]}" if unknown else "controller.params"
        raise PluginError(key, f"{cls.__name__}(rate, **params) refuses them: {err}") from None
    try:
        controller = cls(rate, **kwargs)
    except (Exception, SystemExit) as err:  # noqa: BLE001 - the constructor's complaint about its params (or its exit)
        raise _constructor_error(cls, params, err) from None
    if not (isinstance(getattr(controller, "rate", None), (int, float)) and math.isclose(controller.rate, rate)):
        base = "RigController" if isinstance(controller, RigController) else "Controller"
        raise PluginError("controller.class", f"{cls.__name__} must call {base}.__init__(self, rate) (its rate is not the controller.rate given)")
    return controller


_QUANTITY = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*[A-Za-z%°µ]")
"""A string that reads as a number with a unit (``"7 V"``, ``"1.2 kN*s/m"``)."""


def _constructor_error(cls: type, params: Mapping[str, Any], err: BaseException) -> PluginError:
    """The constructor's failure; where a parameter it got as a string reads as a quantity (``"7 V"``, not declared
    in ``param_units``), the error names that parameter and how to have it converted."""
    units = getattr(cls, "param_units", {}) or {}
    quantity = next((n for n, v in params.items() if n not in units and isinstance(v, str) and _QUANTITY.match(v)), None)
    message = f"{cls.__name__}(rate, **params) raised {_what(err)}"
    if quantity is None:
        return PluginError("controller.params", message)
    return PluginError(
        f"controller.params.{quantity}",
        f"{message}; {quantity} = {params[quantity]!r} reached it as a string: declare its SI unit on the class "
        f"(param_units = {{{quantity!r}: ...}}, pint syntax such as 'V', 'm' or 'N*s/m') and the twin hands it over "
        "converted to SI (docs/controllers-yours.md)",
    )


def _accepts(cls: type, name: str) -> bool:
    try:
        ps = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return True
    return name in ps or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in ps.values())


def source_sha256(spec: str, base_dir: Path) -> str | None:
    """SHA-256 of the file that defines ``spec``'s class (the plugin file, or the module's source), None if unknown."""
    parts = split_spec(spec)
    try:
        if parts is None:
            found = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == spec]
            if not found:
                return None
            where = found[0].value.partition(":")[0].strip()
        else:
            where = parts[0]
            if is_file_spec(where):
                return hashlib.sha256(plugin_file(where, base_dir).read_bytes()).hexdigest()
        module = importlib.util.find_spec(where)
        origin = module.origin if module is not None else None
        return hashlib.sha256(Path(origin).read_bytes()).hexdigest() if origin else None
    except (OSError, ValueError, ImportError):
        return None
