"""Refinement loop of Das et al. (2003) Sec. IV.B, steps 1-4.

1. First heat-flux parameters (Eq. 18) from a hover manoeuvre near the initial altitude
   (or given ones, e.g. the paper's Eq. 31).
2. Solve the linear optimal-control problem (relaxation or shooting) -> switching sequence.
3. Fly that sequence through the nonlinear model; compare the altitudes.
4. If they differ, refit Eq. (14) on the nonlinear flight and go back to 2.

Criterion (converged when either holds): (a) "matched", max_t |z_linear(t) - z_nonlinear(t)|
below ``match_tolerance_m``; (b) "settled", the switching instants repeat the previous
run's within ``repeat_tolerance_s`` (a fixed point of the refit: more runs would change
nothing; in the Sec. V case the no-intercept fit of Eq. 14 leaves a ~100 m floor on (a) in
the last 200 s of descent, also with the paper's own Eq. 32 and schedule). The loop stops
unconverged after ``max_iterations`` runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.hotair.linear import BVPSolution, LinearProblem, build_linear_problem
from pipeline.hotair.linearise import RawFluxFit, ScaledParams, fit_heat_fluxes, scale_params
from pipeline.hotair.model import Flight, NonlinearModel, Z, fly_hover, fly_schedule

SOLVERS: dict[str, str] = {
    "relaxation": "pipeline.hotair.relaxation:solve_relaxation",
    "shooting": "pipeline.hotair.shooting:solve_shooting",
}
"""Solver name -> module:function, imported when chosen (shooting needs scipy.optimize)."""


def boundary_value_solver(name: str) -> Callable[[LinearProblem], BVPSolution]:
    """The linear problem's solver called ``name`` in SOLVERS."""
    module, function = SOLVERS[name].split(":")
    return getattr(importlib.import_module(module), function)


@dataclass(frozen=True)
class PlannerSettings:
    """Values of the planner (from the config's [planner] table)."""

    duration_s: float = 1000.0
    mesh_step_s: float = 1.0
    fuel_weight: float = 1e-7
    max_vertical_speed_m_s: float = 4.0
    solver: str = "relaxation"
    max_iterations: int = 8
    match_tolerance_m: float = 50.0
    repeat_tolerance_s: float = 2.0
    hover_duration_s: float = 1000.0
    simulation_step_s: float = 1.0


@dataclass(frozen=True)
class Run:
    """One pass of steps 2-3: parameters, linear solution and the nonlinear flight."""

    params: ScaledParams
    fit: RawFluxFit | None
    """The Eq. (14) fit the parameters came from (None when given)."""
    problem: LinearProblem
    solution: BVPSolution
    flight: Flight
    z_mismatch_m: float
    """max over the mesh of |z_linear - z_nonlinear| [m]."""


@dataclass(frozen=True)
class Plan:
    hover: Flight | None
    runs: tuple[Run, ...]
    converged: bool
    stop_reason: str
    """"matched", "settled" or "max_iterations"."""


def hover_fit(
    model: NonlinearModel, state0, settings: PlannerSettings
) -> tuple[Flight, RawFluxFit]:
    """Step 1: hover at the initial altitude (burner decided each mesh step) and fit Eq. (14)."""
    s0 = np.asarray(state0, dtype=np.float64)
    n = int(round(settings.hover_duration_s / settings.mesh_step_s))
    t = np.linspace(0.0, n * settings.mesh_step_s, n + 1)
    flight = fly_hover(model, s0, s0[Z], t, settings.simulation_step_s)
    return flight, fit_heat_fluxes(model, flight)


def plan_trajectory(
    model: NonlinearModel,
    state0,
    target_xyz_m,
    settings: PlannerSettings,
    initial_params: ScaledParams | None = None,
) -> Plan:
    """Steps 1-4 of Sec. IV.B; returns every run (the last one is the plan)."""
    s0 = np.asarray(state0, dtype=np.float64)
    p_ref = float(model.ambient(s0[Z])[1])
    hover = None
    fit = None
    params = initial_params
    if params is None:
        hover, fit = hover_fit(model, s0, settings)
        params = scale_params(model, fit, p_ref)
    solve = boundary_value_solver(settings.solver)
    runs: list[Run] = []
    for _ in range(settings.max_iterations):
        problem = build_linear_problem(
            model,
            params,
            s0,
            target_xyz_m,
            duration_s=settings.duration_s,
            mesh_step_s=settings.mesh_step_s,
            fuel_weight=settings.fuel_weight,
            max_vertical_speed_m_s=settings.max_vertical_speed_m_s,
        )
        sol = solve(problem)
        flight = fly_schedule(
            model, s0, sol.switch_times_s, problem.t_s, settings.simulation_step_s
        )
        z_lin = sol.states[:, 2] + problem.target_xyz_m[2]
        mismatch = float(np.max(np.abs(z_lin - flight.states[:, Z])))
        runs.append(
            Run(
                params=params,
                fit=fit,
                problem=problem,
                solution=sol,
                flight=flight,
                z_mismatch_m=mismatch,
            )
        )
        if mismatch < settings.match_tolerance_m:
            return Plan(hover=hover, runs=tuple(runs), converged=True, stop_reason="matched")
        if len(runs) > 1 and _same_switches(
            runs[-2].solution.switch_times_s, sol.switch_times_s, settings.repeat_tolerance_s
        ):
            return Plan(hover=hover, runs=tuple(runs), converged=True, stop_reason="settled")
        fit = fit_heat_fluxes(model, flight)
        params = scale_params(model, fit, p_ref)
    return Plan(hover=hover, runs=tuple(runs), converged=False, stop_reason="max_iterations")


def _same_switches(a, b, tol_s: float) -> bool:
    return len(a) == len(b) and bool(np.all(np.abs(np.asarray(a) - np.asarray(b)) <= tol_s))
