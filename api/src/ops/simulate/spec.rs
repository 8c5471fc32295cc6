//! A simulation request's spec: every field checked, errors named as the request names them
//! (the open loop's winches and loads, or the closed loop's trajectory, control and
//! disturbances).

use super::*;

/// The smallest feed error budget, mm (a micrometre; the contract's minimum).
pub const MIN_BUDGET_MM: f64 = 1e-3;

/// The spec of a request, every field checked (errors name it as the request does).
pub(super) fn spec_of(req: &SimulateRequest) -> Result<SimulationSpec, ApiError> {
    if req.cable_model == CableModel::QuasiStatic {
        for (name, given) in [
            ("segments", req.segments.is_some()),
            ("damping", req.damping.is_some()),
        ] {
            if given {
                return Err(SolverError::invalid(
                    name,
                    "is for cable_model \"dynamic\" (the quasi-static model's cables have no \
                     segments and no damping)",
                )
                .into());
            }
        }
    }
    if req.output_step_s > DURATION_MAX_S {
        return Err(SolverError::invalid(
            "output_step_s",
            format!(
                "at most {DURATION_MAX_S} s (the longest run), got {}",
                req.output_step_s
            ),
        )
        .into());
    }
    let mut spec = SimulationSpec::new(req.duration_s, req.output_step_s);
    if req.cable_model == CableModel::QuasiStatic {
        spec.model = PlantModel::QuasiStatic;
        // No damping of either kind: an explicit integrator, no cable states.
        spec.damping_ratio = 0.0;
        spec.rho_inf = 1.0;
    }
    if let Some(p) = &req.initial_pose {
        spec.initial_pose = Some(p.to_pose().map_err(|e| e.under("initial_pose"))?);
    }
    if let Some(w) = &req.winches {
        series_times(&w.t_s, "winches")?;
        for (k, row) in w.unstretched_lengths_m.iter().enumerate() {
            for (i, l) in row.iter().enumerate() {
                if !(*l > 0.0 && *l <= crate::ops::MAX_LENGTH_M) {
                    return Err(SolverError::invalid(
                        FieldPath::new("winches")
                            .key("unstretched_lengths_m")
                            .at(k)
                            .at(i),
                        format!("must be in (0, {}] m, got {l}", crate::ops::MAX_LENGTH_M),
                    )
                    .into());
                }
            }
        }
        spec.winches = Some(WinchSchedule {
            t_s: w.t_s.clone(),
            lengths_m: w.unstretched_lengths_m.clone(),
        });
    }
    if let Some(l) = &req.loads {
        series_times(&l.t_s, "loads")?;
        let series = |v: &Option<Vec<[f64; 3]>>| -> Vec<Vector3<f64>> {
            match v {
                Some(v) => v.iter().map(|a| Vector3::new(a[0], a[1], a[2])).collect(),
                None => vec![Vector3::zeros(); l.t_s.len()],
            }
        };
        spec.loads = Some(LoadSeries {
            t_s: l.t_s.clone(),
            force_n: series(&l.force_n),
            moment_n_m: series(&l.moment_n_m),
        });
    }
    if spec.model == PlantModel::Dynamic {
        let damping = req.damping.unwrap_or_default();
        spec.damping_ratio = damping.structural_ratio;
        spec.rho_inf = damping.numerical_rho_inf;
    }
    if let Some(s) = req.segments {
        spec.segments = s.to_segments(&FieldPath::new("segments"))?;
    }
    let step = req.step.unwrap_or_default();
    let at = |name: &'static str| FieldPath::new("step").key(name);
    if !(step.max_step_s > 0.0 && step.max_step_s <= 1.0) {
        return Err(SolverError::invalid(
            at("max_step_s"),
            format!("must be > 0 and at most 1 s, got {}", step.max_step_s),
        )
        .into());
    }
    for (name, x) in [
        ("position_tolerance_m", step.position_tolerance_m),
        ("rotation_tolerance_rad", step.rotation_tolerance_rad),
    ] {
        if !(1e-9..=1.0).contains(&x) {
            return Err(
                SolverError::invalid(at(name), format!("must be from 1e-9 to 1, got {x}")).into(),
            );
        }
    }
    spec.max_step_s = step.max_step_s;
    spec.tolerance = Tolerance {
        position_m: step.position_tolerance_m,
        rotation_rad: step.rotation_tolerance_rad,
    };
    spec.curves = req.curves;
    spec.commanded = req.commanded;
    Ok(spec)
}

/// The closed loop of a request with a `trajectory` (`None` without one); its fields checked
/// (errors name them as the request does).
pub(super) fn closed_loop_of(
    req: &SimulateRequest,
    sys: &System,
    sim: &SimulationSpec,
) -> Result<Option<ClosedLoopSpec>, ApiError> {
    let Some(traj) = &req.trajectory else {
        for (present, name) in [
            (req.control.is_some(), "control"),
            (req.disturbances.is_some(), "disturbances"),
            (req.budget.is_some(), "budget"),
        ] {
            if present {
                return Err(SolverError::invalid(
                    name,
                    "belongs to a closed loop: give a trajectory (instead of winches)",
                )
                .into());
            }
        }
        return Ok(None);
    };
    if req.winches.is_some() {
        return Err(SolverError::invalid(
            "winches",
            "give either winches (open loop) or a trajectory (closed loop), not both",
        )
        .into());
    }
    if req.initial_pose.is_some() {
        return Err(SolverError::invalid(
            "initial_pose",
            "a closed loop starts in its trajectory's first pose: leave initial_pose out",
        )
        .into());
    }
    // Its errors name `trajectory.…` as the request does.
    let trajectory = traj.to_trajectory(sys)?;
    let mut control = ControlSpec::default();
    if let Some(c) = &req.control {
        control.mode = match c.mode {
            ControlModeJson::Feedforward => ControlMode::Feedforward,
            ControlModeJson::Feedback => ControlMode::Feedback,
        };
        control.rate_hz = c.rate_hz;
        control.max_correction_m = c.max_correction_m;
        if let Some(g) = c.gains {
            control.gains = Gains {
                proportional: g.proportional,
                damping_ratio: g.damping_ratio,
                integral_ratio: g.integral_ratio,
                tension_gain: g.tension_gain,
            };
        }
        if let Some(w) = c.winch {
            control.servo = Servo {
                bandwidth_hz: w.bandwidth_hz,
                max_speed_m_s: w.max_speed_m_s,
                max_acceleration_m_s2: w.max_acceleration_m_s2,
                encoder_resolution_m: w.encoder_resolution_m,
            };
        }
    }
    let mut wind = None;
    if let Some(d) = &req.disturbances {
        // The seeds are int64 in the contract (JSON Schema's integers): a larger u64 is refused.
        for (what, seed) in [
            ("wind", d.wind.map(|w| w.seed)),
            ("measurement", d.measurement.map(|m| m.seed)),
        ] {
            if let Some(seed) = seed.filter(|s| *s > i64::MAX as u64) {
                return Err(SolverError::invalid(
                    FieldPath::new("disturbances").key(what).key("seed"),
                    format!("must be from 0 to {}, got {seed}", i64::MAX),
                )
                .into());
            }
        }
        if let Some(m) = d.measurement {
            control.measurement = Measurement {
                rate_hz: m.rate_hz,
                noise_m: m.noise_mm / 1e3,
                latency_s: m.latency_s,
                seed: m.seed,
            };
        }
        wind = d.wind.map(|w| Wind {
            mean_speed_m_s: w.mean_speed_m_s,
            direction_deg: w.direction_deg,
            turbulence_intensity: w.turbulence_intensity,
            seed: w.seed,
        });
    }
    let budget_mm = req.budget.map_or(100.0, |b| b.feed_error_mm);
    // Checked in mm, as sent: a tiny budget must not underflow to 0 m and be refused as 0.
    if !(MIN_BUDGET_MM..=1e6).contains(&budget_mm) {
        return Err(SolverError::invalid(
            FieldPath::new("budget").key("feed_error_mm"),
            format!(
                "must be from {MIN_BUDGET_MM} to 1e6 mm, got {}",
                crate::encode::Num(budget_mm)
            ),
        )
        .into());
    }
    let budget_m = budget_mm / 1e3;
    let spec = ClosedLoopSpec {
        trajectory,
        control,
        wind,
        budget_m,
        sim: sim.clone(),
    };
    // The rates first (the update count below divides by nothing they have not passed).
    spec.validate()?;
    let updates = sim.duration_s * spec.control.rate_hz;
    if updates > MAX_CONTROL_UPDATES as f64 {
        return Err(ApiError::Other {
            code: ErrorCode::TooManySamples,
            field: Some("control.rate_hz".into()),
            message: format!(
                "the loop would make {updates:.0} controller updates (duration_s × rate_hz);                  at most {MAX_CONTROL_UPDATES} per run"
            ),
        });
    }
    Ok(Some(spec))
}

/// A winch or load series' instants within [0, [`MAX_SERIES_T_S`]] (their order is the
/// solver's to check).
fn series_times(t: &[f64], what: &'static str) -> Result<(), ApiError> {
    for (k, x) in t.iter().enumerate() {
        if !(0.0..=MAX_SERIES_T_S).contains(x) {
            return Err(SolverError::invalid(
                FieldPath::new(what).key("t_s").at(k),
                format!("must be from 0 to {MAX_SERIES_T_S:e} s, got {x}"),
            )
            .into());
        }
    }
    Ok(())
}
