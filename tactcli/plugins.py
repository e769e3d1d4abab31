"""Finding plug-ins: strategies, forward models and rigs from other packages.

Each kind is an entry-point group (`tactcli.strategies`, `tactcli.forward_models`,
`tactcli.rigs`), and any plug-in can also be named as `module:Attribute` on the command
line. Every failure to find or start one is a UsageError: one line naming the option,
the plug-in and the fix, exit 2, before any work (docs/extending.md).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json
from typing import Any

from tactcli.errors import UsageError


def available(group: str) -> list[str]:
    """The plug-ins installed in an entry-point group, by name."""
    return sorted(e.name for e in importlib.metadata.entry_points(group=group))


def find(spec: str, group: str, option: str, builtins: tuple[str, ...] = ()) -> Any:
    """The object `spec` names: an entry point's in `group`, or `module:Attribute`."""
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as e:
            raise UsageError(
                f"{option} {spec}: cannot import {module_name!r} ({e}); install the package "
                "or put it on PYTHONPATH"
            ) from e
        except Exception as e:
            raise UsageError(
                f"{option} {spec}: importing {module_name!r} failed "
                f"({type(e).__name__}: {e}); fix the plug-in"
            ) from e
        if not attr or not hasattr(module, attr):
            raise UsageError(f"{option} {spec}: {module_name} has no {attr!r}; check the name")
        return getattr(module, attr)
    eps = [e for e in importlib.metadata.entry_points(group=group) if e.name == spec]
    if not eps:
        names = ", ".join([*builtins, *available(group)]) or "none installed"
        raise UsageError(
            f"{option} {spec}: no such plug-in; choose one of {names} or give module:Class"
        )
    try:
        return eps[0].load()
    except Exception as e:
        raise UsageError(
            f"{option} {spec}: its entry point {eps[0].value} does not load "
            f"({type(e).__name__}: {e}); fix the plug-in"
        ) from e


def make(factory: Any, spec: str, option: str, options: dict[str, Any], **keywords: Any) -> Any:
    """`factory(**keywords, **options)`; its failures as one line naming the option."""
    if not callable(factory):
        raise UsageError(f"{option} {spec} is not callable; point it at a class or factory")
    try:
        return factory(**keywords, **options)
    except TypeError as e:
        flag = option.removesuffix("-plugin") + "-option"  # --rig-plugin's are --rig-option
        raise UsageError(f"{option} {spec}: its options do not fit ({e}); fix {flag}") from e
    except UsageError:
        raise
    except Exception as e:
        raise UsageError(
            f"{option} {spec} failed to start ({type(e).__name__}: {e}); fix the plug-in"
        ) from e


def parse_options(items: list[str], option: str) -> dict[str, Any]:
    """`KEY=VALUE` pairs of an `--...-option`: VALUE as JSON where it parses, else text."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip().isidentifier():
            raise UsageError(f"{option} {item!r}: give KEY=VALUE with KEY a parameter name")
        try:
            out[key.strip()] = json.loads(value)
        except ValueError:
            out[key.strip()] = value
    return out


def version_of(obj: object) -> str:
    """The version of the distribution a plug-in's class comes from."""
    top = type(obj).__module__.partition(".")[0]
    try:
        dist = importlib.metadata.packages_distributions().get(top, [top])[0]
        return importlib.metadata.version(dist)
    except (importlib.metadata.PackageNotFoundError, IndexError):
        return str(getattr(importlib.import_module(top), "__version__", "unknown"))


def describe(obj: Any) -> dict[str, Any]:
    """What files record about a strategy or forward model: name, class, version, params."""
    cls = type(obj)
    return {
        "name": str(obj.name),
        "class": f"{cls.__module__}:{cls.__qualname__}",
        "version": version_of(obj),
        "params": obj.params(),
    }


def check_params(obj: Any) -> None:
    """params() must be a dict of JSON values: it is recorded in every file."""
    params = obj.params()
    if not isinstance(params, dict):
        raise TypeError("params() must return a dict")
    try:
        json.dumps(params)
    except (TypeError, ValueError) as e:
        raise TypeError(f"params() must be a dict of JSON values ({e})") from e


class PluginError(UsageError):
    """A plug-in raised while the loop ran: one line naming it, exit 2."""


def call(obj: Any, method: str, *args: Any) -> Any:
    """A plug-in's method; its exception becomes one line naming the plug-in."""
    try:
        return getattr(obj, method)(*args)
    except Exception as e:
        raise PluginError(
            f"plug-in {getattr(obj, 'name', obj)!r} raised {type(e).__name__} in {method}(): "
            f"{e}; fix the plug-in"
        ) from e
