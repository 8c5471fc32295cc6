//! # feedtrack-api — the wire contract, v1
//!
//! The JSON shapes of every request and answer of feedtrack (HTTP API, command line, live
//! stream, the viewer's offline mode), their validation into `feedtrack_solver` types, the
//! operations that answer them, and the trajectory encodings (JSON, NDJSON, CSV). One code
//! path, so the same request gets the same answer everywhere.
//!
//! * [`error`] — [`ApiError`] and the machine-readable [`ErrorCode`]s (no HTTP status here:
//!   the server owns that mapping).
//! * [`parse`] — JSON text → request, with the path of the offending field.
//! * [`wire`] — the data-transfer types, and their conversions to and from solver types.
//! * [`ops`] — request → solver → answer.
//! * [`encode`] — trajectories written piece by piece; plans as CSV.
//!
//! Field names carry units (`_m`, `_n`, `_kg`, `_s`, `_deg`, `_n_per_m`); angles are degrees
//! at this edge only. Cables are numbered from 1 on the wire. Unknown fields are refused (a
//! typo should not silently fall back to a default).
#![warn(missing_docs)]

pub mod encode;
pub mod error;
pub mod finite;
pub mod ops;
pub mod parse;
pub mod wire;

pub use error::{ApiError, ErrorBody, ErrorCode, ErrorDetail};
pub use parse::{from_value, parse};

/// Most samples one request may ask for (a trajectory, or a plan's tracks and slews together).
pub const MAX_TRAJECTORY_SAMPLES: usize = 1_000_000;
/// Most curve points per cable a request may ask for.
pub const MAX_CURVE_POINTS: usize = 1_000;
/// The gravity used when a request gives none.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;
