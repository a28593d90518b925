"""`balloon-pipeline hotair`: the hot-air optimal trajectory planner (DESIGN 6).

Plans with the refinement loop (Das et al. 2003 Sec. IV.B) and writes OUT/hotair.json,
OUT/hotair.nc and OUT/recordings/hotair.rrd; with ``schedule`` it flies that burner
schedule through the nonlinear model and writes only the end point to OUT/hotair.json.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pipeline.errors import InputError
from pipeline.hotair.config import HotAirConfig, load_hotair_config
from pipeline.hotair.linear import wind_matrix_eigenvalues
from pipeline.hotair.linearise import ScaledParams
from pipeline.hotair.model import STATE_NAMES, NonlinearModel, fly_schedule
from pipeline.hotair.refine import Plan, PlannerSettings, plan_trajectory
from pipeline.io.atomic import write_json_atomic, write_netcdf_arrays_atomic
from pipeline.outputs import product_attrs
from pipeline.report import Reporter

PARAM_NAMES = ("a1", "b1", "c1", "a2", "b2", "c2")


def model_from_config(cfg: HotAirConfig) -> NonlinearModel:
    """The nonlinear model's values from the config; the wind origin is the initial position."""
    b, i, w = cfg.balloon, cfg.initial, cfg.wind
    return NonlinearModel(
        gas_mass_kg=b.gas_mass_kg,
        film_mass_kg=b.film_mass_kg,
        payload_mass_kg=b.payload_mass_kg,
        drag_coefficient=b.drag_coefficient,
        virtual_mass_coefficient=b.virtual_mass_coefficient,
        burner_power_w=b.burner_power_w,
        fuel_rate_kg_s=b.fuel_rate_kg_s,
        drift_ratio=b.drift_ratio,
        wind_u0_m_s=w.u0_m_s,
        wind_v0_m_s=w.v0_m_s,
        wind_gradient_1_s=(tuple(w.gradient_u_1_s), tuple(w.gradient_v_1_s)),
        wind_origin_m=(i.x_m, i.y_m, i.z_m),
        film=cfg.film,
    )


def initial_state(cfg: HotAirConfig) -> np.ndarray:
    """Nonlinear initial state (STATE_NAMES order) from the config."""
    i = cfg.initial
    return np.array(
        [
            i.x_m,
            i.y_m,
            i.z_m,
            i.z_dot_m_s,
            i.film_temperature_k,
            i.gas_temperature_k,
            cfg.balloon.fuel_mass_kg,
        ]
    )


def settings_from_config(cfg: HotAirConfig) -> PlannerSettings:
    p = cfg.planner
    return PlannerSettings(
        duration_s=p.duration_s,
        mesh_step_s=p.mesh_step_s,
        fuel_weight=p.fuel_weight,
        max_vertical_speed_m_s=p.max_vertical_speed_m_s,
        solver=p.solver,
        max_iterations=p.max_iterations,
        match_tolerance_m=p.match_tolerance_m,
        repeat_tolerance_s=p.repeat_tolerance_s,
        hover_duration_s=p.hover_duration_s,
        simulation_step_s=p.simulation_step_s,
    )


def mesh_s(cfg: HotAirConfig) -> np.ndarray:
    n = int(round(cfg.planner.duration_s / cfg.planner.mesh_step_s))
    return np.linspace(0.0, cfg.planner.duration_s, n + 1)


def fly_given_schedule(cfg: HotAirConfig, schedule_s) -> np.ndarray:
    """Final (x, y, z) [m] of the nonlinear model flying ``schedule_s`` (toggles, starting off)."""
    tog = np.asarray(schedule_s, dtype=np.float64)
    dur = cfg.planner.duration_s
    if (
        np.any(~np.isfinite(tog))
        or np.any(tog < 0)
        or np.any(tog > dur)
        or np.any(np.diff(tog) <= 0)
    ):
        raise InputError(
            f"--schedule: expected increasing switching times in [0, {dur:g}] s "
            f"(planner.duration_s), got {list(tog)}"
        )
    flight = fly_schedule(
        model_from_config(cfg), initial_state(cfg), tog, mesh_s(cfg), cfg.planner.simulation_step_s
    )
    return flight.states[-1, :3]


def summary_json(plan: Plan, eigenvalues, hurwitz: bool, runtime_s: float) -> dict:
    """hotair.json (DESIGN 6 contract, plus diagnostics)."""
    runs = []
    for r in plan.runs:
        runs.append(
            {
                "params": r.params.as_dict(),
                "switch_times_s": [float(t) for t in r.solution.switch_times_s],
                "linear_final_xyz_m": [float(v) for v in r.solution.final_xyz_m(r.problem)],
                "nonlinear_final_xyz_m": [float(v) for v in r.flight.states[-1, :3]],
                "z_mismatch_m": r.z_mismatch_m,
                "solver": r.solution.method,
                "solver_iterations": r.solution.iterations,
                "solver_converged": r.solution.converged,
                "fit_rms_w": None if r.fit is None else [r.fit.rms_film_w, r.fit.rms_gas_w],
            }
        )
    last = plan.runs[-1]
    final = last.flight.states[-1, :3]
    return {
        "lambda6_switch": float(last.problem.lambda6_switch),
        "runs": runs,
        "final_xyz_m": [float(v) for v in final],
        "terminal_miss_m": float(np.linalg.norm(final - last.problem.target_xyz_m)),
        "initial_miss_m": float(np.linalg.norm(last.problem.x0[:3])),
        "wind_matrix_eigenvalues": [[float(e.real), float(e.imag)] for e in eigenvalues],
        "hurwitz": hurwitz,
        "iterations": len(plan.runs),
        "converged": plan.converged,
        "stop_reason": plan.stop_reason,
        "fuel_used_kg": float(last.flight.states[0, -1] - last.flight.states[-1, -1]),
        "runtime_s": runtime_s,
    }


def plan_netcdf(plan: Plan, cfg: HotAirConfig) -> tuple[dict, dict]:
    """hotair.nc: nonlinear and linear states, input and costates of every run on the mesh.

    Returns (variables: name -> (dims, values, attributes), global attributes).
    """
    t = plan.runs[0].problem.t_s
    nl = np.stack([r.flight.states for r in plan.runs])
    lin = np.stack([r.solution.states for r in plan.runs])
    lam = np.stack([r.solution.costates for r in plan.runs])
    eta = cfg.balloon.burner_power_w
    u = np.stack([r.flight.burner_on * eta for r in plan.runs])
    n_sw = max(len(r.solution.switch_times_s) for r in plan.runs)
    sw = np.full((len(plan.runs), max(n_sw, 1)), np.nan)
    for k, r in enumerate(plan.runs):
        sw[k, : len(r.solution.switch_times_s)] = r.solution.switch_times_s
    tgt = plan.runs[0].problem.target_xyz_m
    dims = ("run", "time")
    units = {
        "x_m": "m",
        "y_m": "m",
        "z_m": "m",
        "z_dot_m_s": "m s-1",
        "film_temperature_k": "K",
        "gas_temperature_k": "K",
        "fuel_kg": "kg",
    }
    data: dict[str, tuple[tuple[str, ...], np.ndarray, dict[str, str]]] = {
        name: (
            dims,
            nl[..., j],
            {"units": units[name], "long_name": f"{name} (nonlinear model, Eqs. 1-9)"},
        )
        for j, name in enumerate(STATE_NAMES)
    }
    lin_names = [
        ("linear_x_m", "m", tgt[0]),
        ("linear_y_m", "m", tgt[1]),
        ("linear_z_m", "m", tgt[2]),
        ("linear_z_dot_m_s", "m s-1", 0.0),
        ("linear_film_temperature_k", "K", 0.0),
        ("linear_volume_m3", "m3", 0.0),
    ]
    for j, (name, unit, offset) in enumerate(lin_names):
        data[name] = (
            dims,
            lin[..., j] + offset,
            {"units": unit, "long_name": f"{name} (linear model, Eq. 15)"},
        )
    data["costate"] = (
        ("run", "time", "costate_index"),
        lam,
        {"units": "1", "long_name": "costates lambda_1..6 (Eqs. 21, 24)"},
    )
    data["heat_input_w"] = (
        dims,
        u,
        {"units": "W", "long_name": "burner heat input u per mesh interval (Eq. 22)"},
    )
    data["switch_times_s"] = (
        ("run", "switch"),
        sw,
        {"units": "s", "long_name": "burner switching instants"},
    )
    data["params"] = (
        ("run", "param"),
        np.array([[getattr(r.params, k) for k in PARAM_NAMES] for r in plan.runs]),
        {"long_name": "scaled heat-flux parameters (Eq. 18)"},
    )
    coords = {
        "time": (("time",), t, {"units": "s", "long_name": "time since start"}),
        "run": (("run",), np.arange(1, len(plan.runs) + 1), {}),
        "costate_index": (("costate_index",), np.arange(1, 7), {}),
        "param": (("param",), np.array(PARAM_NAMES), {}),
    }
    return (
        coords | data,
        product_attrs(
            cfg,
            title="hot-air balloon optimal trajectory plan",
            history=f"written by balloon-pipeline hotair from {cfg.path.name}",
            source="balloon-pipeline hotair (Das, Mukherjee & Cameron 2003)",
            lambda6_switch=float(plan.runs[-1].problem.lambda6_switch),
        ),
    )


def run(config_path, rep: Reporter, out=None, schedule=None) -> list[Path]:
    """Plan (or fly ``schedule``) and write the outputs; return the paths written."""
    t0 = time.perf_counter()
    cfg = load_hotair_config(config_path)
    out_dir = Path(out).resolve() if out is not None else cfg.out_dir
    if schedule is not None:
        final = fly_given_schedule(cfg, schedule)
        path = write_json_atomic(
            out_dir / "hotair.json",
            {"schedule_s": [float(t) for t in schedule], "final_xyz_m": [float(v) for v in final]},
        )
        rep.result(
            f"schedule {list(schedule)} ends at x {final[0]:.2f} m, y {final[1]:.2f} m, "
            f"z {final[2]:.2f} m"
        )
        rep.wrote(path)
        return [path]
    model = model_from_config(cfg)
    ev, hurwitz = wind_matrix_eigenvalues(model)
    if not hurwitz:
        rep.warn(
            f"{cfg.path}: wind-field matrix of Eq. (35) has eigenvalues {list(ev)} with "
            "non-negative real part: linear and nonlinear x, y may diverge"
        )
    p = cfg.planner
    initial = (
        None
        if p.initial_params is None
        else ScaledParams(**{k: getattr(p.initial_params, k) for k in PARAM_NAMES})
    )
    plan = plan_trajectory(
        model,
        initial_state(cfg),
        (cfg.target.x_m, cfg.target.y_m, cfg.target.z_m),
        settings_from_config(cfg),
        initial,
    )
    if not plan.converged:
        rep.warn(
            f"refinement loop did not converge in {len(plan.runs)} runs "
            f"(last z mismatch {plan.runs[-1].z_mismatch_m:.0f} m)"
        )
    for k, r in enumerate(plan.runs, 1):
        rep.detail(
            f"run {k}: switches {np.round(r.solution.switch_times_s, 1).tolist()} s, "
            f"z mismatch {r.z_mismatch_m:.0f} m, {r.solution.iterations} iterations"
        )
    from pipeline.recording.hotair import write_hotair_recording

    rec_path = write_hotair_recording(out_dir / "recordings" / "hotair.rrd", plan)
    nc_path = write_netcdf_arrays_atomic(out_dir / "hotair.nc", *plan_netcdf(plan, cfg))
    summary = summary_json(plan, ev, hurwitz, 0.0)
    summary["runtime_s"] = time.perf_counter() - t0
    json_path = write_json_atomic(out_dir / "hotair.json", summary)
    f = summary["final_xyz_m"]
    rep.result(
        f"hotair: {len(plan.runs)} runs ({plan.stop_reason}), switches "
        f"{np.round(plan.runs[-1].solution.switch_times_s, 1).tolist()} s, final "
        f"x {f[0]:.1f} m, y {f[1]:.1f} m, z {f[2]:.1f} m, {summary['runtime_s']:.1f} s"
    )
    for path in (json_path, nc_path, rec_path):
        rep.wrote(path)
    return [json_path, nc_path, rec_path]
