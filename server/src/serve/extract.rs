//! [`ApiJson`]: the request-body extractor of every `POST` handler. It reads the body within
//! the configured limit and parses it with `feedtrack_api::parse`, so errors keep the path of
//! the offending field and every rejection is the shared JSON error. [`ApiQuery`]: the same for
//! a query string (every query type denies unknown fields: an unknown parameter is a 422
//! naming it, as a wrong value is).

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::StatusCode;
use axum::http::request::Parts;
use feedtrack_api::{ApiError, ErrorCode};
use serde::de::DeserializeOwned;

use super::error::HttpError;

/// A JSON request body of type `T`.
pub struct ApiJson<T>(pub T);

impl<T, S> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = HttpError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let bytes = Bytes::from_request(req, state).await.map_err(|r| {
            if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
                HttpError::new(ErrorCode::PayloadTooLarge, r.body_text())
            } else {
                HttpError::new(ErrorCode::BadBody, r.body_text())
            }
        })?;
        Ok(ApiJson(feedtrack_api::parse(&bytes)?))
    }
}

/// A query string of type `T` (declare it `#[serde(deny_unknown_fields)]`). A parameter that is
/// unknown, repeated or of the wrong type is `422 invalid_request` with `field` the parameter's
/// name.
pub struct ApiQuery<T>(pub T);

impl<T, S> FromRequestParts<S> for ApiQuery<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = HttpError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        let query = parts.uri.query().unwrap_or("");
        // No query type takes a list: a repeated parameter is refused by name (serde's
        // "duplicate field" comes without one).
        let mut seen = std::collections::HashSet::new();
        for (k, _) in form_urlencoded::parse(query.as_bytes()) {
            if !seen.insert(k.clone()) {
                return Err(HttpError(ApiError::Shape {
                    message: format!("query parameter `{k}` is given more than once"),
                    field: Some(k.into_owned()),
                }));
            }
        }
        let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
        serde_path_to_error::deserialize(de)
            .map(ApiQuery)
            .map_err(|e| {
                let path = e.path().to_string();
                let field = (path != ".").then_some(path);
                let message = match &field {
                    Some(f) => format!("query parameter `{f}`: {}", e.inner()),
                    None => format!("query: {}", e.inner()),
                };
                HttpError(ApiError::Shape { field, message })
            })
    }
}

/// The routes that take a query string (each checks its own with [`ApiQuery`]).
const WITH_QUERY: [&str; 4] = [
    "/api/v1/schedules",
    "/api/v1/telemetry",
    "/api/v1/presets/{name}/workspace",
    "/api/v1/live",
];

/// Every other API route refuses a query parameter the way [`ApiQuery`] refuses an unknown
/// one: `422 invalid_request` naming it (so `?limit=1` is never silently ignored). `matched`
/// is the request's route (checked in the router's metrics layer, which knows it).
pub fn query_refusal(matched: Option<&str>, uri: &axum::http::Uri) -> Option<HttpError> {
    if matched.is_some_and(|m| WITH_QUERY.contains(&m)) {
        return None;
    }
    let (k, _) = form_urlencoded::parse(uri.query().unwrap_or("").as_bytes()).next()?;
    Some(HttpError(ApiError::Shape {
        message: format!(
            "query parameter `{k}`: {} takes no query parameters",
            uri.path()
        ),
        field: Some(k.into_owned()),
    }))
}
