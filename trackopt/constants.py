"""Physical constants and numerical tolerances used across trackopt (one place, as TOPP-RA does)."""

#: Gravitational acceleration, m/s^2. The source papers all use 9.81 (the budget of IJERT (2016)
#: is 4 kg * 9.81 = 39.24 N), so we do too, to reproduce their printed numbers.
GRAVITY = 9.81

#: Density of air at sea level, 15 degC, kg/m^3.
AIR_DENSITY = 1.225

#: Curvature below which a path counts as straight for the lateral-resistance regularisation,
#: 1/m (a 10 km radius). See trackopt.models.steady_state for what it smooths and why.
CURVATURE_EPS = 1e-4

#: Width of the smooth corner where the turn centre leaves the contact patch (|q| = mu cos(alpha)),
#: dimensionless, on the ratio q / (mu cos(alpha)).
PIVOT_EPS = 1e-2

#: Width of the smooth positive part that keeps a track's normal load positive inside power laws,
#: as a fraction of the vehicle weight.
LOAD_EPS = 1e-6

#: Track ground speed below which the sign of a track's motion is smoothed, m/s.
SPEED_EPS = 1e-3

#: Width of the smooth |.| in the traversability margins, as a fraction of the vehicle weight.
MARGIN_EPS = 1e-6
