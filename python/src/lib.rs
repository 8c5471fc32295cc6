//! # feedtrack for Python — the native module `feedtrack._feedtrack`
//!
//! PyO3 bindings with no physics of their own: every answer comes from `feedtrack-api` (the
//! JSON contract's parsing, limits, operations and error codes) or `feedtrack-solver`.
//!
//! * The operations that take one request — `cable`, `inverse`, `forward`, `modes`,
//!   `trajectory`, `simulate`, `plan` — take its JSON text and give the answer's JSON text:
//!   [`request`] parses it with `feedtrack_api::parse` and calls the same `ops::…` as
//!   `feedtrack solve`, so field names, field paths in errors and numbers are the command
//!   line's. The Python package (`feedtrack/__init__.py`) turns dicts into that text and back.
//! * The batch operations take NumPy arrays: [`inverse_batch`] (N poses, every core, the GIL
//!   released) and [`forward_batch`] (N sets of lengths), see [`batch`].
//! * Errors are `feedtrack.FeedtrackError` with the API's `code`, `message` and `field`.

use pyo3::prelude::*;

mod batch;
mod error;

pub use error::FeedtrackError;

use feedtrack_api::wire::{
    CableRequest, ForwardRequest, InverseRequest, ModesRequest, PlanRequest, SimulateRequest,
    TrajectoryRequest,
};
use feedtrack_api::{ApiError, ErrorCode, from_value, ops, parse};

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, ApiError> {
    serde_json::to_string(v).map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))
}

/// One request of the JSON API, as `feedtrack solve <op>` (or `feedtrack plan`) answers it: the
/// text read as a JSON value, then the request from it (`from_value`, as the command line
/// does, so that error messages are its own), and trajectories and simulations written by the
/// same encoders as its streams (not through a `serde_json::Value`, whose float parsing can
/// move a number by an ulp).
fn answer(op: &str, text: &[u8]) -> Result<String, ApiError> {
    use feedtrack_api::encode::simulate::write_simulation;
    use feedtrack_api::encode::{TrajectoryFormat, write_trajectory};
    // `feedtrack plan` parses its text with `parse` (line and column in its messages).
    if op == "plan" {
        return to_json(&ops::plan(&parse::<PlanRequest>(text)?)?);
    }
    let value: serde_json::Value =
        serde_json::from_slice(text).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    let text = |bytes: Vec<u8>| {
        String::from_utf8(bytes).map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))
    };
    match op {
        "cable" => to_json(&ops::cable(&from_value::<CableRequest>(value, "")?)?),
        "inverse" => to_json(&ops::inverse(&from_value::<InverseRequest>(value, "")?)?),
        "forward" => to_json(&ops::forward(&from_value::<ForwardRequest>(value, "")?)?),
        "modes" => to_json(&ops::modes(&from_value::<ModesRequest>(value, "")?)?),
        "trajectory" => {
            let req: TrajectoryRequest = from_value(value, "")?;
            let stream = ops::trajectory_stream(&req)?;
            let mut bytes = Vec::new();
            write_trajectory(stream, TrajectoryFormat::Json, usize::MAX, &mut |b| {
                bytes.extend_from_slice(&b);
                true
            });
            text(bytes)
        }
        "simulate" => {
            let req: SimulateRequest = from_value(value, "")?;
            let stream = ops::simulation_stream(&req)?;
            let mut bytes = Vec::new();
            let outcome = write_simulation(stream, TrajectoryFormat::Json, usize::MAX, &mut |b| {
                bytes.extend_from_slice(&b);
                true
            });
            match outcome.error {
                Some(e) => Err(e),
                None => text(bytes),
            }
        }
        other => Err(ApiError::Other {
            code: ErrorCode::InvalidRequest,
            message: format!(
                "no operation {other:?} (cable, inverse, forward, modes, trajectory, simulate, \
                 plan)"
            ),
            field: None,
        }),
    }
}

/// `request(op, text)`: the answer's JSON text to one JSON request of operation `op`; the
/// solve runs with the GIL released.
#[pyfunction]
fn request(py: Python<'_>, op: &str, text: &str) -> PyResult<String> {
    let op = op.to_owned();
    let text = text.as_bytes().to_vec();
    py.detach(move || answer(&op, &text))
        .map_err(|e| error::to_py(py, &e))
}

/// `presets()`: every built-in preset, as `GET /presets` gives them (JSON text).
#[pyfunction]
fn presets() -> PyResult<String> {
    Ok(serde_json::to_string(&ops::presets()).unwrap_or_default())
}

/// `preset(name)`: one preset, as `GET /presets/{name}` (JSON text).
#[pyfunction]
fn preset(py: Python<'_>, name: &str) -> PyResult<String> {
    ops::preset(name)
        .and_then(|p| to_json(&p))
        .map_err(|e| error::to_py(py, &e))
}

/// `catalogue()`: the built-in source catalogue, as `GET /catalogue` (JSON text).
#[pyfunction]
fn catalogue() -> PyResult<String> {
    Ok(serde_json::to_string(&ops::catalogue()).unwrap_or_default())
}

/// `workspace(preset, azimuth_step_deg, zenith_step_deg)`: the tension-feasible region over
/// the focal cap, as `GET /presets/{name}/workspace` (JSON text).
#[pyfunction]
fn workspace(
    py: Python<'_>,
    preset: &str,
    azimuth_step_deg: f64,
    zenith_step_deg: f64,
) -> PyResult<String> {
    let name = preset.to_owned();
    py.detach(move || {
        ops::workspace(&name, azimuth_step_deg, zenith_step_deg).and_then(|w| to_json(&w))
    })
    .map_err(|e| error::to_py(py, &e))
}

/// The native module.
#[pymodule]
fn _feedtrack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FeedtrackError", m.py().get_type::<FeedtrackError>())?;
    m.add("MAX_POSES", feedtrack_api::MAX_TRAJECTORY_SAMPLES)?;
    m.add("VIOLATION_KINDS", batch::VIOLATION_KINDS.to_vec())?;
    m.add("STATUSES", batch::STATUSES.to_vec())?;
    m.add_function(wrap_pyfunction!(request, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    m.add_function(wrap_pyfunction!(catalogue, m)?)?;
    m.add_function(wrap_pyfunction!(workspace, m)?)?;
    m.add_function(wrap_pyfunction!(batch::inverse_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::forward_batch, m)?)?;
    Ok(())
}
