"""Hot-air planner (Das, Mukherjee & Cameron 2003): the paper's numbers with the tolerances
of docs/HOTAIR_PAPER_NOTES.md, solver cross-checks and the `hotair` command end to end."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from pipeline.hotair.linear import (
    LAMBDA6,
    N_DYN,
    build_linear_problem,
    burner_input_w,
    fly_linear,
    switch_times_from_mesh,
    wind_matrix_eigenvalues,
)
from pipeline.hotair.linearise import ScaledParams, fit_heat_fluxes, scale_params
from pipeline.hotair.model import NonlinearModel, fly_schedule
from pipeline.hotair.relaxation import _FiniteDifferences, solve_relaxation
from pipeline.hotair.shooting import solve_shooting, terminal_position
from tests.conftest import ROOT, run_main

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("hotair")

S0 = np.array([-2000.0, -3000.0, 13_000.0, 0.0, 250.0, 300.0, 40.0])
TARGET = (0.0, 0.0, 13_000.0)
EQ31 = ScaledParams(0.013469, 0.006851, -0.000599, 0.139032, -0.042376, 0.003931)
EQ32 = ScaledParams(0.025350, 0.009433, -0.000803, 0.146690, -0.040604, 0.003785)
EQ33 = np.array([-176.43, -357.43, 12977.46])
MODEL = NonlinearModel()
T = np.arange(0.0, 1001.0)


def problem(params, model=MODEL):
    return build_linear_problem(
        model,
        params,
        S0,
        TARGET,
        duration_s=1000.0,
        mesh_step_s=1.0,
        fuel_weight=1e-7,
        max_vertical_speed_m_s=4.0,
    )


@pytest.fixture(scope="module")
def run1():
    pr = problem(EQ31)
    return pr, solve_shooting(pr)


@pytest.fixture(scope="module")
def run2():
    pr = problem(EQ32)
    return pr, solve_shooting(pr)


def test_switching_value_eq23():
    assert round(problem(EQ31).lambda6_switch, 3) == -318.385


def test_published_run2_schedule_ends_at_eq33():
    final = fly_schedule(MODEL, S0, [85, 579, 626, 656], T, 1.0).states[-1, :3]
    assert abs(final[0] - EQ33[0]) < 50 and abs(final[1] - EQ33[1]) < 50
    assert abs(final[2] - EQ33[2]) < 20


def test_schedule_is_exactly_piecewise_constant():
    """Switching inside a step equals switching on a mesh node with a finer mesh."""
    a = fly_schedule(MODEL, S0, [85.5, 579.25], T, 1.0).states[-1]
    b = fly_schedule(MODEL, S0, [85.5, 579.25], np.arange(0.0, 1000.01, 0.25), 0.25).states[-1]
    assert np.allclose(a, b, atol=1e-3)


def test_closed_form_terminal_position_equals_the_stepped_linear_model():
    """Shooting's terminal position (arc integrals of Eq. 15 in closed form) equals the linear
    model stepped on the 1 s mesh with toggles inside steps: two computations of one thing."""
    pr = problem(EQ31)
    schedule = [84.3, 495.75, 610.2, 655.9]
    stepped = fly_linear(pr, schedule)[-1, :3]
    np.testing.assert_allclose(terminal_position(pr, schedule), stepped, rtol=0, atol=1e-6)
    assert np.ptp(stepped) > 1.0  # a real manoeuvre, not a zero vector


def test_run1_two_switches_and_refit_gives_eq32(run1):
    pr, sol = run1
    assert len(sol.switch_times_s) == 2 and sol.converged
    assert abs(sol.switch_times_s[0] - 97) < 15 and abs(sol.switch_times_s[1] - 498) < 15
    flight = fly_schedule(MODEL, S0, sol.switch_times_s, T, 1.0)
    refit = scale_params(MODEL, fit_heat_fluxes(MODEL, flight), float(MODEL.ambient(13e3)[1]))
    for k, v in EQ32.as_dict().items():
        assert getattr(refit, k) == pytest.approx(v, rel=0.03), k


def test_run2_switches_two_to_four_times(run2):
    _, sol = run2
    assert 2 <= len(sol.switch_times_s) <= 4
    assert abs(sol.switch_times_s[0] - 85) < 15


def test_costates_satisfy_terminal_condition(run2):
    pr, sol = run2
    assert np.allclose(sol.costates[-1, :3], sol.states[-1, :3])
    assert np.allclose(sol.costates[-1, 3:], 0.0)
    # the input is on exactly where lambda_6 is below the switching value (Eq. 22)
    lam = sol.costates[:-1, 5]
    on = fly_schedule(MODEL, S0, sol.switch_times_s, T, 1.0).burner_on[:-1]
    clear = np.abs(lam - pr.lambda6_switch) > 0.1
    assert np.array_equal(on[clear] > 0.5, lam[clear] < pr.lambda6_switch)


def test_relaxation_matches_shooting_and_solve_bvp(run1, run2):
    for pr, shoot in (run1, run2):
        relax = solve_relaxation(pr)
        assert relax.converged
        assert len(relax.switch_times_s) == len(shoot.switch_times_s)
        assert np.max(np.abs(relax.switch_times_s - shoot.switch_times_s)) < 1.0
        # solve_bvp refines its own mesh to its own (4th-order) tolerance from the relaxation
        # result; from the burner-off guess through all widths it agrees too, but takes ~50 s
        bvp = _solve_bvp(pr, np.concatenate([relax.states, relax.costates], axis=1))
        assert len(bvp) == len(shoot.switch_times_s)
        assert np.max(np.abs(bvp - shoot.switch_times_s)) < 1.0


def _solve_bvp(pr, guess):
    """scipy's collocation solver (own mesh refinement, 4th order) on the same BVP with the
    sharpest smoothed switch, started from ``guess`` (M, 12)."""
    jac = pr.system_matrix()
    c = np.concatenate([pr.forcing, np.zeros(N_DYN)])
    bvec = np.concatenate([pr.b[:N_DYN], np.zeros(N_DYN)])
    y = guess.T
    t = pr.t_s
    for frac in (1e-5,):
        width = frac * abs(pr.lambda6_switch)

        def fun(_t, yy, width=width):
            u, _ = burner_input_w(yy[LAMBDA6], pr, width)
            return jac @ yy + c[:, None] + bvec[:, None] * u

        def bc(ya, yb):
            return np.concatenate(
                [ya[:N_DYN] - pr.x0[:N_DYN], yb[N_DYN : N_DYN + 3] - yb[:3], yb[N_DYN + 3 :]]
            )

        sol = solve_bvp(fun, bc, t, y, tol=1e-6, max_nodes=200_000)
        assert sol.success, sol.message
        y = sol.sol(t)
    fine = np.linspace(0.0, pr.duration_s, 100_001)
    return switch_times_from_mesh(fine, sol.sol(fine)[LAMBDA6], pr.lambda6_switch)


def test_banded_and_dense_newton_agree():
    pr = build_linear_problem(
        MODEL,
        EQ32,
        S0,
        TARGET,
        duration_s=200.0,
        mesh_step_s=1.0,
        fuel_weight=1e-7,
        max_vertical_speed_m_s=4.0,
    )
    a = solve_relaxation(pr, linear_solver="banded")
    b = solve_relaxation(pr, linear_solver="dense")
    assert a.iterations == b.iterations
    assert np.allclose(a.costates, b.costates, rtol=1e-8, atol=1e-6)


def test_condensed_newton_step_equals_the_band_lu():
    """The Newton step by the two prefix-scanned recurrences is the banded LU's, at a smooth
    and at the sharpest switch; a strongly growing mode falls back to the band matrix."""
    pr = problem(EQ32)
    fd = _FiniteDifferences(pr)
    assert fd.condensable
    sol = solve_relaxation(pr, linear_solver="banded")
    y = np.concatenate([sol.states, sol.costates], axis=1)  # lambda_6 crosses the switch
    y += 1e-3 * np.abs(y).max(axis=0) * np.sin(np.arange(y.size).reshape(y.shape))
    for frac in (0.1, 1e-5):
        e, du = fd.residual(y, frac * abs(pr.lambda6_switch))
        assert np.abs(du).max() > 0
        band = fd.solve(du, -e, "banded")
        condensed = fd.solve(du, -e, "condensed")
        assert np.allclose(condensed, band, rtol=1e-9, atol=1e-9 * np.abs(band).max())
    growing = NonlinearModel(wind_gradient_1_s=((0.03, 0.0, 0.005), (0.004, 0.03, 0.003)))
    assert not _FiniteDifferences(problem(EQ32, growing)).condensable  # e^(0.024 x 1000) > 1e8


def test_wind_matrix_hurwitz():
    ev, ok = wind_matrix_eigenvalues(MODEL)
    assert ok and np.allclose(ev, -0.0008, atol=1e-6)
    unstable = NonlinearModel(wind_gradient_1_s=((0.001, 0.0, 0.0), (0.0, -0.001, 0.0)))
    assert not wind_matrix_eigenvalues(unstable)[1]


@pytest.mark.slow
def test_hotair_command_end_to_end(tmp_path):
    res = run_main(
        "hotair", "--config", str(ROOT / "configs" / "das2003.toml"), "--out", str(tmp_path)
    )
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp_path / "hotair.json").read_text())
    assert round(out["lambda6_switch"], 3) == -318.385
    final = np.array(out["final_xyz_m"])
    assert abs(final[2] - 13_000) < 130  # 1 %
    assert np.all(np.abs(final[:2] - EQ33[:2]) < 500)
    assert out["terminal_miss_m"] < 0.1 * out["initial_miss_m"]
    assert out["hurwitz"] is True and out["converged"] is True
    assert out["iterations"] == len(out["runs"]) >= 2
    assert len(out["runs"][0]["switch_times_s"]) == 2
    assert set(out["runs"][0]["params"]) == {"a1", "b1", "c1", "a2", "b2", "c2"}
    assert out["runtime_s"] < 30
    import xarray as xr

    with xr.open_dataset(tmp_path / "hotair.nc") as ds:
        assert ds["costate"].shape == (len(out["runs"]), 1001, 6)
        assert ds["z_m"].attrs["units"] == "m"
    assert (tmp_path / "recordings" / "hotair.rrd").stat().st_size > 10_000

    res = run_main(
        "hotair",
        "--config",
        str(ROOT / "configs" / "das2003.toml"),
        "--out",
        str(tmp_path),
        "--schedule",
        "85,579,626,656",
    )
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp_path / "hotair.json").read_text())
    assert out["schedule_s"] == [85, 579, 626, 656]
    assert np.all(np.abs(np.array(out["final_xyz_m"]) - EQ33) < [50, 50, 20])


def test_hotair_bad_config_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (ROOT / "configs" / "das2003.toml")
        .read_text()
        .replace("drift_ratio = 0.8", "drift_rattio = 0.8")
    )
    res = run_main("hotair", "--config", str(bad))
    assert res.returncode == 2
    assert "balloon.drift_rattio" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    res = run_main(
        "hotair",
        "--config",
        str(ROOT / "configs" / "das2003.toml"),
        "--out",
        str(tmp_path),
        "--schedule",
        "600,85",
    )
    assert res.returncode == 2 and "--schedule" in res.stderr
