//! Why a request got no answer: [`ApiError`], its [`ErrorCode`], and the error body shared by
//! every front end, `{"error": {"code", "message", "field"?}}`.

use feedtrack_solver::{FieldPath, SolverError};
use serde::{Deserialize, Serialize};

/// Machine-readable class of an error (the `code` of the error body).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The body is not JSON.
    MalformedJson,
    /// JSON of the wrong shape: a wrong type, a missing or unknown field.
    InvalidRequest,
    /// A value out of its range (not finite, negative, …).
    InvalidInput,
    /// A cable cannot close between its end points.
    CableGeometry,
    /// No equilibrium with every cable in tension.
    Infeasible,
    /// Newton's method did not reach an equilibrium.
    NoEquilibrium,
    /// The source is beyond the zenith limit.
    NotObservable,
    /// The answer would hold a number beyond floating point (the inputs are outside the
    /// range the solver can represent).
    NotFinite,
    /// No such preset, path or file.
    NotFound,
    /// More samples than the limit.
    TooManySamples,
    /// The work took longer than the server allows one request.
    TimeLimit,
    /// The request body is over the limit.
    PayloadTooLarge,
    /// The request URI is over the limit.
    UriTooLong,
    /// The request headers are over the limit.
    HeadersTooLarge,
    /// The path exists but not with this method.
    MethodNotAllowed,
    /// The body could not be read, or has the wrong media type.
    BadBody,
    /// A WebSocket upgrade was expected.
    UpgradeRequired,
    /// The operation needs the server's token.
    Unauthorized,
    /// The request's origin (a web page of another site) is not allowed.
    ForbiddenOrigin,
    /// The request's `Host` is not a name of this server (DNS rebinding, or a request meant
    /// for another server).
    MisdirectedHost,
    /// Too many messages or requests in a short time.
    RateLimited,
    /// The server's slots for this kind of work are full: try again shortly.
    Busy,
    /// Nothing more can be stored: the database's disk (or its size cap) is full, or a
    /// configured cap on stored items (`max_schedules`) is reached. Reads still work.
    StorageFull,
    /// A failure of ours.
    Internal,
    /// The answer could not be written (e.g. stdout closed or full).
    WriteFailed,
}

impl ErrorCode {
    /// The code as it appears on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::MalformedJson => "malformed_json",
            ErrorCode::InvalidRequest => "invalid_request",
            ErrorCode::InvalidInput => "invalid_input",
            ErrorCode::CableGeometry => "cable_geometry",
            ErrorCode::Infeasible => "infeasible",
            ErrorCode::NoEquilibrium => "no_equilibrium",
            ErrorCode::NotObservable => "not_observable",
            ErrorCode::NotFinite => "not_finite",
            ErrorCode::NotFound => "not_found",
            ErrorCode::TooManySamples => "too_many_samples",
            ErrorCode::TimeLimit => "time_limit",
            ErrorCode::PayloadTooLarge => "payload_too_large",
            ErrorCode::UriTooLong => "uri_too_long",
            ErrorCode::HeadersTooLarge => "headers_too_large",
            ErrorCode::MethodNotAllowed => "method_not_allowed",
            ErrorCode::BadBody => "bad_body",
            ErrorCode::UpgradeRequired => "upgrade_required",
            ErrorCode::Unauthorized => "unauthorized",
            ErrorCode::ForbiddenOrigin => "forbidden_origin",
            ErrorCode::MisdirectedHost => "misdirected_host",
            ErrorCode::RateLimited => "rate_limited",
            ErrorCode::Busy => "busy",
            ErrorCode::StorageFull => "storage_full",
            ErrorCode::Internal => "internal",
            ErrorCode::WriteFailed => "write_failed",
        }
    }

    /// The code of a solver error (the one mapping: the solver has no codes of its own).
    pub fn of_solver(e: &SolverError) -> Self {
        match e {
            SolverError::InvalidInput { .. } => ErrorCode::InvalidInput,
            SolverError::CableGeometry { .. } => ErrorCode::CableGeometry,
            SolverError::Infeasible { .. } => ErrorCode::Infeasible,
            SolverError::NoConvergence { .. } => ErrorCode::NoEquilibrium,
            SolverError::NotObservable { .. } => ErrorCode::NotObservable,
            SolverError::Unknown { .. } => ErrorCode::NotFound,
            SolverError::Stopped { .. } => ErrorCode::TimeLimit,
        }
    }
}

/// Why a request got no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON at all.
    #[error("{0}")]
    MalformedJson(String),
    /// JSON, but not of the request's shape: a wrong type, a missing or unknown field.
    #[error("{message}")]
    Shape {
        /// Path of the field (e.g. `pose.position_m`), when known.
        field: Option<String>,
        /// What serde said.
        message: String,
    },
    /// The solver refused or failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// More samples than the limit.
    #[error(
        "the request has {requested} samples; the limit is {limit} per request (use a larger \
         step or split it)"
    )]
    TooManySamples {
        /// Samples asked for.
        requested: usize,
        /// The limit.
        limit: usize,
        /// The field that sets the sample count.
        field: String,
    },
    /// A source that is not up in the asked window, with the next window it is.
    #[error("{message}")]
    NotUp {
        /// In words (the zenith angle, the limit, the next window).
        message: String,
        /// The next observable window, if one within the search's horizon.
        next_window: Option<Box<WindowJson>>,
    },
    /// Any other class (transport errors raised by a front end).
    #[error("{message}")]
    Other {
        /// Its class.
        code: ErrorCode,
        /// In words.
        message: String,
        /// The field to blame, if one.
        field: Option<String>,
    },
}

/// `answer`, unless it holds a non-finite number: then a `not_finite` error naming the
/// answer's field.
pub fn finite<T: Serialize>(answer: T) -> Result<T, ApiError> {
    match crate::finite::first_non_finite(&answer) {
        None => Ok(answer),
        Some(path) => Err(ApiError::new(
            ErrorCode::NotFinite,
            format!(
                "the answer's {path} would not be a finite number: the inputs are beyond what \
                 the solver can represent (check their magnitudes)"
            ),
        )),
    }
}

impl ApiError {
    /// An error of class `code`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        ApiError::Other {
            code,
            message: message.into(),
            field: None,
        }
    }

    /// Its class.
    pub fn code(&self) -> ErrorCode {
        match self {
            ApiError::MalformedJson(_) => ErrorCode::MalformedJson,
            ApiError::Shape { .. } => ErrorCode::InvalidRequest,
            ApiError::Solver(e) => ErrorCode::of_solver(e),
            ApiError::TooManySamples { .. } => ErrorCode::TooManySamples,
            ApiError::Other { code, .. } => *code,
            ApiError::NotUp { .. } => ErrorCode::NotObservable,
        }
    }

    /// The request field to blame, when there is one. A solver error's [`FieldPath`] is
    /// rendered here and nowhere else; its callers have put it where it sits in the request
    /// ([`SolverError::under`]).
    pub fn field(&self) -> Option<String> {
        match self {
            ApiError::MalformedJson(_) => None,
            ApiError::Shape { field, .. } | ApiError::Other { field, .. } => field.clone(),
            ApiError::Solver(e) => solver_field(e).map(|p| p.to_string()),
            ApiError::TooManySamples { field, .. } => Some(field.clone()),
            ApiError::NotUp { .. } => Some("trajectory.start_utc".into()),
        }
    }

    /// The shared error body.
    pub fn body(&self) -> ErrorBody {
        let cables = match self {
            ApiError::Solver(SolverError::Infeasible { cables, .. }) => Some(
                cables
                    .iter()
                    .map(|(i, t)| InfeasibleCable {
                        cable: i + 1,
                        tension_estimate_n: *t,
                    })
                    .collect(),
            ),
            _ => None,
        };
        ErrorBody {
            error: ErrorDetail {
                code: self.code(),
                message: self.to_string(),
                field: self.field(),
                cables,
                next_window: match self {
                    ApiError::NotUp { next_window, .. } => next_window.clone(),
                    _ => None,
                },
            },
        }
    }
}

/// The field a solver error blames: its path, or the cable of a geometry error (`cables[2]`).
fn solver_field(e: &SolverError) -> Option<FieldPath> {
    match e {
        SolverError::InvalidInput { field, .. } if !field.is_empty() => Some(field.clone()),
        SolverError::CableGeometry { index: Some(i), .. } => Some(FieldPath::new("cables").at(*i)),
        _ => None,
    }
}

/// The error body shared by every front end: `{"error": {"code", "message", "field"?}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

/// Inside [`ErrorBody`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorDetail {
    /// Machine-readable class.
    pub code: ErrorCode,
    /// What went wrong, in words.
    pub message: String,
    /// The request field to blame, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// For `infeasible`: the cables (numbered from 1) that would have to push, with the
    /// estimated tension (N, negative = push).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cables: Option<Vec<InfeasibleCable>>,
    /// For `not_observable` (a live track): the next window in which the source is up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_window: Option<Box<WindowJson>>,
}

/// A span of UTC in which a source is within the zenith limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct WindowJson {
    /// Start (RFC 3339 UTC).
    pub start_utc: String,
    /// End (RFC 3339 UTC).
    pub end_utc: String,
}

impl ErrorDetail {
    /// A detail without cables.
    pub fn new(code: ErrorCode, message: impl Into<String>, field: Option<&str>) -> Self {
        Self {
            code,
            message: message.into(),
            field: field.map(str::to_string),
            cables: None,
            next_window: None,
        }
    }
}

/// A cable that makes a pose infeasible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct InfeasibleCable {
    /// Cable number (from 1).
    pub cable: usize,
    /// Straight-chord tension estimate, N (negative: it would have to push).
    pub tension_estimate_n: f64,
}
