"""The answer to a ``Problem``, as data: status, energy, duration, the trajectory as named arrays,
the binding limit, the seed, the mesh refinements and the solver statistics; ``to_json`` /
``from_json`` (a round trip), ``to_csv``, ``plot``.

``status`` is a ``Status`` ("optimal", "infeasible" or "failed"; a ``str``, so JSON and the CLI
see the plain word); ``message`` is one sentence naming the binding (optimal) or violated
(otherwise) limit and where, and ``binding_limit`` that limit's name (a key of
``trackopt.limits.LIMIT_TEXT``; None when none binds). A failed or infeasible result keeps the
last iterate (or, refused before solving, the initial guess) in ``trajectory`` for diagnosis; it
is never None. ``trajectory_kind`` says which ("solution", "last iterate", "initial guess"; an
infeasible ``trackopt drive``: "partial profile", the profile up to the stretch); in
anything but a solution the energy is NaN and the values no physical state can have (slips
beyond +-100 % and what follows from them) are NaN: None in JSON, empty cells in CSV, "-" in the
summary, gaps in the plots. ``fine_grid_margin`` is the worst margin of the re-check on the 5x
finer grid: an optimal result with a negative one (above the tolerance) is "optimal within
tolerance" (``within_tolerance``), said in its message with the number.

Trajectory arrays (all equal length, SI units, time-ordered over the node and the collocation
points of every interval): t, x, y, yaw, speed, curvature, accel, heading (on the slope, from the
uphill fall line), slope, F_left/right, Fmax_left/right, W_left/right, power_left/right, slip_left/
right, sprocket_speed_left/right (rad/s), cumulative_energy, the model's margins
(traction_margin_left/right, side_slide_margin,
rollover_margin_left/right, pivot_margin) and ``limit_<name>``: the margin to each enforced limit
of the problem (``trackopt.limits.LIMIT_TEXT``), per weight; < 0 means violated.

This module holds data only: it is built by ``trackopt.solvers.postprocess`` and read by the plots,
the studies and the CLI. It imports nothing of trackopt but ``_format`` and the plots (lazily, in ``plot``), which
sit below it: they read a Result by its attributes and import nothing above the problem.
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ._format import format_finite

TRAJECTORY_NAMES = (
    "t", "x", "y", "yaw", "speed", "curvature", "accel", "heading", "slope", "F_left", "F_right",
    "Fmax_left", "Fmax_right", "W_left", "W_right", "power_left", "power_right", "slip_left",
    "slip_right", "sprocket_speed_left", "sprocket_speed_right", "cumulative_energy",
    "traction_margin_left", "traction_margin_right",
    "side_slide_margin", "rollover_margin_left", "rollover_margin_right", "pivot_margin")


class Status(enum.StrEnum):
    """How a solve ended: "optimal" (converged, every limit re-checked on the finer grid, within
    its tolerance), "infeasible" (proven before solving: a start or goal state that breaks a
    limit, a climb no heading can hold; the message names the limit and the place), "failed"
    (anything else, IPOPT's local infeasibility included; the message says what was tried, the
    likely culprits and what to try)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dataclass(frozen=True)
class Refinement:
    """One solve of a restart / mesh-refinement sequence: its intervals, status, iterations,
    solve time (s), worst margin on the 5x finer grid and that limit's name, and ``then``:
    "restarted" (from its last iterate, same grid), "refined" (on twice the intervals) or None
    for the final solve."""

    intervals: int
    status: str
    iterations: int | None
    solve_time: float
    fine_grid_margin: float | None = None
    fine_grid_limit: str | None = None
    then: str | None = None

    def __getitem__(self, key):          # dict-style reading, as the statistics were
        return getattr(self, key)

    def get(self, key, default=None):
        return getattr(self, key, default)


def _clean(v):
    """A JSON-ready copy: numpy to lists and floats, non-finite floats to None, nested results
    and dataclasses to dicts."""
    if isinstance(v, Result):
        return v.to_dict()
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return _clean(dataclasses.asdict(v))
    if isinstance(v, enum.Enum):
        return v.value
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.ndarray):
        return [_clean(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


def _nan(v):
    return math.nan if v is None else float(v)


@dataclass(frozen=True)
class Result:
    """Outcome of ``trackopt.solve``. ``energy`` in J, ``duration`` in s, ``trajectory`` a dict
    of equal-length numpy arrays (see module doc), ``binding_limit`` the name of the binding or
    violated limit, ``seed_path`` the planned seed (``GeometricPath.to_dict()``) and ``seed_note``
    what happened to the seeded starts, ``refinements`` the restarts / mesh refinements
    (``Refinement``s), ``stats`` solver statistics (iterations, build_time, solve_time,
    return_status, ...), ``fine`` the re-check on the 5x grid."""

    status: Status
    message: str
    energy: float
    duration: float
    trajectory: dict
    stats: dict = field(default_factory=dict)
    fine: dict = field(default_factory=dict, repr=False)
    problem: object = field(default=None, repr=False, compare=False)
    binding_limit: str | None = None
    seed_path: dict | None = field(default=None, repr=False)
    seed_note: str = ""
    refinements: tuple = ()
    trajectory_kind: str = "solution"
    fine_grid_margin: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "refinements", tuple(
            r if isinstance(r, Refinement) else Refinement(**r) for r in self.refinements))

    @property
    def ok(self) -> bool:
        return self.status == Status.OPTIMAL

    @property
    def within_tolerance(self) -> bool:
        """Optimal, with the finer grid's re-check breaking a limit by less than its tolerance."""
        return self.ok and self.fine_grid_margin is not None and self.fine_grid_margin < 0

    @property
    def worst_margin(self) -> float:
        """Smallest margin to any enforced limit over the trajectory (per weight)."""
        vals = [np.min(v) for k, v in self.trajectory.items()
                if k.startswith("limit_") and len(v) and np.isfinite(v).any()]
        vals = [v for v in vals if math.isfinite(v)]
        return float(min(vals)) if vals else math.nan

    def replace(self, **changes) -> Result:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def summary(self) -> str:
        """A few lines for the terminal."""
        st = self.stats
        label = "optimal within tolerance" if self.within_tolerance else str(self.status)
        lines = [f"status: {label}: {self.message}"]
        if self.trajectory_kind == "solution":
            lines.append(f"energy: {format_finite(self.energy / 1e6, '.4g')} MJ   duration: "
                         f"{format_finite(self.duration, '.4g')} s   "
                         f"worst margin: {format_finite(self.worst_margin, '.3g')}")
        elif self.status != Status.INFEASIBLE or st.get("iterations", 0) > 0:
            lines.append(f"last iterate (not a solution): duration "
                         f"{format_finite(st.get('duration_last_iterate', self.duration), '.4g')} s, "
                         f"worst margin {format_finite(self.worst_margin, '.3g')}; no energy reported")
        lines.append(f"solver: {st.get('return_status', '-')}, {st.get('iterations', 0)} iterations, "
                     f"{st.get('solve_time', 0.0):.3g} s solve + {st.get('build_time', 0.0):.3g} s build, "
                     f"{st.get('intervals', 0)} intervals; guess: {st.get('initial_guess', '-')}")
        if self.refinements:
            def step(h):
                fm = h.fine_grid_margin
                fm = "-" if fm is None or not math.isfinite(fm) else f"{fm:.2g}"
                then = {"restarted": ", then restarted", "fallback": ", then the default stages"}.get(h.then, "")
                return f"{h.intervals} ({h.status}, {h.iterations} it., fine-grid margin {fm}{then})"

            lines.append(f"mesh refinement: {', '.join(step(h) for h in self.refinements)}")
        return "\n".join(lines)

    def __str__(self):
        return self.summary()

    def to_dict(self) -> dict:
        """Plain JSON-ready dict: status, message, energy, duration, worst_margin, binding_limit,
        seed_path, seed_note, refinements, trajectory, stats, fine (non-finite numbers as None)."""
        return _clean(dict(status=self.status, message=self.message, energy=self.energy,
                           duration=self.duration, worst_margin=self.worst_margin,
                           binding_limit=self.binding_limit, seed_path=self.seed_path,
                           seed_note=self.seed_note, refinements=self.refinements,
                           trajectory_kind=self.trajectory_kind,
                           fine_grid_margin=self.fine_grid_margin,
                           trajectory=self.trajectory, stats=self.stats, fine=self.fine))

    @classmethod
    def from_dict(cls, d: dict, problem=None) -> Result:
        """The Result of ``to_dict`` (arrays back to numpy; the problem is not stored: pass it)."""
        def arrays(tab):
            return {k: (np.array([_nan(x) for x in v], float) if isinstance(v, list) else _nan(v))
                    for k, v in (tab or {}).items()}

        return cls(status=d["status"], message=d["message"], energy=_nan(d["energy"]),
                   duration=_nan(d["duration"]), trajectory=arrays(d["trajectory"]),
                   stats=dict(d.get("stats") or {}), fine=arrays(d.get("fine")), problem=problem,
                   binding_limit=d.get("binding_limit"), seed_path=d.get("seed_path"),
                   seed_note=d.get("seed_note") or "",
                   refinements=tuple(Refinement(**r) for r in d.get("refinements") or ()),
                   trajectory_kind=d.get("trajectory_kind") or "solution",
                   fine_grid_margin=d.get("fine_grid_margin"))

    def to_json(self, path: str | os.PathLike | None = None) -> str:
        """JSON text; written to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            with open(path, "w") as fh:
                fh.write(text + "\n")
        return text

    @classmethod
    def from_json(cls, text_or_path: str | os.PathLike, problem=None) -> Result:
        """The Result of ``to_json`` text, or of a file holding it."""
        text = str(text_or_path)
        if not text.lstrip().startswith("{"):
            with open(text_or_path) as fh:
                text = fh.read()
        return cls.from_dict(json.loads(text), problem=problem)

    def to_csv(self, path: str | os.PathLike) -> None:
        """The trajectory as CSV, one column per array, one row per point (an omitted value,
        NaN, as an empty cell)."""
        names = list(self.trajectory)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*(np.asarray(self.trajectory[n]) for n in names)):
                w.writerow([f"{v:.10g}" if math.isfinite(v) else "" for v in row])

    def plot(self, path: str | os.PathLike | None):
        """Path on the terrain with heading marks, forces against Fmax, speed and power; for a
        transient-model result also side-slip, track slips and sprocket speeds."""
        if "side_slip" in self.trajectory:
            from .plots.transient_result import plot_transient_result

            return plot_transient_result(self, path)
        from .plots.result import plot_result

        return plot_result(self, path)
