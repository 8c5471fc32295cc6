//! JSON text → request, with the path of the offending field in errors
//! (`serde_path_to_error`; a missing field's own name is added to the path of the object it is
//! missing from). Solver errors are put where they sit in the request with
//! [`feedtrack_solver::SolverError::under`], at the call that knows it.

use serde::de::DeserializeOwned;

use crate::error::ApiError;

mod strict;
pub(crate) use strict::Strict;
pub(crate) use strict::object;

/// Parses a request from JSON text; errors name the offending field. An array where an object
/// is expected is refused ([`strict`]).
pub fn parse<T: DeserializeOwned>(text: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(text);
    let value: T =
        serde_path_to_error::deserialize(Strict(&mut de)).map_err(|e| shape_error(e, ""))?;
    de.end()
        .map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    Ok(value)
}

/// Converts an already-parsed JSON value to a request; `prefix` is prepended to field paths.
pub fn from_value<T: DeserializeOwned>(
    value: serde_json::Value,
    prefix: &str,
) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(Strict(value)).map_err(|e| shape_error(e, prefix))
}

fn shape_error<E: std::fmt::Display + ClassifyJson>(
    e: serde_path_to_error::Error<E>,
    prefix: &str,
) -> ApiError {
    let path = e.path().to_string();
    let inner = e.into_inner();
    if inner.is_syntax() {
        return ApiError::MalformedJson(inner.to_string());
    }
    let message = inner.to_string();
    // serde_path_to_error's path ends at the object a field is missing from; the field is
    // only in serde's message ("missing field `pose`"), so it is added to the path here.
    let missing = missing_field(&message);
    let mut field = match (prefix.is_empty(), path.as_str()) {
        (true, ".") => String::new(),
        (false, ".") => prefix.trim_end_matches('.').to_string(),
        (true, p) => p.to_string(),
        (false, p) => format!("{prefix}{p}"),
    };
    if let Some(name) = missing {
        if !field.is_empty() {
            field.push('.');
        }
        field.push_str(name);
    }
    ApiError::Shape {
        field: (!field.is_empty()).then_some(field),
        message,
    }
}

/// The name in serde's "missing field `name`" (its derive's wording), if that is the error.
fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    let (name, _) = rest.split_once('`')?;
    (!name.is_empty()).then_some(name)
}

/// Whether a deserialisation error is a syntax error (not JSON) or a shape error.
trait ClassifyJson {
    fn is_syntax(&self) -> bool;
}

impl ClassifyJson for serde_json::Error {
    fn is_syntax(&self) -> bool {
        self.is_syntax() || self.is_eof() || self.is_io()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{ControlJson, InverseRequest, TrajectoryRequest};

    fn field_of<T: DeserializeOwned + std::fmt::Debug>(json: &str) -> (Option<String>, String) {
        let e = parse::<T>(json.as_bytes()).unwrap_err();
        assert_eq!(e.code(), crate::ErrorCode::InvalidRequest, "{e}");
        (e.field(), e.to_string())
    }

    #[test]
    fn an_array_for_an_object_inside_a_tagged_variant_is_refused() {
        // Serde buffers an internally tagged variant: its fields read strictly all the same.
        for json in [
            r#"{"preset": "fast-like", "trajectory": {"type": "samples", "samples":
                [{"t_s": 0, "position_m": [0, 0, -160], "orientation": [null, null]}]}}"#,
            r#"{"preset": "fast-like", "trajectory": {"type": "samples", "samples": [[0, [0, 0, 0]]]}}"#,
            r#"{"preset": "fast-like", "trajectory": {"type": "track", "source": [83.6, 22.0],
                "start_utc": "2026-12-12T17:00:00Z", "duration_s": 60, "step_s": 10}}"#,
        ] {
            let e = parse::<TrajectoryRequest>(json.as_bytes()).unwrap_err();
            assert!(e.to_string().contains("a JSON object"), "{json}: {e}");
        }
        let e = parse::<ControlJson>(
            br#"{"op": "scenario", "preset": "fast-like", "trajectory": {"type": "circle",
                "radius_m": 10, "angular_velocity_rad_s": 0.1, "duration_s": 10, "step_s": 1,
                "orientation": [null, null]}}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("a JSON object"), "{e}");
    }

    #[test]
    fn a_missing_field_is_named_by_its_path() {
        let (field, message) = field_of::<InverseRequest>(r#"{"preset": "fast-like"}"#);
        assert_eq!(field.as_deref(), Some("pose"));
        assert!(message.contains("missing field `pose`"), "{message}");
        let cable = r#"{"anchor_m": [0, 0, 10], "weight_n_per_m": 1}"#;
        let json = format!(
            r#"{{"pose": {{"position_m": [0, 0, 0]}}, "system": {{"body": {{"mass_kg": 1}},
                "cables": [{cable}, {cable}, {{"weight_n_per_m": 1}}]}}}}"#
        );
        let (field, _) = field_of::<InverseRequest>(&json);
        assert_eq!(field.as_deref(), Some("system.cables[2].anchor_m"));
        let (field, _) =
            field_of::<InverseRequest>(r#"{"preset": "fast-like", "pose": {"orientation": {}}}"#);
        assert_eq!(field.as_deref(), Some("pose.position_m"));
        // Inside a variant chosen by its tag, and the tag itself.
        let (field, _) = field_of::<TrajectoryRequest>(
            r#"{"preset": "paper-3-cable", "trajectory": {"type": "circle", "radius_m": 1,
                "angular_velocity_rad_s": 1, "duration_s": 1}}"#,
        );
        assert_eq!(field.as_deref(), Some("trajectory.step_s"));
        let (field, _) =
            field_of::<TrajectoryRequest>(r#"{"preset": "paper-3-cable", "trajectory": {}}"#);
        assert_eq!(field.as_deref(), Some("trajectory.type"));
        // A live socket's control message (parsed by the same function).
        let (field, _) = field_of::<ControlJson>(r#"{"op": "seek"}"#);
        assert_eq!(field.as_deref(), Some("t_s"));
        // Through from_value, under a prefix.
        let v = serde_json::json!({"pose": {}});
        let e = from_value::<InverseRequest>(v, "requests[3].").unwrap_err();
        assert_eq!(e.field().as_deref(), Some("requests[3].pose.position_m"));
        // Other shape errors keep the path they had.
        let (field, _) = field_of::<InverseRequest>(r#"{"preset": "fast-like", "pose": 3}"#);
        assert_eq!(field.as_deref(), Some("pose"));
        let (field, _) =
            field_of::<InverseRequest>(r#"{"pose": {"position_m": [0, 0, 0]}, "x": 1}"#);
        assert_eq!(field.as_deref(), Some("x"));
    }
}
