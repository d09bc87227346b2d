"""Progress of long jobs on stderr: the stage (seed planning, traversability map, solve,
refinement), IPOPT's iteration, objective and constraint violation, and the time elapsed.

A ``Reporter`` is handed down through a context variable, not a global: ``with reporting(r):``
makes ``r`` the reporter of everything called inside it (in this thread or task), and
``current()`` is what the solvers and planners ask; outside any ``reporting`` block it is a silent
reporter, so library calls and tests print nothing unless they ask. The CLI makes one with
``for_terminal(quiet)``: on when stderr is a terminal and ``--quiet`` is not given.

The IPOPT hook is CasADi's ``iteration_callback`` nlpsol option (``ipopt_options``): a
``casadi.Callback`` that receives the iterate (x, f, g) after every iteration; the constraint
violation shown is max(lbg - g, g - ubg, 0) of the NLP as built (scaled), nothing is parsed from
IPOPT's log. Bars are drawn with tqdm (rate-limited by tqdm itself).
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
import time

import numpy as np

__all__ = ["Reporter", "current", "reporting", "for_terminal", "ipopt_options"]


class Reporter:
    """Writes stage lines and an iteration bar to ``stream`` (default: stderr) when ``enabled``."""

    def __init__(self, stream=None, enabled: bool = True):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(enabled)
        self.t0 = time.perf_counter()
        self._bar = None
        self._last = None

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def stage(self, name: str, detail: str = "") -> None:
        """A new stage begins: one line "[  12.3 s] solve: 60 intervals"."""
        if not self.enabled:
            return
        self.close_bar()
        text = f"[{self.elapsed():7.1f} s] {name}" + (f": {detail}" if detail else "")
        self.stream.write(text + "\n")
        self.stream.flush()

    def iteration(self, it: int, objective: float, violation: float, total: int | None = None,
                  label: str = "IPOPT") -> None:
        """IPOPT's iteration ``it`` with its objective and constraint violation."""
        if not self.enabled:
            return
        self._last = (objective, violation)
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=label, unit="it", file=self.stream, leave=False,
                             dynamic_ncols=True, mininterval=0.5)
        self._bar.set_postfix_str(f"objective {objective:.6g}, constraint violation {violation:.2g}",
                                  refresh=False)
        self._bar.update(max(0, it - self._bar.n))

    def close_bar(self, summary: str = "") -> None:
        """End the iteration bar (with a closing line, the last objective and constraint
        violation, when ``summary`` is given)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
            if summary and self.enabled:
                if self._last is not None:
                    summary += (f", objective {self._last[0]:.6g}, constraint violation "
                                f"{self._last[1]:.2g}")
                self.stream.write(f"[{self.elapsed():7.1f} s]   {summary}\n")
                self.stream.flush()
        self._last = None


_SILENT = Reporter(enabled=False)
_CURRENT: contextvars.ContextVar[Reporter] = contextvars.ContextVar("trackopt_progress",
                                                                   default=_SILENT)


def current() -> Reporter:
    """The reporter in force (a silent one outside ``reporting``)."""
    return _CURRENT.get()


@contextlib.contextmanager
def reporting(reporter: Reporter):
    """Make ``reporter`` the one ``current()`` returns inside the block."""
    token = _CURRENT.set(reporter)
    try:
        yield reporter
    finally:
        reporter.close_bar()
        _CURRENT.reset(token)


def for_terminal(quiet: bool = False, stream=None) -> Reporter:
    """The CLI's reporter: on when ``stream`` (stderr) is a terminal, off with ``quiet``."""
    stream = stream if stream is not None else sys.stderr
    isatty = getattr(stream, "isatty", None)
    return Reporter(stream, enabled=not quiet and bool(isatty and isatty()))


def ipopt_options(nx: int, lbg, ubg, max_iter: int | None = None, label: str = "IPOPT") -> dict:
    """nlpsol options that report each IPOPT iteration to the current reporter ({} when it is
    silent, so a library call costs nothing). Keep the returned dict (it holds the callback)
    alive until the solve returns."""
    rep = current()
    if not rep.enabled:
        return {}
    import casadi as ca

    lbg, ubg = np.asarray(lbg, float).ravel(), np.asarray(ubg, float).ravel()
    ng = lbg.size

    class _Iterations(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.it = 0
            self.construct("trackopt_progress", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            n = ca.nlpsol_out(i)
            if n == "f":
                return ca.Sparsity.scalar()
            if n in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if n in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            g = np.asarray(arg[ca.nlpsol_out().index("g")], float).ravel()
            viol = float(np.max(np.maximum(np.maximum(lbg - g, g - ubg), 0.0))) if ng else 0.0
            rep.iteration(self.it, float(arg[ca.nlpsol_out().index("f")]), viol, None, label)
            self.it += 1
            return [0]

    cb = _Iterations()
    return {"iteration_callback": cb, "iteration_callback_ignore_errors": True}
