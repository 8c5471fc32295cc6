//! JSON text → request, with the path of the offending field in errors
//! (`serde_path_to_error`). Solver errors are put where they sit in the request with
//! [`feedtrack_solver::SolverError::under`], at the call that knows it.

use serde::de::DeserializeOwned;

use crate::error::ApiError;

/// Parses a request from JSON text; errors name the offending field.
pub fn parse<T: DeserializeOwned>(text: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| shape_error(e, ""))?;
    de.end()
        .map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    Ok(value)
}

/// Converts an already-parsed JSON value to a request; `prefix` is prepended to field paths.
pub fn from_value<T: DeserializeOwned>(
    value: serde_json::Value,
    prefix: &str,
) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(value).map_err(|e| shape_error(e, prefix))
}

fn shape_error<E: std::fmt::Display + ClassifyJson>(
    e: serde_path_to_error::Error<E>,
    prefix: &str,
) -> ApiError {
    let path = e.path().to_string();
    let field = match (prefix.is_empty(), path.as_str()) {
        (_, ".") if prefix.is_empty() => None,
        (_, ".") => Some(prefix.trim_end_matches('.').to_string()),
        (true, p) => Some(p.to_string()),
        (false, p) => Some(format!("{prefix}{p}")),
    };
    let inner = e.into_inner();
    if inner.is_syntax() {
        return ApiError::MalformedJson(inner.to_string());
    }
    ApiError::Shape {
        field,
        message: inner.to_string(),
    }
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
