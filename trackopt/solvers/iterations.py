"""The IPOPT iterations of a quasi-steady ``Result``, counted one way for every caller.

``iterations(result)`` is the number the multi-start records per start (``stats["starts"]``),
the staged solve budgets its plain start with (``Collocation._with_plain``) and a study's row
holds (``iterations_all``); ``account(result)`` is that number with a one-line account of it
(the study's ``stages`` column, ``trackopt.studies.runner.stage_record``). What is counted:

* the homotopy's stages (``stats["homotopy"]``: the minimum-time stage with its retries and the
  guided stage), a guided stage kept as the answer once (``Collocation._guided`` takes its
  iterations out of the homotopy's record: they are the Result's own);
* each solve of the problem (``Result.refinements``: grid sequence, restarts, DEM stall
  retries, mesh refinements; else ``stats["iterations"]``);
* after a fallback (``stats["fallback"]``) the first try's stages (its attempts are the leading
  ``refinements``, the last one ``then="fallback"``; a fallback that stopped after its
  minimum-time stage, ``FALLBACK_SKIP_REPEAT``, has no attempts of its own);
* with ``TURN_PLAIN`` the other of a turn's two solves (``stats["plain"]``).

Before round 8 the multi-start counted the attempts and refinements only (not the homotopy's
stages), the staged solve and the study each had their own copy of the rest.
"""

from __future__ import annotations


def iterations(result) -> int:
    """IPOPT iterations of every stage of ``result`` (module docstring)."""
    return account(result)[0]


def _homotopy(h) -> tuple[int, list[str]]:
    """(iterations, account) of a homotopy record (``stats["homotopy"]``)."""
    parts, its = [], 0
    if not h:
        return its, parts
    g = h.get("guided") or {}
    kept = bool(g) and g.get("released") is False
    # the record's iterations: the minimum-time stage's plus a released guided stage's
    t_its = int(h.get("iterations") or 0) - (0 if kept else int(g.get("iterations") or 0))
    if h.get("objective") == "time":
        parts.append(f"time {t_its}/{h.get('intervals')}"
                     + ("" if h.get("converged") else " not converged"))
        its += t_its
    if g:
        parts.append(f"guided {g.get('iterations')}/{g.get('intervals')}"
                     + (" kept" if kept else "")
                     + ("" if g.get("converged") else " not converged"))
        if not kept:    # a kept guided solve is the final solve, counted with the attempts
            its += int(g.get("iterations") or 0)
    return its, parts


def account(result) -> tuple[int, str]:
    """(IPOPT iterations of every stage of ``result``, a one-line account of them), e.g.
    ``time 41/30, guided 96/30, 60: 77 optimal`` or, after a fallback, ``first time 40/30,
    guided 80/30, 60: 600 failed | fallback, time 52/60, ...``."""
    stats = getattr(result, "stats", {}) or {}
    total, parts = 0, []
    fb = stats.get("fallback")
    refs = list(getattr(result, "refinements", ()) or ())
    if fb:
        its, p = _homotopy(fb.get("homotopy"))
        n_first = 0
        for k, r in enumerate(refs):      # the first pipeline's attempts end with then="fallback"
            if r.then == "fallback":
                n_first = k + 1
                break
        first = refs[:n_first]
        its += sum(int(r.iterations or 0) for r in first)
        p += [f"{r.intervals}: {r.iterations} {r.status}" for r in first]
        total += its
        parts.append("first " + ", ".join(p) + " | fallback")
        refs = refs[n_first:]
    its, p = _homotopy(stats.get("homotopy"))
    total += its
    parts += p
    if refs:
        total += sum(int(r.iterations or 0) for r in refs)
        parts += [f"{r.intervals}: {r.iterations} {r.status}" + (f" {r.then}" if r.then else "")
                  for r in refs]
    elif not fb and stats.get("iterations") is not None:
        # (after a fallback that stopped after its stage, ``FALLBACK_SKIP_REPEAT``, nothing more)
        total += int(stats.get("iterations") or 0)
        parts.append(f"{stats.get('intervals')}: {stats.get('iterations')} {result.status}")
    pl = stats.get("plain")
    if pl:      # TURN_PLAIN: the other of the two solves
        other = pl.get("staged") if pl.get("kept") else pl
        n = int((other or {}).get("iterations") or 0)
        total += n
        parts.append((f"staged {n} {other.get('status')} not kept" if pl.get("kept")
                      else f"plain {n} {pl.get('status')} not kept"))
    return int(total), ", ".join(parts)
