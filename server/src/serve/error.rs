//! The one place where errors become HTTP responses: [`HttpError`] maps each
//! [`ErrorCode`] to its status and answers the shared JSON error body.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use feedtrack_api::{ApiError, ErrorCode};

/// An error answered as `{"error": {"code", "message", "field"?}}` with the status of its code.
#[derive(Debug)]
pub struct HttpError(pub ApiError);

impl HttpError {
    /// An error of class `code`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        HttpError(ApiError::new(code, message))
    }
}

impl From<ApiError> for HttpError {
    fn from(e: ApiError) -> Self {
        HttpError(e)
    }
}

/// The HTTP status of an error class.
pub fn status(code: ErrorCode) -> StatusCode {
    match code {
        ErrorCode::MalformedJson | ErrorCode::BadBody => StatusCode::BAD_REQUEST,
        ErrorCode::NotFound => StatusCode::NOT_FOUND,
        ErrorCode::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
        ErrorCode::PayloadTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        ErrorCode::UriTooLong => StatusCode::URI_TOO_LONG,
        ErrorCode::HeadersTooLarge => StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
        ErrorCode::UpgradeRequired => StatusCode::UPGRADE_REQUIRED,
        ErrorCode::Unauthorized => StatusCode::UNAUTHORIZED,
        ErrorCode::ForbiddenOrigin => StatusCode::FORBIDDEN,
        ErrorCode::RateLimited => StatusCode::TOO_MANY_REQUESTS,
        ErrorCode::Busy => StatusCode::SERVICE_UNAVAILABLE,
        ErrorCode::StorageFull => StatusCode::INSUFFICIENT_STORAGE,
        ErrorCode::Internal | ErrorCode::WriteFailed => StatusCode::INTERNAL_SERVER_ERROR,
        ErrorCode::InvalidRequest
        | ErrorCode::InvalidInput
        | ErrorCode::CableGeometry
        | ErrorCode::Infeasible
        | ErrorCode::NoEquilibrium
        | ErrorCode::NotObservable
        | ErrorCode::NotFinite
        | ErrorCode::TooManySamples
        | ErrorCode::TimeLimit => StatusCode::UNPROCESSABLE_ENTITY,
    }
}

impl IntoResponse for HttpError {
    fn into_response(self) -> Response {
        (status(self.0.code()), Json(self.0.body())).into_response()
    }
}

/// How long a request waits for a free slot before it is answered `503 busy`.
pub const SLOT_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A slot of `slots`, waiting at most [`SLOT_WAIT`]; `busy` (503) when none frees up.
pub async fn slot<R>(
    slots: &std::sync::Arc<tokio::sync::Semaphore>,
    what: &str,
    on_busy: impl FnOnce() -> R,
) -> Result<tokio::sync::OwnedSemaphorePermit, HttpError> {
    match tokio::time::timeout(SLOT_WAIT, slots.clone().acquire_owned()).await {
        Ok(Ok(p)) => Ok(p),
        _ => {
            let _ = on_busy();
            Err(HttpError::new(
                ErrorCode::Busy,
                format!("every {what} slot is taken; try again shortly"),
            ))
        }
    }
}

/// Runs `f` on the blocking pool (solves that can take milliseconds stay off the async
/// workers); a panic inside becomes an `internal` error, never a dropped connection.
pub async fn blocking<T, F>(f: F) -> Result<T, HttpError>
where
    F: FnOnce() -> Result<T, ApiError> + Send + 'static,
    T: Send + 'static,
{
    match tokio::task::spawn_blocking(f).await {
        Ok(r) => r.map_err(HttpError),
        Err(_) => Err(HttpError::new(
            ErrorCode::Internal,
            "the solve was interrupted",
        )),
    }
}
