//! [`ApiJson`]: the request-body extractor of every `POST` handler. It reads the body within
//! the configured limit and parses it with `feedtrack_api::parse`, so errors keep the path of
//! the offending field and every rejection is the shared JSON error.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use feedtrack_api::ErrorCode;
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
