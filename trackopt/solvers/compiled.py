"""Point functions and their derivatives compiled to machine code, cached on disk: used by the
transient engine (``transient.transcription``) and by the quasi-steady one
(``point_functions.point_derivatives``).

CasADi evaluates an SX Function in its virtual machine, one instruction at a time; the same
Function generated as C and compiled (``gcc -O1``, the Hessian ``-Og``: ``FLAGS``,
``HESSIAN_FLAGS``) runs 3-6x faster (measured on the U-turn's point function at (4, 2) nodes
per panel: the Jacobian 94 -> 15-25 us per point, the Lagrangian
Hessian of a point 325 -> 60 us). Compiling costs seconds (the Hessian, 120 000 instructions:
~10 s of gcc CPU at -Og), so:

* the compiler runs in a separate process (``start``), started before the quasi-steady warm start
  so that the two overlap; a library still compiling when IPOPT starts (the exact Hessian's)
  is not waited for: ``Swappable`` evaluates its SX Function in the virtual machine until the
  compiler is done, then the compiled one, and the compiler process moves its library into
  the cache itself (a solve that ends first leaves it to the next one);
* the shared library is cached under ``cache_dir()`` (``$TRACKOPT_CACHE``, default
  ``~/.cache/trackopt/compiled``) by the SHA-256 of its C source, or of a key that determines its
  functions (the serialised point function and the code deriving the Jacobian or Hessian from
  it: then a cached library needs neither their SX build nor their source): the same vehicle,
  soil, terrain and quadrature reuse it without compiling (delete the directory to clear it).
  The quasi-steady point functions take the problem's numbers as an input
  (``point_functions.COMPILE_CONSTANTS_AS_INPUTS``, ``pointwise.lift_constants``; the symbolic
  ``transcription.COMPILE_PARAMETRIC`` is an option, off): their source, hence their library, is
  that of the model's structure (terrain type, firm or Bekker soil, the set of limits, the
  objective type, which numbers are zero), shared by every soil, vehicle and slope of it;
* without a C compiler (``$CC``, else ``cc`` or ``gcc`` on the PATH), or when it fails, the SX
  Functions themselves are used (the same values, in the virtual machine): the result never
  depends on whether the compiler was there, only the time.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

#: Compiler flags of the point function and its Jacobian: -O1 runs 1.5-2x faster than -O0
#: (the heavy-clay turn's Jacobian 27 -> 15 us per point) for 3.5-3.9 s of gcc CPU instead of
#: 1.3 s; -Og and -Os compile 3-4x longer than -O1 here (11-17 s), -O2 2x longer for 12 % more.
FLAGS = ("-O1", "-fPIC", "-shared")
#: Flags of the point function and Jacobian when IPOPT approximates the Hessian (L-BFGS: the
#: minimum-time class, 50-80 iterations): -O0 compiles in 1.3 s of gcc CPU against 3.5-3.9 s,
#: within the quasi-steady warm start, and costs 12 us more per point and Jacobian (27 against
#: 15 us): 0.3 s over the U-turn's 65 iterations at 400 points, where -O1 costs 2.4 s more gcc.
FEW_ITERATIONS_FLAGS = ("-O0", "-fPIC", "-shared")
#: Flags of the Lagrangian Hessian's library (120 000 instructions): -Og compiles in 9.6-10 s of
#: gcc CPU where -O1 takes 12.8-13.3 s, and runs as fast (40-51 us per point against 46-52;
#: -O0: 3.2 s but 200-213 us; -O2: 72 s; -Os: 174 s), measured on the heavy-clay and the Tang's
#: sand turns' point functions (gcc 12).
HESSIAN_FLAGS = ("-Og", "-fPIC", "-shared")
#: Environment variable naming the cache directory.
CACHE_ENV = "TRACKOPT_CACHE"


def cache_dir() -> Path:
    """The directory of the compiled libraries (``$TRACKOPT_CACHE`` or ~/.cache/trackopt/compiled)."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "trackopt" / "compiled"


def compiler() -> str | None:
    """The C compiler found (``$CC``, ``cc``, ``gcc``), or None."""
    for c in (os.environ.get("CC"), "cc", "gcc"):
        if c and shutil.which(c):
            return shutil.which(c)
    return None


def c_source(functions) -> str:
    """The C source of the SX ``functions`` (one file, CasADi's code generator)."""
    cg = ca.CodeGenerator("trackopt_point", {"with_header": False, "verbose": False})
    for f in functions:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + os.sep)
        return (Path(tmp) / "trackopt_point.c").read_text()


class Compiled:
    """SX Functions being compiled into one shared library (``start``); ``functions()`` waits
    for the compiler and returns the compiled Functions (the SX ones when compiling failed or
    was not possible); ``stats`` says which, and the time."""

    def __init__(self, functions, library: Path | None, process, source: Path | None, t0,
                 why: str = "no C compiler", names=None):
        self._sx = functions if callable(functions) else list(functions)
        self._names = list(names) if names is not None else [f.name() for f in self._sx]
        self._why = why
        self._library, self._process, self._source, self._t0 = library, process, source, t0
        self._out = None
        self.stats: dict = {}

    def discard(self):
        """Stop a compiler still running (its result is not needed) and remove its files."""
        if self._process is not None and self._out is None:
            if self._process.poll() is None:
                try:    # the shell and its compiler: their own process group
                    os.killpg(self._process.pid, signal.SIGKILL)
                except OSError:
                    self._process.kill()
            self._process.communicate()
            Path(self._process.args[-1]).unlink(missing_ok=True)
            if self._source is not None:
                self._source.unlink(missing_ok=True)
            self._process = None
            self._library = None
        self.stats = dict(kind="not needed")

    def ready(self) -> bool:
        """True when ``functions()`` would not wait for the compiler."""
        return self._out is not None or self._process is None or self._process.poll() is not None

    def _sx_functions(self) -> list:
        """The SX Functions (built now when they were handed over as a builder)."""
        if callable(self._sx):
            self._sx = list(self._sx())
        return self._sx

    def functions(self) -> list:
        if self._out is not None:
            return self._out
        t_wait = time.perf_counter()
        how = f"virtual machine ({self._why})" if self._library is None else "cached"
        if self._process is not None:
            err = self._process.communicate()[1]
            tmp = Path(self._process.args[-1])
            if self._process.returncode == 0 and (tmp.exists() or self._library.exists()):
                if tmp.exists():
                    os.replace(tmp, self._library)
                how = "compiled"
            else:
                how = f"virtual machine (the compiler failed: {err.decode(errors='replace')[-200:]})"
            if self._source is not None:
                self._source.unlink(missing_ok=True)
        out = None
        if how in ("compiled", "cached"):
            try:
                out = [ca.external(n, str(self._library)) for n in self._names]
            except RuntimeError as exc:   # a corrupt cache entry: the virtual machine
                how = f"virtual machine (loading failed: {str(exc).splitlines()[-1][:120]})"
        if out is None:
            out = self._sx_functions()
        self._out = out
        self.stats = dict(kind=how, wait=time.perf_counter() - t_wait,
                          since_start=time.perf_counter() - self._t0,
                          library=str(self._library) if self._library else None)
        return out


def library_path(source: str | None, flags=FLAGS, key: str | None = None) -> Path:
    """Where the cache keeps the library of C ``source`` compiled with ``flags`` (or of the
    recipe ``key``, ``start``)."""
    key = hashlib.sha256(((source if key is None else "key " + key) + " ".join(flags))
                         .encode()).hexdigest()[:24]
    return cache_dir() / f"point_{key}.so"


def cached(groups, flags=None) -> bool:
    """True when every list of SX Functions in ``groups`` is in the cache already, compiled
    with its ``flags`` (default ``FLAGS``): ``start_group`` would compile nothing."""
    flags = flags or [FLAGS] * len(groups)
    return compiler() is not None and all(
        library_path(c_source(g), fl).exists() for g, fl in zip(groups, flags) if g)


def start(functions, enabled: bool = True, why: str | None = None, flags=FLAGS, key=None,
          names=None) -> Compiled:
    """Start compiling the SX ``functions`` into one cached shared library (module docstring)
    with the compiler ``flags``; returns at once (the compiler runs in its own process). Not
    ``enabled``: the SX Functions (``why`` says why, in ``stats``).

    ``functions`` may be a builder (a callable returning them) with their ``names`` and a
    ``key``: a text that determines them (the serialised point function, the code that derives
    them from it and the CasADi version). The library is then cached by that key, and the
    Functions are built only when it is not in the cache or cannot be loaded (the Hessian's SX
    build and C source cost 2-3 s that a cached solve does not need)."""
    t0 = time.perf_counter()
    cc = compiler() if enabled else None
    if callable(functions) and (key is None or names is None):
        functions = list(functions())
    if cc is None:
        return Compiled(functions, None, None, None, t0,
                        why or ("no C compiler" if enabled else "not enabled"), names)
    src = None if callable(functions) else c_source(functions)
    lib = library_path(src, flags, key)
    d = lib.parent
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return Compiled(functions, None, None, None, t0, names=names)
    if lib.exists():
        return Compiled(functions, lib, None, None, t0, names=names)
    if callable(functions):
        functions = list(functions())
        src = c_source(functions)
    try:
        fd, cpath = tempfile.mkstemp(suffix=".c", dir=d)
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        tmp_lib = Path(cpath).with_suffix(".so.tmp")
        # the process moves its library into the cache itself: a solve that ends before the
        # compiler (``Swappable``) leaves it to finish for the next solve
        script = '"$0" "$@" && mv -f "$TMP_LIB" "$LIB"; s=$?; rm -f "$SRC"; exit $s'
        env = dict(os.environ, TMP_LIB=str(tmp_lib), LIB=str(lib), SRC=cpath)
        proc = subprocess.Popen(["/bin/sh", "-c", script, cc, *flags, cpath, "-lm", "-o",
                                 str(tmp_lib)], env=env, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    except OSError as exc:   # a read-only cache, a compiler that does not start
        return Compiled(functions, None, None, None, t0, f"compiler not started: {exc}", names)
    return Compiled(functions, lib, proc, Path(cpath), t0, names=names)


class _Standing(ca.Callback):
    """A Callback with the inputs, outputs and sparsities of ``self._vm`` (the SX Function it
    stands in for; ``Swappable`` and ``DeferredMap``)."""

    def get_n_in(self):
        return self._vm.n_in()

    def get_n_out(self):
        return self._vm.n_out()

    def get_name_in(self, i):
        return self._vm.name_in(i)

    def get_name_out(self, i):
        return self._vm.name_out(i)

    def get_sparsity_in(self, i):
        return self._vm.sparsity_in(i)

    def get_sparsity_out(self, i):
        return self._vm.sparsity_out(i)


class _MapPattern:
    """For a Callback standing in for a mapped point function inside the NLP's graph: the
    Jacobian sparsity of the map (a Callback's default is dense, and nlpsol's colouring of the
    whole NLP then never ends)."""

    def has_jac_sparsity(self, oind, iind):
        return True

    def get_jac_sparsity(self, oind, iind, symmetric):
        # the map's own pattern: a Callback is otherwise taken as dense, and the NLP's
        # Jacobian and Hessian patterns with it
        return self._vm.jac_sparsity(oind, iind, symmetric)


class Swappable(_Standing):
    """A Function evaluated by ``vm`` (the SX Function in CasADi's virtual machine) until the
    compiler of ``part`` (a ``Compiled``) has finished, from then on by ``make(part.functions())``
    (the compiled one, the same values): a solve starts without waiting for the compiler and
    its later evaluations run compiled. ``calls_before`` counts the evaluations before the
    switch (None while not switched)."""

    def __init__(self, name, vm, part, make):
        ca.Callback.__init__(self)
        self._vm, self._part, self._make = vm, part, make
        self._f = None
        self.calls = 0
        self.calls_before = None
        self.construct(name, {})


    def eval(self, args):
        if self._f is None and self._part.ready():
            self._f = self._make(self._part.functions())
            self.calls_before = self.calls
        self.calls += 1
        return (self._f or self._vm).call(args)


class SwappableMap(_MapPattern, Swappable):
    """``Swappable`` of a mapped point function inside the NLP's graph (``_MapPattern``)."""


class Deferred:
    """SX Functions whose compiled twins are built only once their evaluations in CasADi's
    virtual machine have cost as much CPU as their compiler is expected to (``compile_cpu``, s;
    the ski-rental rule: a solve that ends early never pays the compiler, one that runs long
    pays at most about twice the better choice made in hindsight); then ``functions`` are
    compiled in the background (``start``, with ``flags``, one library). ``mapped(k, n)`` is
    function k mapped over n points as a Function (``DeferredMap``) that evaluates the SX map
    and, from the first evaluation after the library is ready, the compiled one (the same
    values). ``started``: the evaluations (of all its maps) before the compiler started (None
    if it did not)."""

    def __init__(self, functions, compile_cpu, flags=FLAGS):
        self.functions = list(functions)
        self._budget, self._flags = float(compile_cpu), flags
        self._part = self._out = None
        self.vm_cpu = 0.0
        self.calls = 0
        self.started = None
        self.maps = []

    def charge(self, cpu):
        """Count ``cpu`` s of evaluations in the virtual machine; start the compiler when they
        reach the budget."""
        self.calls += 1
        self.vm_cpu += cpu
        if self._part is None and self.vm_cpu >= self._budget:
            self._part = start(self.functions, flags=self._flags)
            self.started = self.calls

    def compiled(self):
        """The compiled Functions when their library is ready, else None."""
        if self._out is None and self._part is not None and self._part.ready():
            self._out = self._part.functions()
        return self._out

    def mapped(self, k, n):
        m = DeferredMap(self, k, n)
        self.maps.append(m)       # (a Callback must outlive the Functions that call it)
        return m

    def describe(self) -> str:
        """How its functions were evaluated, for ``stats["compiled"]``."""
        names = ", ".join(f.name() for f in self.functions)
        if self.started is None:
            return f"{names}: virtual machine ({self.calls} evaluations, {self.vm_cpu:.2f} s)"
        switched = [m.calls_before for m in self.maps if m.calls_before is not None]
        if not switched:
            return (f"{names}: compiler started after {self.started} evaluations, not ready "
                    "before the end")
        kind = (self._part.stats or {}).get("kind", "?")
        return (f"{names}: {kind} (compiler started after {self.started} evaluations; "
                f"{sum(m.calls for m in self.maps)} in all)")


class DeferredMap(_MapPattern, _Standing):
    """Function k of a ``Deferred`` mapped over n points: the SX map until the library is
    ready, then the compiled one. ``calls_before``: its evaluations before the switch."""

    def __init__(self, deferred, k, n):
        ca.Callback.__init__(self)
        self._d, self._k, self._n = deferred, k, n
        self._vm = deferred.functions[k].map(n)
        self._f = None
        self.calls = 0
        self.calls_before = None
        self.construct(f"{self._vm.name()}_deferred", {})

    def eval(self, args):
        if self._f is None:
            fns = self._d.compiled()
            if fns is not None:
                self._f = fns[self._k].map(self._n)
                self.calls_before = self.calls
        self.calls += 1
        if self._f is not None:
            return self._f.call(args)
        c0 = time.process_time()
        out = self._vm.call(args)
        self._d.charge(time.process_time() - c0)
        return out


class Group:
    """Several ``Compiled`` libraries compiled side by side (one compiler process each: on two
    cores the Jacobian's library does not wait behind the Hessian's); ``functions()`` is their
    functions in order."""

    def __init__(self, parts):
        self.parts = list(parts)
        self.stats: dict = {}

    def functions(self) -> list:
        out = [f for part in self.parts for f in part.functions()]
        kinds = [part.stats.get("kind") for part in self.parts]
        self.stats = dict(kind=kinds[0] if len(set(kinds)) == 1 else ", ".join(kinds),
                          wait=sum(part.stats.get("wait", 0.0) for part in self.parts),
                          since_start=max(part.stats.get("since_start", 0.0)
                                          for part in self.parts),
                          libraries=[part.stats.get("library") for part in self.parts])
        return out

    def discard(self):
        for part in self.parts:
            part.discard()
        self.stats = dict(kind="not needed")


def start_group(groups, enabled: bool = True, why: str | None = None, flags=None,
                recipes=None) -> Group:
    """``start`` for each list of SX Functions in ``groups``, each its own library; ``flags``:
    the compiler flags of each group (default ``FLAGS`` for all); ``recipes``: for each group
    None, or (key, names) when the group is a builder (``start``)."""
    flags = flags or [FLAGS] * len(groups)
    recipes = recipes or [None] * len(groups)
    return Group([start(g, enabled, why, fl, *(rc or (None, None)))
                  for g, fl, rc in zip(groups, flags, recipes) if g])


__all__ = ["start", "start_group", "cached", "library_path", "Compiled", "Deferred", "DeferredMap",
           "Group", "Swappable", "SwappableMap",
           "cache_dir", "compiler", "c_source",
           "FLAGS", "HESSIAN_FLAGS", "FEW_ITERATIONS_FLAGS", "CACHE_ENV"]
