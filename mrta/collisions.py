"""The collision rules of SPEC §2 (the paper's (10)-(11) and (16)-(17)), each said once, here,
and asked by every part that needs it: the validator's counts, the space-time planner's and
stagger's reservations, the MILP's collision rows, conflict-based search's branching, the
timeline's events and the command line's choices.

A rule (:class:`Rule`; by name in :data:`RULES`, looked up with :func:`rule`) says

- what it is: ``name`` and a one-line ``description`` (for ``--help``, ``mrta info``, docs);
- its *events* on a time grid of positions (:func:`positions`: ``pos[k, t]`` is robot k's cell
  at time t, the depot once it has returned) and how they are counted; the depot never counts;
- what a reservation table holds for it (``holds``: ``"cells"`` at steps, or directed
  ``"edges"`` at steps) and whether a move from a to b between t and t+1 meets it there;
- its rows in the time-expanded MILP (the index arithmetic; ``milp/model.py`` posts them);
- what a conflict of it forbids each of its two robots when conflict-based search branches.

A new rule is one subclass and one entry in :data:`RULES`; every part above then knows it.

Everything is vectorised over robots and time. A rule's events are groups of its *entries*:
(t, cell) for each robot off the depot, (t, a, b) for each move between two non-depot cells.
Counting from paths builds the entries straight from them, in memory proportional to the
paths' total length, so a hostile solution (one long route among many short ones) never makes
a dense robots x horizon array. Cells must be non-negative; keys that would overflow int64 fall
back to a sort over the columns.
"""

from __future__ import annotations

import itertools
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar, TypeAlias

import numpy as np

from mrta.errors import MrtaError

_INT64_SAFE = 1 << 62

# SPEC §2 ``collisions.mode``: "penalty" (the paper: collisions are paid for) or "forbid"
# (a plan with one is infeasible). Named here so that the rule module owns the word; the
# Instance field and its behaviour come with their own issue.
MODES = ("penalty", "forbid")
PAPER_CONFLICTS = ("vertex",)  # the paper's rule, the default of every instance and command

_EMPTY = np.zeros(0, dtype=np.int64)


class UnknownRule(MrtaError, ValueError):
    """A collision rule name that is not in :data:`RULES`."""


def positions(paths: Sequence[Sequence[int]], depot: int, horizon: int | None = None) -> np.ndarray:
    """Stack paths into a (robots, horizon) array, each padded with the depot after its end."""
    length = max((len(p) for p in paths), default=1)
    horizon = max(length, horizon or 0)
    out = np.full((len(paths), horizon), depot, dtype=np.int64)
    for k, p in enumerate(paths):
        out[k, : len(p)] = p
    return out


# -- what rules hand back -----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Events:
    """A rule's collision events: the step ``t`` each begins at (a vertex event is at t, a swap
    between t and t+1), its ``cells`` (one column per cell it names: the cell, or the crossed
    edge's two cells lo < hi) and the robot ``pairs`` it counts."""

    t: np.ndarray
    cells: np.ndarray  # (events, arity) int64
    pairs: np.ndarray

    @property
    def count(self) -> int:
        """The collisions: robot pairs summed over the events."""
        return int(self.pairs.sum())

    def __len__(self) -> int:
        return len(self.t)

    def __iter__(self) -> Iterator[tuple[int, tuple[int, ...], int]]:
        """(t, cells, pairs) of each event, as Python ints."""
        for t, cells, n in zip(self.t.tolist(), self.cells.tolist(), self.pairs.tolist(),
                               strict=True):
            yield t, tuple(cells), n


@dataclass(frozen=True, slots=True)
class Constraint:
    """What conflict-based search asks of one robot on one branch of a conflict, in the terms
    of ``exact/cbs.py``'s ``Constraints``: the (t, cell) it may not be in (``forbid``), the
    moves (t, a, b) it may not make from t to t+1 (``no_move``), the (t, cell) it must be in
    (``pin``)."""

    robot: int
    forbid: tuple[tuple[int, int], ...] = ()
    no_move: tuple[tuple[int, int, int], ...] = ()
    pin: tuple[tuple[int, int], ...] = ()


@dataclass(frozen=True, slots=True)
class Conflict:
    """One collision of one rule between two robots, as conflict-based search branches on it
    (hashable: a node keeps the conflicts it has accepted).

    ``t`` is the step it begins at; ``robots`` are (a, b) with a < b; ``cells`` is (cell,) for
    a vertex conflict, (u, v) for a swap in which a moves u -> v and b moves v -> u.
    """

    rule: str
    t: int
    robots: tuple[int, int]
    cells: tuple[int, ...]

    def constraints(self) -> tuple[Constraint, Constraint]:
        """What avoiding it means for each of its robots (CBS's "a avoids it" branches)."""
        return RULES[self.rule].avoid(self)

    def pins(self) -> tuple[Constraint, Constraint]:
        """What taking part in it means for each of its robots (CBS's "a does it" branches)."""
        return RULES[self.rule].take(self)

    def where(self) -> str:
        """Where and when, in words, with the paper's serial cell numbers."""
        return RULES[self.rule].where(self)


# -- reservation tables: what the planner keeps of the other robots --------------------------


@dataclass(frozen=True)
class CellTable:
    """Cells at steps: one sorted int64 key ``t * size + cell`` per robot off the depot at t.

    Kept sparse: a million-cell map with a horizon of thousands of steps has billions of
    (t, cell) pairs, of which the robots hold a few thousand; :meth:`occupancy` spreads them
    over a search's corridor.
    """

    keys: np.ndarray
    size: int

    @classmethod
    def of(cls, paths: Sequence[Sequence[int]], depot: int, size: int) -> CellTable:
        keys = []
        for p in paths:
            arr = np.asarray(p, dtype=np.int64)
            keep = arr != depot
            keys.append(np.flatnonzero(keep) * size + arr[keep])
        return cls(np.sort(np.concatenate([_EMPTY, *keys])), size)

    def count(self, times: np.ndarray, cells: np.ndarray) -> int:
        """Robots held at the (time, cell) pairs, summed."""
        keys = times * self.size + cells
        return int((np.searchsorted(self.keys, keys, side="right")
                    - np.searchsorted(self.keys, keys)).sum())

    def occupancy(self, cells: np.ndarray, horizon: int) -> np.ndarray:
        """``(horizon, len(cells))``: robots in each of ``cells`` (sorted) at each time."""
        occ = np.zeros((horizon, len(cells)), dtype=np.int32)
        t, cell = np.divmod(self.keys, self.size)
        at = np.minimum(np.searchsorted(cells, cell), max(len(cells) - 1, 0))
        hit = (cells[at] == cell) if len(cells) else np.zeros(len(cell), dtype=bool)
        np.add.at(occ, (t[hit], at[hit]), 1)
        return occ


@dataclass(frozen=True)
class EdgeTable:
    """Directed edges at steps: ``moves[t]`` lists (a, b) for each robot going a -> b between
    t and t+1, neither cell the depot (a few per step, looked up by step)."""

    moves: list[list[tuple[int, int]]]

    @classmethod
    def of(cls, paths: Sequence[Sequence[int]], depot: int, horizon: int) -> EdgeTable:
        moves: list[list[tuple[int, int]]] = [[] for _ in range(horizon)]
        for p in paths:
            t, ab = SWAP.entries(np.asarray(p, dtype=np.int64), depot)
            for step, a, b in zip(t.tolist(), ab[:, 0].tolist(), ab[:, 1].tolist(),
                                  strict=True):
                moves[step].append((a, b))
        return cls(moves)

    def at(self, t: int) -> list[tuple[int, int]]:
        return self.moves[t] if 0 <= t < len(self.moves) else []


Table: TypeAlias = CellTable | EdgeTable


def reserve(holds: str, paths: Sequence[Sequence[int]], depot: int, size: int,
            horizon: int) -> Table:
    """The reservation table of kind ``holds`` ("cells" or "edges") of ``paths`` over
    ``horizon`` steps, on a grid of ``size`` cells."""
    if holds == "cells":
        return CellTable.of(paths, depot, size)
    if holds == "edges":
        return EdgeTable.of(paths, depot, horizon)
    raise ValueError(f"unknown reservation kind {holds!r}: expected 'cells' or 'edges'")


class Corridor:
    """A rule's reservations as one space-time search sees them: over its corridor's cells
    (local numbers), step by step, for the planner's vectorised steps. A step that ends in
    cell c at t pays for :meth:`at`; one that gets there by a move pays for :meth:`moves` too."""

    def at(self, t: int) -> np.ndarray | None:
        """Robots met by being in each corridor cell at step t, or None: none met."""
        return None

    def stay(self, t0: int, t1: int, cell: int) -> int:
        """Robots met by staying in ``cell`` at steps t0..t1-1 (a service)."""
        return 0

    def moves(self, t: int) -> list[tuple[int, int]]:
        """(cell, direction) for each robot met by arriving at ``cell`` from
        ``nb[cell, direction]`` between t and t+1 (repeated once per robot met)."""
        return []


class _CellCorridor(Corridor):
    def __init__(self, occ: np.ndarray):
        self.occ = occ

    def at(self, t: int) -> np.ndarray | None:
        return self.occ[t] if t < len(self.occ) else None

    def stay(self, t0: int, t1: int, cell: int) -> int:
        return int(self.occ[t0:t1, cell].sum())


class _EdgeCorridor(Corridor):
    def __init__(self, moves: list[list[tuple[int, int]]], nb: np.ndarray):
        self.local_moves, self.nb = moves, nb

    def moves(self, t: int) -> list[tuple[int, int]]:
        if t >= len(self.local_moves):
            return []
        out = []
        for a, b in self.local_moves[t]:  # another robot goes a -> b; our b -> a crosses it
            slot = np.flatnonzero(self.nb[a] == b)
            if slot.size:
                out.append((a, int(slot[0])))
        return out


# -- the MILP's view: one robot's copy of the time-expanded grid -----------------------------


@dataclass(frozen=True)
class MilpSpace:
    """What a rule's MILP rows need of the time-expanded model (``milp/model.py``): one
    robot's occupancy entries (node, local column: arcs first, then services) and its arcs."""

    n_cells: int
    n_nodes: int
    occ_rows: np.ndarray  # node of each occupancy entry
    occ_cols: np.ndarray  # its column in one robot's [arcs, services]
    arc_tail: np.ndarray
    arc_head: np.ndarray
    arc_time: np.ndarray
    moves: np.ndarray  # the arcs that are moves (neither waits, departures nor returns)


@dataclass(frozen=True)
class PairRows:
    """One family of rows ``x_k[cols_k] + x_p[cols_p] - z[z] <= 1`` for robots k < p: row
    ``rows_k[i]`` holds robot k's column ``cols_k[i]`` (one robot's local column), and so on;
    ``z`` indexes the pair's indicator variables of the rule."""

    rows_k: np.ndarray
    cols_k: np.ndarray
    rows_p: np.ndarray
    cols_p: np.ndarray
    rows_z: np.ndarray
    z: np.ndarray
    n_rows: int


@dataclass(frozen=True)
class MilpRows:
    """A rule's collision indicators and rows per robot pair: ``variables`` says what each
    indicator stands for (vertex: a node; swap: its two opposite move arcs), ``blocks`` are
    the row families, posted in order for every pair."""

    variables: np.ndarray
    blocks: tuple[PairRows, ...]

    @property
    def per_pair(self) -> int:
        return len(self.variables)


# -- the rules ---------------------------------------------------------------------------------


class Rule(ABC):
    """One collision rule of SPEC §2; see the module's docstring for what a rule says."""

    name: ClassVar[str]
    description: ClassVar[str]
    holds: ClassVar[str]  # what a reservation table keeps for it: "cells" or "edges" at steps
    span: ClassVar[int]  # steps an event lasts beyond its start: a timeline shows it at t + span
    arity: ClassVar[int]  # cells an event names

    def __repr__(self) -> str:
        return f"<collision rule {self.name}>"

    # -- events --------------------------------------------------------------------------

    def entries(self, path: np.ndarray, depot: int) -> tuple[np.ndarray, np.ndarray]:
        """(t, cells): what one path (int64 cells from t = 0) puts in a reservation table of
        this rule, one row of ``cells`` (``arity`` columns) per entry."""
        t, *cols = self._columns(path, depot)
        return t, np.stack(cols, axis=1)

    @abstractmethod
    def _columns(self, path: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        """(t, then one array per cell an entry names) of one path: :meth:`entries` as
        columns, which the counts group without stacking them."""

    @abstractmethod
    def clashes(self, cells: np.ndarray) -> np.ndarray:
        """The entries (at the same steps) of another robot that entries ``cells`` collide
        with: the same cell (vertex), the reverse move (swap)."""

    @abstractmethod
    def _grid_columns(self, pos: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        """:meth:`_columns` of every robot of a (robots, horizon) position array at once."""

    @abstractmethod
    def _group(self, t: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
        """The events of the entries (as columns) of all robots together: (t, one array per
        cell the events name, pairs), not stacked (counting needs only the pairs)."""

    def events(self, pos: np.ndarray, depot: int) -> Events:
        """This rule's events on a (robots, horizon) array of positions."""
        if pos.shape[0] < 2 or pos.shape[1] < 1 + self.span:
            return _no_events(self.arity)
        t, *cols, pairs = self._group(*self._grid_columns(pos, depot))
        return Events(t, np.stack(cols, axis=1), pairs)

    def count(self, pos: np.ndarray, depot: int) -> int:
        """This rule's collisions on a (robots, horizon) array of positions."""
        if pos.shape[0] < 2 or pos.shape[1] < 1 + self.span:
            return 0
        return int(self._group(*self._grid_columns(pos, depot))[-1].sum())

    def count_paths(self, paths: Sequence[np.ndarray], depot: int) -> int:
        """This rule's collisions among ``paths`` (int64 arrays, cells >= 0), in memory linear
        in their total length."""
        if len(paths) < 2:
            return 0
        parts = [self._columns(p, depot) for p in paths]
        return int(self._group(*(np.concatenate([_EMPTY, *(part[i] for part in parts)])
                                 for i in range(1 + self.arity)))[-1].sum())

    @abstractmethod
    def robots(self, pos: np.ndarray, t: int, cells: tuple[int, ...]) -> tuple[int, ...]:
        """The robots taking part in this rule's event at ``t`` in ``cells``."""

    @abstractmethod
    def conflicts(self, pos: np.ndarray, depot: int) -> list[Conflict]:
        """Every pair of robots in a collision of this rule, one :class:`Conflict` each."""

    @abstractmethod
    def where(self, c: Conflict) -> str:
        """Where and when conflict ``c`` happens, in words (serial cell numbers)."""

    # -- conflict-based search -------------------------------------------------------------

    @abstractmethod
    def avoid(self, c: Conflict) -> tuple[Constraint, Constraint]:
        """What avoiding conflict ``c`` means for each of its two robots."""

    @abstractmethod
    def take(self, c: Conflict) -> tuple[Constraint, Constraint]:
        """What taking part in conflict ``c`` means for each of its two robots."""

    # -- planning against reservations -----------------------------------------------------

    def table(self, paths: Sequence[Sequence[int]], depot: int, size: int,
              horizon: int) -> Table:
        """The reservation table this rule needs of ``paths`` (shared by rules that hold the
        same kind)."""
        return reserve(self.holds, paths, depot, size, horizon)

    @abstractmethod
    def key(self, t: np.ndarray, cells: np.ndarray, size: int) -> np.ndarray:
        """One int64 key per entry (``t`` broadcast against the rows of ``cells``): equal keys
        are equal entries."""

    @abstractmethod
    def keys_fit(self, steps: int, size: int) -> bool:
        """Whether :meth:`key` fits int64 for every entry of a path of ``steps`` steps on a
        grid of ``size`` cells."""

    @abstractmethod
    def meets(self, table: Table, t: int, a: int, b: int, depot: int) -> int:
        """The robots of ``table`` that one robot meets under this rule by going from a (at
        t) to b (at t + 1); a == b is a wait."""

    @abstractmethod
    def path_hits(self, table: Table, path: np.ndarray, depot: int) -> int:
        """The robots of ``table`` met by a whole path (int64 cells from t = 0): its start
        cell's at t = 0 plus :meth:`meets` of each of its steps, vectorised."""

    @abstractmethod
    def self_hits(self, path: np.ndarray, depot: int) -> int:
        """How often a path meets itself in a table that holds it (it is subtracted when one
        table holds every robot)."""

    @abstractmethod
    def corridor(self, table: Table, cells: np.ndarray, local: np.ndarray, nb: np.ndarray,
                 horizon: int) -> Corridor:
        """The table over a search's corridor: ``cells`` (sorted), ``local`` (grid cell ->
        corridor cell, -1 outside) and ``nb`` (corridor neighbours) over ``horizon`` steps."""

    # -- the MILP --------------------------------------------------------------------------

    @abstractmethod
    def milp_rows(self, space: MilpSpace) -> MilpRows:
        """This rule's collision indicators and rows per robot pair in the time-expanded
        MILP (the objective pays the penalty per indicator)."""

    @abstractmethod
    def milp_size(self, nodes: int, occupancy: int, edges: int) -> tuple[int, int, int]:
        """(indicators, rows, nonzeros) of :meth:`milp_rows` per robot pair, counted without
        building: from one robot's ``nodes``, its occupancy entries, and the (edge, step)
        pairs that moves can cross both ways."""


class Vertex(Rule):
    """Two robots in the same non-depot cell at the same time step; a cell holding n robots is
    n(n-1)/2 collisions (the paper's C_jkpt over pairs k < p)."""

    name = "vertex"
    description = "two robots in one cell at one step (n robots there: n(n-1)/2 collisions)"
    holds = "cells"
    span = 0
    arity = 1

    def _columns(self, path: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        off = np.flatnonzero(path != depot)
        return off, path[off]

    def clashes(self, cells: np.ndarray) -> np.ndarray:
        return cells

    def _grid_columns(self, pos: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        mask = pos != depot
        _, t = np.nonzero(mask)
        return t.astype(np.int64), pos[mask]

    def _group(self, t: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
        return _vertex_from_events(t, cols[0])

    def count(self, pos: np.ndarray, depot: int) -> int:
        """Sum over non-depot cells and times of n(n-1)/2, by a histogram on small grids."""
        if pos.shape[0] < 2:
            return 0
        size = int(pos.max()) + 1
        if size * pos.shape[1] > 1 << 20:  # a large grid: sorting beats a huge histogram
            return super().count(pos, depot)
        keys = (pos + np.arange(pos.shape[1]) * size)[pos != depot]
        counts = np.bincount(keys)
        return int((counts * (counts - 1)).sum() // 2)

    def robots(self, pos: np.ndarray, t: int, cells: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(int(k) for k in np.flatnonzero(pos[:, t] == cells[0]))

    def conflicts(self, pos: np.ndarray, depot: int) -> list[Conflict]:
        out = []
        for t, cells, _ in self.events(pos, depot):
            for a, b in itertools.combinations(self.robots(pos, t, cells), 2):
                out.append(Conflict(self.name, t, (a, b), cells))
        return out

    def where(self, c: Conflict) -> str:
        return f"both in cell {c.cells[0] + 1} at t={c.t}"

    def avoid(self, c: Conflict) -> tuple[Constraint, Constraint]:
        a, b = c.robots
        at = (c.t, c.cells[0])
        return Constraint(a, forbid=(at,)), Constraint(b, forbid=(at,))

    def take(self, c: Conflict) -> tuple[Constraint, Constraint]:
        a, b = c.robots
        at = (c.t, c.cells[0])
        return Constraint(a, pin=(at,)), Constraint(b, pin=(at,))

    def key(self, t: np.ndarray, cells: np.ndarray, size: int) -> np.ndarray:
        keys: np.ndarray = t * size + cells[:, 0]
        return keys

    def keys_fit(self, steps: int, size: int) -> bool:
        return steps * size < _INT64_SAFE

    def meets(self, table: Table, t: int, a: int, b: int, depot: int) -> int:
        if b == depot or not isinstance(table, CellTable):
            return 0
        return table.count(np.array([t + 1]), np.array([b]))

    def path_hits(self, table: Table, path: np.ndarray, depot: int) -> int:
        if not isinstance(table, CellTable):
            return 0
        times = np.arange(len(path))
        keep = path != depot
        return table.count(times[keep], path[keep])

    def self_hits(self, path: np.ndarray, depot: int) -> int:
        return int(np.count_nonzero(path != depot))

    def corridor(self, table: Table, cells: np.ndarray, local: np.ndarray, nb: np.ndarray,
                 horizon: int) -> Corridor:
        if not isinstance(table, CellTable):
            raise TypeError("the vertex rule reads a table of cells")
        return _CellCorridor(table.occupancy(cells, horizon))

    def milp_rows(self, space: MilpSpace) -> MilpRows:
        # (10)-(11) on occupancy: C >= occ_k + occ_p - 1, one C per pair and node
        nodes = np.arange(space.n_nodes)
        block = PairRows(space.occ_rows, space.occ_cols, space.occ_rows, space.occ_cols,
                         nodes, nodes, space.n_nodes)
        return MilpRows(nodes, (block,))

    def milp_size(self, nodes: int, occupancy: int, edges: int) -> tuple[int, int, int]:
        return nodes, nodes, 2 * occupancy + nodes


class Swap(Rule):
    """Two robots exchange cells between steps t and t+1 (they cross one edge in opposite
    directions): one collision per pair."""

    name = "swap"
    description = "two robots exchange cells between two steps (one collision per pair)"
    holds = "edges"
    span = 1
    arity = 2

    def _columns(self, path: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        a, b = path[:-1], path[1:]
        t = np.flatnonzero((a != b) & (a != depot) & (b != depot))
        return t, a[t], b[t]

    def clashes(self, cells: np.ndarray) -> np.ndarray:
        return cells[:, ::-1]

    def _grid_columns(self, pos: np.ndarray, depot: int) -> tuple[np.ndarray, ...]:
        a, b = pos[:, :-1], pos[:, 1:]
        moving = (a != b) & (a != depot) & (b != depot)
        _, t = np.nonzero(moving)
        return t.astype(np.int64), a[moving], b[moving]

    def _group(self, t: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
        return _swap_from_events(t, cols[0], cols[1])

    def robots(self, pos: np.ndarray, t: int, cells: tuple[int, ...]) -> tuple[int, ...]:
        x, y = cells
        here, there = pos[:, t], pos[:, t + 1]
        crossing = np.flatnonzero(((here == x) & (there == y)) | ((here == y) & (there == x)))
        return tuple(int(k) for k in crossing)

    def conflicts(self, pos: np.ndarray, depot: int) -> list[Conflict]:
        out = []
        for t, (lo, hi), _ in self.events(pos, depot):
            here, there = pos[:, t], pos[:, t + 1]
            up = np.flatnonzero((here == lo) & (there == hi)).tolist()
            down = np.flatnonzero((here == hi) & (there == lo)).tolist()
            for r, s in itertools.product(up, down):
                a, b = min(r, s), max(r, s)
                out.append(Conflict(self.name, t, (a, b), (int(pos[a, t]), int(pos[a, t + 1]))))
        return out

    def where(self, c: Conflict) -> str:
        u, v = c.cells
        return f"swap cells {u + 1} and {v + 1} between t={c.t} and t={c.t + 1}"

    def avoid(self, c: Conflict) -> tuple[Constraint, Constraint]:
        a, b = c.robots
        u, v = c.cells
        return Constraint(a, no_move=((c.t, u, v),)), Constraint(b, no_move=((c.t, v, u),))

    def take(self, c: Conflict) -> tuple[Constraint, Constraint]:
        a, b = c.robots
        u, v = c.cells
        return (Constraint(a, pin=((c.t, u), (c.t + 1, v))),
                Constraint(b, pin=((c.t, v), (c.t + 1, u))))

    def key(self, t: np.ndarray, cells: np.ndarray, size: int) -> np.ndarray:
        keys: np.ndarray = (t * size + cells[:, 0]) * size + cells[:, 1]
        return keys

    def keys_fit(self, steps: int, size: int) -> bool:
        return steps * size * size < _INT64_SAFE

    def meets(self, table: Table, t: int, a: int, b: int, depot: int) -> int:
        if a == b or depot in (a, b) or not isinstance(table, EdgeTable):
            return 0
        return table.at(t).count((b, a))

    def path_hits(self, table: Table, path: np.ndarray, depot: int) -> int:
        if not isinstance(table, EdgeTable):
            return 0
        cells = path.tolist()
        n = 0
        for t in range(len(cells) - 1):
            moves = table.at(t)
            if moves and cells[t] != cells[t + 1]:
                n += moves.count((cells[t + 1], cells[t]))
        return n

    def self_hits(self, path: np.ndarray, depot: int) -> int:
        return 0  # a robot's own moves never cross each other

    def corridor(self, table: Table, cells: np.ndarray, local: np.ndarray, nb: np.ndarray,
                 horizon: int) -> Corridor:
        if not isinstance(table, EdgeTable):
            raise TypeError("the swap rule reads a table of edges")
        moves = [[(int(local[a]), int(local[b])) for a, b in ms if local[a] >= 0 and local[b] >= 0]
                 for ms in table.moves]
        return _EdgeCorridor(moves, nb)

    def milp_rows(self, space: MilpSpace) -> MilpRows:
        # S >= x_k(u->v) + x_p(v->u) - 1 for the opposite moves of one edge at the same t
        move, n_cells = space.moves, space.n_cells
        if not len(move):
            return MilpRows(np.zeros((0, 2), dtype=np.int64), ())
        tail, head, at = space.arc_tail[move], space.arc_head[move], space.arc_time[move]
        key = (at * n_cells + tail) * n_cells + head
        rev = (at * n_cells + head) * n_cells + tail
        order = np.argsort(key)
        pos = np.minimum(np.searchsorted(key[order], rev), len(order) - 1)
        hit = (key[order][pos] == rev) & (tail < head)
        opposite = np.stack([move[hit], move[order[pos[hit]]]], axis=1).astype(np.int64)
        fa, ba = opposite[:, 0], opposite[:, 1]
        e = np.arange(len(opposite))
        blocks = tuple(PairRows(e, x1, e, x2, e, e, len(e)) for x1, x2 in ((fa, ba), (ba, fa)))
        return MilpRows(opposite.reshape(-1, 2), blocks)

    def milp_size(self, nodes: int, occupancy: int, edges: int) -> tuple[int, int, int]:
        return edges, 2 * edges, 6 * edges


VERTEX, SWAP = Vertex(), Swap()
RULES: dict[str, Rule] = {r.name: r for r in (VERTEX, SWAP)}  # the order rows and events take
CONFLICT_KINDS = tuple(RULES)


def rule(name: str) -> Rule:
    """The rule called ``name``; one clear error naming the known rules if there is none."""
    found = RULES.get(name) if isinstance(name, str) else None
    if found is None:
        raise UnknownRule(f"unknown collision rule {name!r}: expected one of "
                          f"{', '.join(CONFLICT_KINDS)}")
    return found


def rules_of(conflicts: Iterable[str]) -> tuple[Rule, ...]:
    """The rules named in ``conflicts`` (an instance's ``collisions.conflicts``), in the
    registry's order, whatever the order they are listed in."""
    return _rules_of(tuple(conflicts))


@lru_cache(maxsize=64)
def _rules_of(conflicts: tuple[str, ...]) -> tuple[Rule, ...]:
    for name in conflicts:
        rule(name)
    return tuple(r for r in RULES.values() if r.name in conflicts)


def describe(conflicts: Iterable[str] | None = None) -> str:
    """'vertex: two robots ...; swap: ...': the rules listed (default: all), for help texts."""
    rules = RULES.values() if conflicts is None else rules_of(conflicts)
    return "; ".join(f"{r.name}: {r.description}" for r in rules)


# -- every listed rule at once ---------------------------------------------------------------


def count_by_rule(pos: np.ndarray, depot: int, conflicts: Iterable[str]) -> dict[str, int]:
    """Collisions per rule on a (robots, horizon) array; every known rule is a key, and a rule
    not in ``conflicts`` counts 0."""
    listed = rules_of(conflicts)
    return {name: (r.count(pos, depot) if r in listed else 0) for name, r in RULES.items()}


def count_paths_by_rule(paths: Sequence[Sequence[int]], depot: int,
                        conflicts: Iterable[str]) -> dict[str, int]:
    """:func:`count_by_rule` of ``paths`` (cells >= 0) without their dense
    :func:`positions`, in memory linear in the paths' total length."""
    listed = rules_of(conflicts)
    arrays = [np.asarray(p, dtype=np.int64) for p in paths if len(p)]
    return {name: (r.count_paths(arrays, depot) if r in listed else 0)
            for name, r in RULES.items()}


def total(pos: np.ndarray, depot: int, conflicts: Iterable[str]) -> int:
    """All collisions of the listed rules on a (robots, horizon) array."""
    return sum(r.count(pos, depot) for r in rules_of(conflicts))


def find_conflicts(pos: np.ndarray, depot: int, conflicts: Iterable[str]) -> list[Conflict]:
    """Every pairwise conflict of the listed rules, earliest first; at one step the registry's
    order of rules (vertex before swap), then by robots: what conflict-based search branches on
    (the first) and counts."""
    order = {name: i for i, name in enumerate(RULES)}
    found = [c for r in rules_of(conflicts) for c in r.conflicts(pos, depot)]
    found.sort(key=lambda c: (c.t, order[c.rule], c.robots))
    return found


# -- the compatibility names (the two rules' counts as a pair) --------------------------------


def vertex_events(pos: np.ndarray, depot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, cells, pairs): non-depot cell and time held by n >= 2 robots: n(n-1)/2 pairs."""
    ev = VERTEX.events(pos, depot)
    return ev.t, ev.cells[:, 0], ev.pairs


def swap_events(pos: np.ndarray, depot: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(times, a, b, pairs): robots crossing edge a-b in opposite directions between t and t+1.

    Each unordered crossing is reported once (a < b), with the number of robot pairs.
    """
    ev = SWAP.events(pos, depot)
    return ev.t, ev.cells[:, 0], ev.cells[:, 1], ev.pairs


def count_vertex(pos: np.ndarray, depot: int) -> int:
    """The number of vertex collisions: sum over non-depot cells and times of n(n-1)/2."""
    return VERTEX.count(pos, depot)


def count_collisions(pos: np.ndarray, depot: int, conflicts: Sequence[str]) -> tuple[int, int]:
    """(vertex, swap) collision counts; a kind not in ``conflicts`` counts 0."""
    by = count_by_rule(pos, depot, conflicts)
    return by["vertex"], by["swap"]


def count_path_collisions(paths: Sequence[Sequence[int]], depot: int,
                          conflicts: Sequence[str]) -> tuple[int, int]:
    """(vertex, swap) counts of ``paths`` (cells >= 0), as :func:`count_collisions` of their
    :func:`positions`, in memory linear in the paths' total length."""
    by = count_paths_by_rule(paths, depot, conflicts)
    return by["vertex"], by["swap"]


# -- grouping entries into events ------------------------------------------------------------


def _no_events(arity: int) -> Events:
    return Events(_EMPTY, np.zeros((0, arity), dtype=np.int64), _EMPTY)


def _groups(*columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index of each distinct row's first occurrence in sorted order, its count) for rows of
    equal-length int64 columns, without combining them into one (overflowing) key."""
    order = np.lexsort(columns[::-1])  # the first column is the primary key
    cols = [c[order] for c in columns]
    change = np.zeros(len(order), dtype=bool)
    if len(order):
        change[0] = True
        for c in cols:
            change[1:] |= c[1:] != c[:-1]
    starts = np.flatnonzero(change)
    counts = np.diff(np.append(starts, len(order)))
    return order[starts], counts


def _vertex_from_events(t: np.ndarray, cell: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if len(t) < 2:
        return _EMPTY, _EMPTY, _EMPTY
    size = int(cell.max()) + 1
    if (int(t.max()) + 1) * size < _INT64_SAFE:
        uniq, counts = np.unique(t * size + cell, return_counts=True)
        hit = counts >= 2
        c = counts[hit]
        return uniq[hit] // size, uniq[hit] % size, c * (c - 1) // 2
    first, counts = _groups(t, cell)
    hit = counts >= 2
    c = counts[hit]
    return t[first[hit]], cell[first[hit]], c * (c - 1) // 2


def _swap_from_events(t: np.ndarray, a: np.ndarray, b: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if len(t) < 2:
        return _EMPTY, _EMPTY, _EMPTY, _EMPTY
    # A crossing of edge {lo, hi} at t is one move lo -> hi and one hi -> lo: group the moves
    # by (t, lo, hi) and count each direction.
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    up = (a < b).astype(np.int64)
    size = int(hi.max()) + 1
    if (int(t.max()) + 1) * size * size < _INT64_SAFE:
        keys = (t * size + lo) * size + hi
        uniq, inverse = np.unique(keys, return_inverse=True)
        n_up = np.bincount(inverse, weights=up, minlength=len(uniq)).astype(np.int64)
        n_all = np.bincount(inverse, minlength=len(uniq))
        pairs = n_up * (n_all - n_up)
        hit = pairs > 0
        ut, rest = np.divmod(uniq[hit], size * size)
        ua, ub = np.divmod(rest, size)
        return ut, ua, ub, pairs[hit]
    order = np.lexsort((hi, lo, t))
    ts, los, his, ups = t[order], lo[order], hi[order], up[order]
    change = np.ones(len(order), dtype=bool)
    change[1:] = (ts[1:] != ts[:-1]) | (los[1:] != los[:-1]) | (his[1:] != his[:-1])
    starts = np.flatnonzero(change)
    n_all = np.diff(np.append(starts, len(order)))
    n_up = np.add.reduceat(ups, starts)
    pairs = n_up * (n_all - n_up)
    hit = pairs > 0
    s = starts[hit]
    return ts[s], los[s], his[s], pairs[hit]
