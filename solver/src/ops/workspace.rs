//! The workspace map: the inverse problem solved on a grid over a reflector's focal cap
//! (source azimuth × zenith angle, the cabin tilted toward the source as when tracking), with
//! each point's verdicts, tension margin, clearance and lowest natural frequency.

use crate::error::{Result, SolverError};
use crate::mechanics::inverse::InverseSolver;
use crate::system::{Motion, System};

/// Most grid points one map may have (a 0.5° × 0.5° grid of a 40° cap is ≈ 58 000).
pub const MAX_POINTS: usize = 1_000_000;

/// One grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspacePoint {
    /// Source azimuth, from north through east, deg.
    pub azimuth_deg: f64,
    /// Source zenith angle, deg.
    pub zenith_deg: f64,
    /// An equilibrium with no verdict broken (tension limits, clearance, stability).
    pub feasible: bool,
    /// Smallest distance of any cable's tension (its smallest along the cable, and its largest)
    /// to its limits (to zero tension without limits), N, and that cable (0-based); `None`
    /// without a solution.
    pub margin: Option<(f64, usize)>,
    /// Smallest gap of any cable or the cabin to the reflector or ground, m.
    pub clearance_m: Option<f64>,
    /// Lowest natural frequency, Hz (`None` where the equilibrium is not stable).
    pub min_frequency_hz: Option<f64>,
    /// Why there is no solution, if none.
    pub error: Option<SolverError>,
}

/// The map.
#[derive(Debug, Clone, PartialEq)]
pub struct Workspace {
    /// Azimuth step, deg.
    pub azimuth_step_deg: f64,
    /// Zenith step, deg.
    pub zenith_step_deg: f64,
    /// The reflector's zenith limit, deg.
    pub max_zenith_deg: f64,
    /// Every point, azimuth-major.
    pub points: Vec<WorkspacePoint>,
}

/// Number of grid points for the steps (after checking them), without solving.
pub fn grid_size(system: &System, azimuth_step_deg: f64, zenith_step_deg: f64) -> Result<usize> {
    for (f, v) in [
        ("azimuth_step_deg", azimuth_step_deg),
        ("zenith_step_deg", zenith_step_deg),
    ] {
        if !(v.is_finite() && (0.5..=90.0).contains(&v)) {
            return Err(SolverError::invalid(
                f,
                format!("must be within [0.5, 90], got {v}"),
            ));
        }
    }
    let Some(refl) = &system.reflector else {
        return Err(SolverError::invalid(
            "preset",
            "this system has no reflector (no focal cap)",
        ));
    };
    let na = (360.0 / azimuth_step_deg).round() as usize;
    let nz = (refl.max_zenith_deg / zenith_step_deg).floor() as usize + 1;
    Ok(na.saturating_mul(nz))
}

/// Solves the grid of `system`'s focal cap.
pub fn workspace(
    system: &System,
    azimuth_step_deg: f64,
    zenith_step_deg: f64,
) -> Result<Workspace> {
    grid_size(system, azimuth_step_deg, zenith_step_deg)?;
    let Some(refl) = system.reflector.clone() else {
        return Err(SolverError::invalid("preset", "no reflector"));
    };
    InverseSolver::new(system.clone())?;
    let na = (360.0 / azimuth_step_deg).round() as usize;
    let nz = (refl.max_zenith_deg / zenith_step_deg).floor() as usize;
    // Each azimuth row from a fresh solver (warm along the row), so the rows are independent
    // and computed on every core.
    let rows = crate::parallel::map(na, |i| {
        let az = i as f64 * azimuth_step_deg;
        let mut solver = match InverseSolver::new(system.clone()) {
            Ok(s) => s,
            Err(_) => return Vec::new(),
        };
        let mut row = Vec::with_capacity(nz + 1);
        for j in 0..=nz {
            let zen = j as f64 * zenith_step_deg;
            let pose = refl.focal_pose(az.to_radians(), zen.to_radians());
            row.push(match solver.solve(&pose, &Motion::default()) {
                Ok(sol) => {
                    let mut best: Option<(f64, usize)> = None;
                    for c in &sol.cables {
                        let (lo, hi) = system.cables[c.index]
                            .tension_limits_n
                            .unwrap_or((0.0, f64::INFINITY));
                        let tmin = c.cable.tension_min_n();
                        let m = (tmin - lo).min(hi - c.cable.tension_max_n());
                        if best.is_none_or(|b| m < b.0) {
                            best = Some((m, c.index));
                        }
                    }
                    WorkspacePoint {
                        azimuth_deg: az,
                        zenith_deg: zen,
                        feasible: sol.feasible(),
                        margin: best,
                        clearance_m: sol
                            .verdicts
                            .clearances
                            .iter()
                            .map(|c| c.gap_m)
                            .reduce(f64::min),
                        min_frequency_hz: crate::mechanics::stiffness::lowest_frequency_hz(
                            system, &sol,
                        ),
                        error: None,
                    }
                }
                Err(e) => {
                    solver.reset();
                    WorkspacePoint {
                        azimuth_deg: az,
                        zenith_deg: zen,
                        feasible: false,
                        margin: None,
                        clearance_m: None,
                        min_frequency_hz: None,
                        error: Some(e),
                    }
                }
            });
        }
        row
    });
    let points: Vec<WorkspacePoint> = rows.into_iter().flatten().collect();
    Ok(Workspace {
        azimuth_step_deg,
        zenith_step_deg,
        max_zenith_deg: refl.max_zenith_deg,
        points,
    })
}
