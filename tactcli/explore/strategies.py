"""Sensorimotor strategies (paper Sec. 3.6) behind one protocol, built-in or plug-in.

A strategy says how the forward model's prediction P_fwd (eq. 12) enters a decision:
the belief a decision starts from, and the belief tested against the threshold after
each tap. Everything else (the taps, eqs. 3-4's update, eq. 7's test, active
repositioning, eq. 10's move and eq. 12's prediction) is the loop's, the same for
every strategy, so a plug-in is compared with the paper's on the same taps.

All arrays are per contour: rows of beliefs over flat classes c = angle_class *
n_positions + position_class (angle-major), and one alpha and one `has_fwd` flag a
row (False on a contour's first decision, before there is a prediction). A strategy
is a class with a `name`, a `params()` dict it is recorded by, and the two methods of
`StrategyPlugin`, and optionally `bind(n_angles, n_positions)`, called with the
model's classes before the first decision; it is found by name (the built-ins, or an
entry point in the `tactcli.strategies` group) or as `module:Class`
(docs/extending.md).
"""

from __future__ import annotations

import inspect
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from tactcli import plugins
from tactcli.errors import UsageError
from tactcli.explore import control
from tactcli.explore.control import Strategy

F64 = NDArray[np.float64]
ENTRY_POINT_GROUP = "tactcli.strategies"


@runtime_checkable
class StrategyPlugin(Protocol):
    """What the contour-following loop asks a strategy, decision by decision."""

    #: Shown in tables and recorded in files.
    name: str
    #: The start belief may itself be decided on, before any tap (eq. 11 at alpha = 1).
    decides_on_prior: bool
    #: `belief` reads p_fwd after taps: the loop keeps P_fwd moving with the fingertip
    #: through active repositioning (the motion step), as it does the posterior.
    reads_forward_while_tapping: bool

    def params(self) -> dict[str, Any]:
        """The strategy's own parameters, recorded in every file it writes."""
        ...

    def prior(self, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64, flat: float) -> F64:
        """The belief each decision starts from (m, n_classes), rows summing to 1."""
        ...

    def belief(self, posterior: F64, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64) -> F64:
        """The belief tested against the threshold after a tap (m, n_classes)."""
        ...


class NoStrategy:
    """Sec. 3.6's baseline: every decision from the flat prior, on the posterior alone."""

    name = Strategy.none.value
    code = control.STRATEGY_CODES[name]  # the compiled replay loop's branch
    decides_on_prior = False
    reads_forward_while_tapping = False

    def params(self) -> dict[str, Any]:
        return {}

    def prior(self, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64, flat: float) -> F64:
        return np.full(p_fwd.shape, flat)

    def belief(self, posterior: F64, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64) -> F64:
        return posterior


class WeightedPrior(NoStrategy):
    """Sec. 3.6.1: eq. 11's prior, alpha P_fwd + (1 - alpha) P_flat, once there is a P_fwd."""

    name = Strategy.weighted_prior.value
    code = control.STRATEGY_CODES[name]
    decides_on_prior = True

    def prior(self, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64, flat: float) -> F64:
        return np.where(has_fwd[:, None], control.weighted_prior(p_fwd, alpha), flat)


class WeightedPosterior(NoStrategy):
    """Sec. 3.6.2: decide on eq. 13's mixture alpha P_fwd + (1 - alpha) P(c|z_t)."""

    name = Strategy.weighted_posterior.value
    code = control.STRATEGY_CODES[name]
    reads_forward_while_tapping = True

    def belief(self, posterior: F64, p_fwd: F64, has_fwd: NDArray[np.bool_], alpha: F64) -> F64:
        mixed = control.weighted_posterior(p_fwd, posterior, alpha)
        return np.where(has_fwd[:, None], mixed, posterior)


BUILTINS: dict[str, type] = {
    Strategy.none.value: NoStrategy,
    Strategy.weighted_prior.value: WeightedPrior,
    Strategy.weighted_posterior.value: WeightedPosterior,
}


def bind(strategy: object, n_angles: int, n_positions: int) -> None:
    """Tell a strategy the model's classes, if it asks (an optional `bind` method)."""
    if hasattr(strategy, "bind"):
        plugins.call(strategy, "bind", n_angles, n_positions)


def is_builtin(strategy: object) -> bool:
    """A built-in strategy, which the compiled replay loop runs by its code."""
    return type(strategy) in BUILTINS.values()


def resolve(strategy: Strategy | str | StrategyPlugin) -> StrategyPlugin:
    """The strategy object for an enum member, a built-in name or an already made plug-in."""
    if isinstance(strategy, str):
        key = strategy.value if isinstance(strategy, Strategy) else strategy
        if key in BUILTINS:
            made: StrategyPlugin = BUILTINS[key]()
            return made
        return load(key)
    return strategy


def load(spec: str, options: dict[str, Any] | None = None) -> StrategyPlugin:
    """A strategy by built-in name, entry-point name or `module:Class`, made with `options`.

    Each failure is one UsageError naming the strategy and the fix, before any work.
    """
    options = dict(options or {})
    if spec in BUILTINS:
        if options:
            raise UsageError(f"--strategy {spec} takes no --strategy-option; its weight is --alpha")
        return resolve(spec)
    cls = plugins.find(spec, ENTRY_POINT_GROUP, "--strategy", tuple(BUILTINS))
    obj = plugins.make(cls, spec, "--strategy", options)
    check(obj, spec)
    return obj  # type: ignore[no-any-return]


def from_cli(spec: str, options: dict[str, Any]) -> Strategy | StrategyPlugin:
    """`--strategy` and its options: a built-in's enum member (which the compiled loop
    runs), else the plug-in's object."""
    if spec in BUILTINS and not options:
        return Strategy(spec)
    return load(spec, options)


def available() -> list[str]:
    """Plug-in strategies installed through the `tactcli.strategies` entry points."""
    return plugins.available(ENTRY_POINT_GROUP)


def check(obj: Any, spec: str, n_classes: int = 6) -> None:
    """The protocol, and a trial call on two small beliefs: one line on what is wrong."""
    if inspect.isclass(obj):
        raise UsageError(f"--strategy {spec}: got a class where an object was expected")
    missing = [
        a
        for a in (
            "name",
            "decides_on_prior",
            "reads_forward_while_tapping",
            "params",
            "prior",
            "belief",
        )
        if not hasattr(obj, a)
    ]
    if missing:
        raise UsageError(
            f"--strategy {spec} is not a strategy: it lacks {', '.join(missing)} "
            "(docs/extending.md)"
        )
    name = obj.name
    if not isinstance(name, str) or not name or "/" in name or name in BUILTINS:
        raise UsageError(
            f"--strategy {spec}: its name {name!r} must be a non-empty string without '/' "
            "and not a built-in's; rename it in the plug-in"
        )
    flat = 1.0 / n_classes
    p_fwd = np.full((2, n_classes), flat)
    p_fwd[1, 0] += 0.5
    p_fwd[1] /= p_fwd[1].sum()
    has = np.array([False, True])
    alpha = np.array([0.5, 0.5])
    bind(obj, n_classes // 2, 2)
    try:
        plugins.check_params(obj)
        prior = call(obj, "prior", p_fwd, has, alpha, flat)
        belief = call(obj, "belief", p_fwd.copy(), p_fwd, has, alpha)
    except TypeError as e:
        raise UsageError(f"--strategy {spec}: {e}; fix the plug-in (docs/extending.md)") from e
    for what, b in (("prior", prior), ("belief", belief)):
        b = np.asarray(b)
        if b.shape != (2, n_classes) or not np.all(np.isfinite(b)) or np.any(b < 0):
            raise UsageError(
                f"--strategy {spec}: {what}() must return one finite, non-negative belief "
                f"a row, shape (rows, classes); got shape {b.shape}"
            )


def call(obj: Any, method: str, *args: Any) -> F64:
    """A strategy's method; a plug-in's exception becomes one line naming it."""
    if is_builtin(obj):
        return np.asarray(getattr(obj, method)(*args))
    return np.asarray(plugins.call(obj, method, *args), dtype=np.float64)


def describe(obj: StrategyPlugin) -> dict[str, Any]:
    """What files record about a strategy: its name, class, version and parameters."""
    return plugins.describe(obj)


def parse_options(items: list[str]) -> dict[str, Any]:
    """`--strategy-option KEY=VALUE` pairs."""
    return plugins.parse_options(items, "--strategy-option")
