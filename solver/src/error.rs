//! The solver's one error type.

use thiserror::Error;

/// Everything the solver can refuse or fail at. Each variant says what was wrong and, where a
/// request field is to blame, names it (`field`, a dotted path such as `cables[2].ea_n`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverError {
    /// An input value is not acceptable (not finite, negative, zero where it must be positive, …).
    #[error("{field}: {reason}")]
    InvalidInput {
        /// Path of the offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A cable cannot close between its end points with the given length or tension.
    #[error("cable{}: {reason}", index.map(|i| format!(" {}", i + 1)).unwrap_or_default())]
    CableGeometry {
        /// Index of the cable in the system (0-based), if part of a system.
        index: Option<usize>,
        /// Why.
        reason: String,
    },
    /// No equilibrium with every cable in tension was found by the documented search
    /// (`evidence` says which starts were tried and how each ended). `cables` names the cables
    /// (0-based) that went slack or would have to push, with their tension estimate in N.
    #[error("pose is infeasible: {}; {evidence}", describe_infeasible(cables))]
    Infeasible {
        /// The cables to blame, with their tension estimate in N (negative: a push).
        cables: Vec<(usize, f64)>,
        /// The searches made and how each failed.
        evidence: String,
    },
    /// Newton's method did not reach an equilibrium.
    #[error(
        "no equilibrium found: {reason} (residual {residual:.3e} after {iterations} iterations)"
    )]
    NoConvergence {
        /// What happened.
        reason: String,
        /// Scaled residual norm at the end.
        residual: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// The source is beyond the reflector's zenith limit: not observable (no extrapolation).
    #[error(
        "the source is {zenith_deg:.2}° from the zenith, beyond the {limit_deg}° limit: not observable"
    )]
    NotObservable {
        /// Its zenith angle, deg.
        zenith_deg: f64,
        /// The limit, deg.
        limit_deg: f64,
    },
    /// The work was stopped by its caller (a time limit) before it finished.
    #[error("stopped before the end: {reason}")]
    Stopped {
        /// Why.
        reason: String,
    },
    /// A name that does not exist (a preset, a bench case, …).
    #[error("unknown {kind} '{name}'; known: {known}")]
    Unknown {
        /// What kind of thing.
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names that exist, comma-separated.
        known: String,
    },
}

fn describe_infeasible(cables: &[(usize, f64)]) -> String {
    cables
        .iter()
        .map(|(i, t)| {
            if *t < 0.0 {
                format!("cable {} would have to push with about {:.1} N", i + 1, -t)
            } else {
                format!(
                    "cable {} would go slack (straight-chord tension estimate {:.1} N)",
                    i + 1,
                    t
                )
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

impl SolverError {
    /// Shorthand for [`SolverError::InvalidInput`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SolverError::InvalidInput {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The same error with cable index `i` filled in (for errors raised by the one-cable code).
    pub fn for_cable(self, i: usize) -> Self {
        match self {
            SolverError::CableGeometry { reason, .. } => SolverError::CableGeometry {
                index: Some(i),
                reason,
            },
            other => other,
        }
    }

    /// A stable machine-readable code for the error class.
    pub fn code(&self) -> &'static str {
        match self {
            SolverError::InvalidInput { .. } => "invalid_input",
            SolverError::CableGeometry { .. } => "cable_geometry",
            SolverError::Infeasible { .. } => "infeasible",
            SolverError::NoConvergence { .. } => "no_equilibrium",
            SolverError::NotObservable { .. } => "not_observable",
            SolverError::Stopped { .. } => "time_limit",
            SolverError::Unknown { .. } => "not_found",
        }
    }

    /// The request field to blame, when there is one.
    pub fn field(&self) -> Option<String> {
        match self {
            SolverError::InvalidInput { field, .. } => Some(field.clone()),
            SolverError::CableGeometry { index: Some(i), .. } => Some(format!("cables[{i}]")),
            _ => None,
        }
    }
}

/// Result alias.
pub type Result<T, E = SolverError> = std::result::Result<T, E>;

/// Checks that `value` is finite; `field` names it in the error.
pub fn finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SolverError::invalid(
            field,
            format!("must be a finite number, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: &str, value: f64) -> Result<f64> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(SolverError::invalid(
            field,
            format!("must be > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and ≥ 0.
pub(crate) fn non_negative(field: &str, value: f64) -> Result<f64> {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(SolverError::invalid(
            field,
            format!("must be ≥ 0, got {value}"),
        ))
    }
}
