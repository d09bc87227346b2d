"""The example scripts run headless, write their figures and print comparisons that hold."""

import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"

CASES = {
    "milicevic2023_figs.py": ["milicevic2023_fig7_inner_track.png", "milicevic2023_fig8_outer_track.png",
                              "milicevic2023_fig9_20deg_vs_fmax.png", "milicevic2023_fig10_vs_radius.png"],
    "almilli2007_figs.py": ["almilli2007_fig6_mu_t.png", "almilli2007_fig7_thrusts.png"],
    "ijert2016_budget.py": ["ijert2016_budget.png"],
}


_RUNS = {}


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Run each script once per test module (--quick, into its own tmp dir): (process, dir)."""
    def get(script):
        if script not in _RUNS:
            out = tmp_path_factory.mktemp(script.replace(".py", ""))
            env = dict(os.environ, MPLBACKEND="Agg")
            p = subprocess.run([sys.executable, str(EXAMPLES / script), "--out", str(out), "--quick"],
                               capture_output=True, text=True, env=env, timeout=300)
            _RUNS[script] = (p, out)
        return _RUNS[script]
    return get


@pytest.mark.parametrize("script", [pytest.param(s, marks=pytest.mark.slow) if s.startswith("almilli")
                                    else s for s in sorted(CASES)])
def test_example_writes_its_figures_and_its_claims_hold(script, ran):
    p, tmp_path = ran(script)
    assert p.returncode == 0, p.stdout + p.stderr
    for name in CASES[script]:
        f = tmp_path / name
        assert f.is_file() and f.stat().st_size > 10_000, name
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = [ln for ln in p.stdout.splitlines() if "holds" in ln or "| yes" in ln or " yes (" in ln]
    assert lines, p.stdout
    assert "NO" not in p.stdout.replace("NOT", "")
    assert "nan" not in p.stdout.lower()
    assert "Traceback" not in p.stderr


def test_milicevic_prints_the_30_degree_braking_range(ran):
    out = ran("milicevic2023_figs.py")[0].stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("alpha = 30 deg: both tracks brake"))
    ours = line.split("|")[2]
    a, b = (float(t) for t in ours.strip().strip("[]").split(","))
    assert abs(a - 100) <= 15 and abs(b - 250) <= 15       # Milićević & Blagojević (2023), §6: about [100, 250] deg


def test_almilli_prints_fmax_like_the_paper(ran):
    out = ran("almilli2007_figs.py")[0].stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("Fmax per track"))
    value = float(line.split("trackopt")[1].split("kN")[0])
    assert value == pytest.approx(48.6, abs=0.05)            # Al-Milli et al. (2007), Fig. 7: ~48.6 kN


def test_ijert2016_prints_the_total_force(ran):
    out = ran("ijert2016_budget.py")[0].stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("total tractive force") and " N " in ln)
    ours, paper = (float(t) for t in line.split()[4:6])
    assert paper == 15.4595 and ours == pytest.approx(15.46, abs=0.005)


def test_api_tour_runs_and_its_traverse_is_optimal(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(EXAMPLES / "api_tour.py"), "--out", str(tmp_path), "--quick"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "status: optimal" in p.stdout and "nan" not in p.stdout.lower()
    for name in ("api_tour_forces.png", "api_tour_traverse.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_dem_route_example_plans_solves_and_draws(tmp_path):
    pytest.importorskip("ompl")
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(EXAMPLES / "dem_route.py"), "--out", str(tmp_path), "--quick"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "lattice" in p.stdout and " optimal " in p.stdout and "nan" not in p.stdout.lower()
    assert (tmp_path / "dem_route.png").stat().st_size > 10_000
