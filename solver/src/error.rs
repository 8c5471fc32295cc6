//! The solver's one error type, and the typed path of the input field it blames.

use std::borrow::Cow;
use std::fmt;

use thiserror::Error;

/// One step of a [`FieldPath`]: a named field or a position in a list.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Segment {
    /// A named field (`cables`, `ea_n`); never holds a `.` or a `[`.
    Key(Cow<'static, str>),
    /// A position in a list (0-based).
    Index(usize),
}

/// Where an input value sits, relative to what the function that refuses it was given
/// (`cables[2].ea_n` for a [`crate::System`]; `pose.position_m` for a solve's arguments). It is
/// built from segments, never parsed from text; a caller that knows where its argument came
/// from puts the path under its own ([`FieldPath::under`], [`SolverError::under`]). `Display`
/// renders it as `cables[2].ea_n` (the empty path renders as nothing).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct FieldPath(Vec<Segment>);

impl FieldPath {
    /// The empty path: the value itself (its caller says where it sits).
    pub fn root() -> Self {
        FieldPath(Vec::new())
    }

    /// A path of one key.
    pub fn new(key: impl Into<Cow<'static, str>>) -> Self {
        FieldPath::root().key(key)
    }

    /// This path, then the field `key`.
    pub fn key(mut self, key: impl Into<Cow<'static, str>>) -> Self {
        let key = key.into();
        debug_assert!(
            !key.is_empty() && !key.contains(['.', '[', ']']),
            "a key is one field name, not a path: {key:?}"
        );
        self.0.push(Segment::Key(key));
        self
    }

    /// This path, then position `index` of its list.
    pub fn at(mut self, index: usize) -> Self {
        self.0.push(Segment::Index(index));
        self
    }

    /// `parent`, then this path.
    pub fn under(self, parent: impl Into<FieldPath>) -> Self {
        let mut p = parent.into();
        p.0.extend(self.0);
        p
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[Segment] {
        &self.0
    }

    /// True for the empty path.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl From<&'static str> for FieldPath {
    /// A path of one key (`"cables"`; never a dotted path).
    fn from(key: &'static str) -> Self {
        FieldPath::new(key)
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(name) if k == 0 => f.write_str(name)?,
                Segment::Key(name) => write!(f, ".{name}")?,
                Segment::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// Everything the solver can refuse or fail at. Each variant says what was wrong and, where an
/// input field is to blame, names it (`field`, a [`FieldPath`] such as `cables[2].ea_n`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverError {
    /// An input value is not acceptable (not finite, negative, zero where it must be positive, …).
    #[error("{}", describe_invalid(field, reason))]
    InvalidInput {
        /// Path of the offending field.
        field: FieldPath,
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

fn describe_invalid(field: &FieldPath, reason: &str) -> String {
    if field.is_empty() {
        reason.to_string()
    } else {
        format!("{field}: {reason}")
    }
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
    pub fn invalid(field: impl Into<FieldPath>, reason: impl Into<String>) -> Self {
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

    /// The same error with its field put under `parent` (where the caller's argument sits in
    /// what it was given); errors that name no field are unchanged.
    pub fn under(self, parent: impl Into<FieldPath>) -> Self {
        match self {
            SolverError::InvalidInput { field, reason } => SolverError::InvalidInput {
                field: field.under(parent),
                reason,
            },
            other => other,
        }
    }
}

/// Result alias.
pub type Result<T, E = SolverError> = std::result::Result<T, E>;

/// Checks that `value` is finite; `field` names it in the error (built only then).
pub fn finite(field: impl Into<FieldPath>, value: f64) -> Result<f64> {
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
pub(crate) fn positive(field: impl Into<FieldPath>, value: f64) -> Result<f64> {
    if !value.is_finite() {
        finite(field, value)
    } else if value > 0.0 {
        Ok(value)
    } else {
        Err(SolverError::invalid(
            field,
            format!("must be > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and ≥ 0.
pub(crate) fn non_negative(field: impl Into<FieldPath>, value: f64) -> Result<f64> {
    if !value.is_finite() {
        finite(field, value)
    } else if value >= 0.0 {
        Ok(value)
    } else {
        Err(SolverError::invalid(
            field,
            format!("must be ≥ 0, got {value}"),
        ))
    }
}
