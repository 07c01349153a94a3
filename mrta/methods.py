"""Solvers as plug-ins: one declaration per method, read by the CLI, the harness and the API.

A :class:`Method` says everything the rest of mrta needs to know about a solver: its name and
summary, whether the seed matters, its default budget, whether it reports progress, what it
can prove, the optional extra it needs, and its options (name, type, default, help, check).
``mrta solve``/``runs``/``compare``, :func:`mrta.solve` and ``mrta methods`` are generated from
these declarations; no other module of the core names a method.

The solver itself is loaded only when first used (``target = "module:function"``), so the core
and the GAs run without cvxpy, PyVRP or OR-Tools imported. Every solver is called as
``solve(instance, *, seed, time_limit, [on_progress,] **options) -> Solution``.

A new method joins with one call (a test does this with a toy method)::

    register(Method("toy", "mypkg.toy:solve", "a toy", deterministic=True,
                    options=(Option("rounds", int, 3, "rounds to play", positive),)))
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from mrta import departures
from mrta.clock import now
from mrta.errors import MrtaError, check_seed, check_time_limit
from mrta.instance import Instance
from mrta.solution import Solution, Status, tol
from mrta.validate import certify

SolveFn = Callable[..., Solution]


class OptionError(MrtaError):
    """An option a method does not have, or a value it does not take."""


# -- checks: each returns None when the value is fine, else what was expected --------------

Check = Callable[[Any], "str | None"]


def positive(v: Any) -> str | None:
    return None if v > 0 and math.isfinite(v) else "a positive number"


def non_negative(v: Any) -> str | None:
    return None if v >= 0 and math.isfinite(v) else "a number >= 0"


def unit_interval(v: Any) -> str | None:
    return None if 0 <= v <= 1 else "a number in [0, 1]"


def gap_range(v: Any) -> str | None:
    return None if 0 <= v < 1 else "a number in [0, 1)"


@dataclass(frozen=True)
class Option:
    """One option of a method.

    ``kind`` is ``int``, ``float``, ``bool`` or ``str``; ``choices`` limits a ``str``;
    ``check`` returns what was expected when a value is out of range; ``load`` turns the
    checked value (what a CSV or JSON keeps, e.g. a file name) into what the solver takes
    (e.g. a :class:`Solution`). ``default=None`` means "none" (e.g. no thread limit).
    """

    name: str
    kind: type
    default: Any
    help: str
    check: Check | None = None
    choices: tuple[str, ...] = ()
    load: Callable[[Any], Any] | None = None
    metavar: str | None = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def parse_text(self, text: str) -> Any:
        """A value from the command line (``--option KEY=VALUE`` or a flag)."""
        if self.kind is bool:
            low = text.strip().lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError("expected true or false")
        if self.kind is int:
            return int(text)
        if self.kind is float:
            return float(text)
        return text

    def coerce(self, value: Any) -> Any:
        """Check a value (from the API, a CSV's JSON or the command line); return it typed."""
        if value is None and self.default is None:
            return None
        if isinstance(value, str) and self.kind is not str:
            value = self.parse_text(value)
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ValueError("expected true or false")
        elif self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                if isinstance(value, float) and value.is_integer():
                    value = int(value)
                else:
                    raise ValueError("expected an integer")
        elif self.kind is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError("expected a number")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError("expected a finite number")
        elif not isinstance(value, str):
            raise ValueError("expected a string")
        if self.choices and value not in self.choices:
            raise ValueError(f"expected one of {', '.join(self.choices)}")
        if self.check is not None:
            wanted = self.check(value)
            if wanted:
                raise ValueError(f"expected {wanted}")
        return value

    def describe_default(self) -> str:
        if self.default is None:
            return "none"
        if self.kind is bool:
            return "on" if self.default else "off"
        return f"{self.default:g}" if isinstance(self.default, float) else str(self.default)


@dataclass(frozen=True)
class Method:
    """The declaration of one method; see the module docstring."""

    name: str
    target: str  # "module:function"
    summary: str
    deterministic: bool  # the seed does not change the answer: run once per instance
    options: tuple[Option, ...] = ()
    default_time_limit: float | None = None  # seconds when the caller gives none
    progress: bool = False  # accepts on_progress(mrta.progress.Progress)
    progress_unit: str = "step"
    claims: str = "feasible"  # what status it can claim, for people
    proves: bool = False  # can end optimal, or with a proven bound (the gap's denominator)
    requires: tuple[str, ...] = ()  # modules it imports, checked before it runs
    extra: str | None = None  # the optional extra that installs them
    budget: str = ""  # what bounds a run (beside default_time_limit), for people
    forbid: bool = False  # plans under collisions.mode = "forbid" (collision-free or nothing)
    _by_name: dict[str, Option] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        for opt in self.options:
            if opt.name in self._by_name:
                raise ValueError(f"method {self.name}: option {opt.name!r} declared twice")
            if opt.name in ("seed", "time_limit", "on_progress", "instance"):
                raise ValueError(f"method {self.name}: {opt.name!r} is not an option name")
            self._by_name[opt.name] = opt

    def option(self, name: str) -> Option:
        try:
            return self._by_name[name]
        except KeyError:
            names = ", ".join(self._by_name) or "none"
            raise OptionError(f"method {self.name} has no option {name!r} (its options: "
                              f"{names})") from None

    def defaults(self) -> dict[str, Any]:
        return {o.name: o.default for o in self.options}

    def check_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """The given options, checked and typed (not loaded); raises :class:`OptionError`."""
        out = {}
        for name, value in options.items():
            opt = self.option(name)
            try:
                out[name] = opt.coerce(value)
            except ValueError as exc:
                raise OptionError(f"method {self.name}, option {name}: {exc}, got "
                                  f"{value!r}") from None
        return out

    def available(self) -> None:
        """Raise one clear line when the modules the method needs are not installed."""
        missing = [m for m in self.requires if importlib.util.find_spec(m) is None]
        if missing:
            how = f": pip install -e '.[{self.extra}]'" if self.extra else ""
            raise MrtaError(f"method {self.name} needs {', '.join(missing)}, which is not "
                            f"installed (the optional extra '{self.extra}'{how})")

    def load(self) -> SolveFn:
        self.available()
        module, func = self.target.split(":")
        fn: SolveFn = getattr(importlib.import_module(module), func)
        return fn

    def run(self, instance: Instance, *, seed: int = 1, time_limit: float | None = None,
            on_progress: Callable[..., None] | None = None, **options: Any) -> Solution:
        """Check the seed, the time limit and the options, fill the budget, and call the
        solver (every method's arguments are checked here, once)."""
        seed = check_seed(seed)
        time_limit = check_time_limit(time_limit)
        checked = self.check_options(options)
        if instance.forbid and not self.forbid:
            able = [m.name for m in METHODS.values() if m.forbid]
            raise MrtaError(f"method {self.name} does not plan under collisions.mode = 'forbid' "
                            "(a plan without any collision) yet; "
                            + (f"methods that do: {', '.join(able)}" if able else
                               "no method does yet: mrta check validates a plan against such "
                               "an instance"))
        fn = self.load()
        for name, value in checked.items():
            load = self.option(name).load
            if load is not None and value is not None:
                checked[name] = load(value)
        if time_limit is None:
            time_limit = self.default_time_limit
        if self.progress and on_progress is not None:
            checked["on_progress"] = on_progress
        t0 = now()
        solved = instance
        if instance.forbid:
            reason = departures.no_plan(instance)
            if reason is not None:  # proven by counting, for every method alike
                return Solution(instance.name, self.name, Status.INFEASIBLE, runtime_s=now() - t0,
                                stats={"message": f"no collision-free plan exists: {reason}",
                                       "proof": "depot exits (mrta.departures)"})
            cap = departures.fleet_cap(instance)
            if cap < instance.robots:  # no plan uses more: the solvers search this fleet
                solved = instance.variant(robots=cap)
        sol = fn(solved, seed=seed, time_limit=time_limit, **checked)
        if solved is not instance:
            sol.stats.setdefault("fleet_cap", f"{solved.robots} (the depot's exits, no waits)")
        if sol.runtime_s is None:
            sol.runtime_s = now() - t0
        return self.certified(instance, sol)

    def certified(self, instance: Instance, sol: Solution) -> Solution:
        """The solver's answer with its figures recomputed by the validator and its claims
        checked, whatever the solver did itself: a plan that breaks a rule, a bound above the
        plan's cost, or ``optimal`` without a proof that meets the bound is a bug in the
        solver, raised here so that it never reaches a file or a table. (An ``optimal`` bound
        may sit below the cost by the solver's own gap option: SPEC's "within the solver's gap
        tolerance".)"""
        if not sol.method:
            sol.method = self.name
        if not sol.status.has_solution:
            return sol
        certify(instance, sol)
        cost = float(sol.objective or 0)
        if sol.bound is not None and sol.bound > cost + tol(cost):
            raise RuntimeError(f"{self.name} claims the bound {sol.bound:g} above its plan's "
                               f"cost {cost:g}")
        if sol.status == Status.OPTIMAL and (sol.proof is None or sol.bound is None):
            raise RuntimeError(f"{self.name} claims optimal without naming its proof and bound "
                               f"(bound {sol.bound}, proof {sol.proof})")
        return sol


METHODS: dict[str, Method] = {}
DEFAULT_METHOD = "hga"
DEFAULT_COMPARE = ("milp", "ga", "hga")  # mrta compare's --methods


def register(method: Method) -> Method:
    """Add a method (or replace one of the same name); returns it."""
    for other in METHODS.values():
        for opt in method.options:
            twin = other._by_name.get(opt.name)
            if other.name != method.name and twin is not None and twin.kind is not opt.kind:
                raise ValueError(f"option {opt.name!r} of {method.name} is a "
                                 f"{opt.kind.__name__}, but of {other.name} a "
                                 f"{twin.kind.__name__}: one name, one type")
    METHODS[method.name] = method
    return method


def unregister(name: str) -> None:
    METHODS.pop(name, None)


def get(name: str) -> Method:
    if name not in METHODS:
        raise MrtaError(f"unknown method {name!r}: choose one of {', '.join(sorted(METHODS))}")
    return METHODS[name]


def run(name: str, instance: Instance, *, seed: int = 1, time_limit: float | None = None,
        **options: Any) -> Solution:
    """Solve ``instance`` with the named method (options checked against its declaration)."""
    return get(name).run(instance, seed=seed, time_limit=time_limit, **options)


def provers() -> str:
    """The methods that prove bounds, for hints: 'milp or exact'."""
    return " or ".join(m.name for m in METHODS.values() if m.proves) or "a method that proves"


def all_options() -> dict[str, list[tuple[Method, Option]]]:
    """Every option name across the methods, with the methods that declare it."""
    out: dict[str, list[tuple[Method, Option]]] = {}
    for m in METHODS.values():
        for o in m.options:
            out.setdefault(o.name, []).append((m, o))
    return out


def _read_warm_start(path: Any) -> Solution:
    from mrta.solution import read_solution

    return read_solution(path)


# -- the built-in methods -------------------------------------------------------------------


def _ga_options(population: int, generations: int, mutation: str, mutation_rate: float,
                elite: int, generations_help: str = "generations at most (the time limit may "
                "end the search first)") -> tuple[Option, ...]:
    """The options both genetic algorithms share (mrta.heuristics.search.GAParams), with the
    method's own defaults."""
    return (
        Option("population", int, population, "population size", positive, metavar="P"),
        Option("generations", int, generations, generations_help, positive, metavar="G"),
        Option("selection", str, "tournament", "parent selection", choices=("tournament",
                                                                             "roulette")),
        Option("crossover", str, "ox", "crossover: order (ox) or partially mapped (pmx)",
               choices=("ox", "pmx")),
        Option("mutation", str, mutation, "mutation", choices=("swap", "inversion",
                                                               "insertion")),
        Option("crossover_rate", float, 0.9, "probability of crossover per child",
               unit_interval, metavar="R"),
        Option("mutation_rate", float, mutation_rate, "probability of mutation per child",
               unit_interval, metavar="R"),
        Option("elite", int, elite, "best individuals copied unchanged (below the population)",
               non_negative, metavar="E"),
    )


_THREADS = Option("threads", int, None, "HiGHS threads (default: HiGHS' own choice)", positive,
                  metavar="N")
_LOG = Option("log", bool, False, "print HiGHS' log")

register(Method(
    "hga", "mrta.heuristics.hga:solve",
    "hybrid GA: optimal split, local search, then iterated local search, collision-aware paths "
    "(default)",
    deterministic=False, default_time_limit=60.0, progress=True, progress_unit="gen",
    forbid=True,
    claims="feasible", budget="or sooner, after its patience",
    options=(*_ga_options(20, 60, "inversion", 0.3, 2, "generations at most: a cap only when "
                          "given; the default applies with no time limit at all (API)"),
             Option("patience", int, None, "generations without improvement that end the GA "
                    "with a time limit (default max(25, tasks))", positive, metavar="N"),
             Option("ils_patience", int, None, "iterations without improvement that end the "
                    "iterated local search after the GA (default max(5000, 500 x tasks))",
                    positive, metavar="N"),
             Option("reserve", float, 0.0, "share of each robot's battery the routing keeps "
                    "free for waits where it can: fewer collisions, dearer routes",
                    unit_interval, metavar="R"),
             Option("stagger", int, None, "robots per step of departure slack the routing "
                    "leaves (the k-th longest route ends ceil(k / W) steps before the battery; "
                    "0: off): fewer collisions where waits are allowed, dearer routes "
                    "(default 0; under collisions.mode = 'forbid' 3, and 2 for the GA, whose best "
                    "routing is the first plan)",
                    non_negative, metavar="W"),
             Option("candidates", int, 5, "best routings given collision-aware paths at the "
                    "end", positive, metavar="C"))))
register(Method(
    "ga", "mrta.heuristics.ga:solve",
    "the paper's GA with collision detection (greedy cut, shortest legs, penalty)",
    deterministic=False, progress=True, progress_unit="gen", forbid=True,
    claims="feasible",
    budget="its generations (the paper's 100)",
    options=_ga_options(50, 100, "swap", 0.2, 1)))
register(Method(
    "milp", "mrta.milp:solve",
    "the paper's integer programme (1)-(15), time-expanded, solved by HiGHS",
    deterministic=True, default_time_limit=60.0, progress=True, requires=("cvxpy", "highspy"),
    forbid=True,
    claims="optimal (proof: solver or routing bound), else feasible with a bound", proves=True,
    options=(
        Option("gap", float, 1e-6, "relative gap at which HiGHS stops and calls the result "
               "optimal", gap_range, metavar="G"),
        _THREADS,
        Option("warm_start", str, None, "a solution file (e.g. from hga) given to HiGHS as a "
               "MIP start (uses the highspy back end)", load=_read_warm_start,
               metavar="SOLUTION.json"),
        Option("backend", str, None, "how HiGHS is called (default cvxpy; highspy with a warm "
               "start)", choices=("cvxpy", "highspy")),
        Option("max_memory", float, None, "GB the model may take; larger models are refused "
               "before they are built (default: a share of this machine's memory)", positive,
               metavar="GB"),
        _LOG,
        Option("prune", bool, True, "drop cell-times that cannot be on any route"),
        Option("symmetry", bool, True, "break the robots' symmetry"),
        Option("robot_lower_bound", bool, True, "at least the robots the battery needs"),
        Option("robot_upper_bound", bool, True, "no more robot copies than an incumbent "
               "allows"),
        Option("cutoff", bool, True, "cost at most an incumbent's"),
        Option("routing_bound", bool, True, "cost at least the routing relaxation's optimum "
               "(up to 16 tasks); its tours are an incumbent"),
    )))
register(Method(
    "exact", "mrta.exact:solve",
    "decomposition: routing relaxation (subset master up to 16 tasks, branch-and-price "
    "beyond), collisions settled by conflict-based search or a restricted MILP, no-good cuts",
    deterministic=True, default_time_limit=60.0, progress=True, requires=("cvxpy", "highspy"),
    forbid=True,
    claims="optimal (proof: decomposition), else feasible with a bound", proves=True,
    options=(_THREADS, _LOG,
             Option("bound_only", bool, False, "only the proven lower bound (the gap "
                    "denominator for sweeps), no plan search beyond what the bound needs"))))
register(Method(
    "pyvrp", "mrta.peers.pyvrp_peer:solve",
    "peer: PyVRP (iterated local search, 0.14) on the routing relaxation, then mrta's "
    "collision-aware planner",
    deterministic=False, default_time_limit=10.0, progress=True, requires=("pyvrp",),
    extra="peers", forbid=True,
    claims="feasible"))
register(Method(
    "ortools", "mrta.peers.ortools_peer:solve",
    "peer: OR-Tools routing (guided local search) on the routing relaxation, then mrta's "
    "collision-aware planner",
    deterministic=True, default_time_limit=10.0, progress=True, requires=("ortools",),
    extra="peers", forbid=True,
    claims="feasible"))


def describe(methods: Iterable[Method] | None = None) -> str:
    """``mrta methods``: every method with its options and defaults."""
    lines = []
    for m in methods if methods is not None else METHODS.values():
        budget = (" ".join(filter(None, (f"{m.default_time_limit:g} s", m.budget)))
                  if m.default_time_limit is not None else m.budget or "none")
        head = f"{m.name}{' (default)' if m.name == DEFAULT_METHOD else ''}"
        lines.append(f"{head}: {m.summary}")
        lines.append(f"    claims: {m.claims}; seeded: {'no' if m.deterministic else 'yes'}; "
                     f"default budget: {budget}"
                     + (f"; needs the extra '{m.extra}'" if m.extra else ""))
        for o in m.options:
            kind = "|".join(o.choices) if o.choices else o.kind.__name__
            lines.append(f"    {o.name:18s} {kind:26s} default {o.describe_default():10s} "
                         f"{o.help}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def discover() -> None:
    """Register the methods other packages declare under the entry-point group
    ``mrta.methods`` (each entry a :class:`Method`); a broken one is skipped with a warning."""
    import warnings
    from importlib.metadata import entry_points

    for ep in entry_points(group="mrta.methods"):
        try:
            method = ep.load()
            if not isinstance(method, Method):
                raise TypeError(f"{ep.value} is a {type(method).__name__}, not a Method")
            register(method)
        except Exception as exc:  # a plug-in's fault must not stop mrta
            warnings.warn(f"mrta: plug-in method {ep.name!r} skipped: {exc}", stacklevel=2)


discover()
