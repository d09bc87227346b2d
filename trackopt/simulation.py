"""Time histories of the transient 3-DOF model (docs/physics.md; Baladi & Rohani 1981, test 107, Figs. 13-17).

``simulate(vehicle, soil, terrain, inputs, t)`` integrates the right-hand side of
``trackopt.models.transient.transient_function`` with a CasADi integrator (CVODES, BDF: the
shear forces make the velocity dynamics stiff on stiff soils) driven by sprocket-speed command
histories, linear between the sample times, and returns a ``SimulationResult`` of named arrays.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .models.track_terrain import DEFAULT_NODES
from .presets import as_soil, as_vehicle
from .models.transient import (OUTPUT_NAMES, STATE_NAMES, transient_function,
                               transient_outputs_function)
from .terrain import Plane


@dataclass(frozen=True)
class SimulationResult:
    """States (``x, y, yaw, u, v, omega``), the sprocket speed commands (``omega_sL, omega_sR``)
    and every diagnostic output of the model (``trackopt.models.transient.OUTPUTS``: forces, loads,
    slips, powers, accelerations) at the sample times ``t`` as numpy arrays (SI units).
    ``status`` is "ok" or "failed" (the arrays then stop at the last good sample)."""

    status: str
    message: str
    t: np.ndarray
    states: dict
    inputs: dict
    outputs: dict = field(repr=False)
    wall_time: float = 0.0

    def __getattr__(self, name):
        for key in ("states", "inputs", "outputs"):
            d = self.__dict__.get(key) or {}
            if name in d:
                return d[name]
        raise AttributeError(name)

    @property
    def speed(self) -> np.ndarray:
        """CG speed sqrt(u^2 + v^2), m/s."""
        return np.hypot(self.states["u"], self.states["v"])

    @property
    def side_slip(self) -> np.ndarray:
        """atan2(v, u), rad."""
        return np.arctan2(self.states["v"], self.states["u"])

    @property
    def radius(self) -> np.ndarray:
        """Instantaneous radius of the CG path V / omega, m (inf where omega = 0)."""
        om = self.states["omega"]
        with np.errstate(divide="ignore"):
            return np.where(np.abs(om) > 1e-12, self.speed / np.where(om == 0, 1.0, om), np.inf)

    @property
    def power(self) -> np.ndarray:
        """Total sprocket power, W."""
        return self.outputs["power_left"] + self.outputs["power_right"]

    def to_dict(self) -> dict:
        def lst(a):
            return [None if not math.isfinite(x) else float(x) for x in np.asarray(a, float)]
        return dict(status=self.status, message=self.message, t=lst(self.t),
                    states={k: lst(v) for k, v in self.states.items()},
                    inputs={k: lst(v) for k, v in self.inputs.items()},
                    outputs={k: lst(v) for k, v in self.outputs.items()})


def _input_table(inputs, t):
    if callable(inputs):
        table = np.array([np.asarray(inputs(float(tk)), dtype=float).ravel() for tk in t])
    else:
        table = np.asarray(inputs, dtype=float)
    if table.shape != (len(t), 2):
        raise ValueError(f"inputs must give 2 sprocket speeds (omega_sL, omega_sR, rad/s) per time "
                         f"sample: expected shape ({len(t)}, 2), got {table.shape}")
    if not np.all(np.isfinite(table)):
        raise ValueError("inputs contain non-finite sprocket speeds")
    return table


_INTEGRATORS: dict = {}


def _integrator(rhs, method, rtol, atol):
    key = (id(rhs), method, rtol, atol)
    f = _INTEGRATORS.get(key)
    if f is None:
        n = rhs.size1_in(0)
        x = ca.SX.sym("x", n)
        p = ca.SX.sym("p", 5)           # (uL0, uR0, uL1, uR1, h)
        tau = ca.SX.sym("tau")          # normalised time in [0, 1]
        u = ca.vertcat(p[0] + (p[2] - p[0]) * tau, p[1] + (p[3] - p[1]) * tau)
        ode = p[4] * rhs(x, u)
        opts = dict(reltol=rtol, abstol=atol) if method == "cvodes" else {}
        f = ca.integrator("transient_step", method, dict(x=x, p=p, t=tau, ode=ode), 0.0, 1.0, opts)
        if len(_INTEGRATORS) > 32:
            _INTEGRATORS.clear()
        _INTEGRATORS[key] = (f, rhs)
    else:
        f = f[0]
    return f


def simulate(vehicle, soil, terrain=None, inputs=None, t=None, *, x0=None, pressure=None,
             nodes=DEFAULT_NODES, reg=None, load_iterations=1, method="cvodes", rtol=1e-7,
             atol=1e-9) -> SimulationResult:
    """Simulate the transient model under sprocket-speed commands.

    Parameters
    ----------
    vehicle, soil : Vehicle, Soil
    terrain : a ``trackopt.terrain`` Terrain (default: flat ``Plane()``)
    inputs : array (len(t), 2) of sprocket speeds (omega_sL, omega_sR) in rad/s at the times ``t``
        (linear in between), or a callable ``f(t) -> (omega_sL, omega_sR)`` sampled at ``t``
    t : increasing sample times, s (the first is the initial time)
    x0 : initial state (x, y, yaw, u, v, omega) [m, m, rad, m/s, m/s, rad/s]; default: at the
        origin, yaw 0, driving straight at the initial mean rim speed
    pressure, nodes, reg, load_iterations : the model options of ``transient_function``
    method, rtol, atol : CasADi integrator plugin and its tolerances

    Returns a ``SimulationResult``.
    """
    terrain = Plane() if terrain is None else terrain
    vehicle, soil = as_vehicle(vehicle), as_soil(soil)
    if t is None or inputs is None:
        raise ValueError("simulate needs inputs (sprocket speeds, rad/s) and sample times t (s)")
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must hold at least 2 finite, strictly increasing times (s)")
    table = _input_table(inputs, t)
    r = vehicle.sprocket_radius
    if x0 is None:
        x0 = [0.0, 0.0, 0.0, 0.5 * r * (table[0, 0] + table[0, 1]), 0.0, 0.0]
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (6,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be 6 finite numbers {STATE_NAMES}, got {x0.tolist()}")
    rhs = transient_function(vehicle, soil, terrain, pressure=pressure, nodes=nodes, reg=reg,
                             load_iterations=load_iterations)
    fout = transient_outputs_function(vehicle, soil, terrain, pressure=pressure, nodes=nodes,
                                      reg=reg, load_iterations=load_iterations)
    step = _integrator(rhs, method, rtol, atol)
    start = time.perf_counter()
    X = np.zeros((t.size, 6))
    X[0] = x0
    status, message, n_ok = "ok", "integrated", t.size
    for k in range(t.size - 1):
        p = np.r_[table[k], table[k + 1], t[k + 1] - t[k]]
        try:
            xf = np.asarray(step(x0=X[k], p=p)["xf"]).ravel()
        except RuntimeError as exc:  # the integrator failed (e.g. a spin-out, a blow-up)
            status, n_ok = "failed", k + 1
            message = f"integrator failed at t = {t[k]:g} s: {str(exc).splitlines()[0][:160]}"
            break
        if not np.all(np.isfinite(xf)):
            status, n_ok = "failed", k + 1
            message = f"non-finite state after t = {t[k]:g} s"
            break
        X[k + 1] = xf
    wall = time.perf_counter() - start
    X, U, tt = X[:n_ok], table[:n_ok], t[:n_ok]
    outs = fout.map(n_ok)(X.T, U.T)
    outputs = {n: np.asarray(o, dtype=float).ravel() for n, o in zip(OUTPUT_NAMES, outs)}
    states = {n: X[:, i].copy() for i, n in enumerate(STATE_NAMES)}
    return SimulationResult(status=status, message=message, t=tt, states=states,
                            inputs=dict(omega_sL=U[:, 0].copy(), omega_sR=U[:, 1].copy()),
                            outputs=outputs, wall_time=wall)
