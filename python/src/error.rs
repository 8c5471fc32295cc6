//! `feedtrack.FeedtrackError`: an [`ApiError`] as a Python exception, carrying the API's
//! `code`, `message` and `field` (and `detail`: the whole error body's `error` object, with
//! e.g. the infeasible cables or a source's next window).

use feedtrack_api::ApiError;
use pyo3::create_exception;
use pyo3::prelude::*;

create_exception!(
    _feedtrack,
    FeedtrackError,
    pyo3::exceptions::PyException,
    "An error of the feedtrack API: `code` (e.g. \"invalid_request\", \"infeasible\"), \
     `message`, `field` (the request field to blame, or None) and `detail` (the JSON API's \
     whole error object as a dict)."
);

/// The Python exception of `e`.
pub fn to_py(py: Python<'_>, e: &ApiError) -> PyErr {
    let body = e.body().error;
    let message = body.message.clone();
    let err = FeedtrackError::new_err(message.clone());
    let value = err.value(py);
    let detail = serde_json::to_string(&body)
        .ok()
        .and_then(|text| {
            py.import("json")
                .and_then(|json| json.call_method1("loads", (text,)))
                .ok()
        })
        .map(Bound::unbind);
    // Setting attributes on a fresh exception instance cannot fail in practice; if it did,
    // the exception would still carry its message.
    let _ = value.setattr("code", body.code.as_str());
    let _ = value.setattr("message", message);
    let _ = value.setattr("field", body.field);
    let _ = value.setattr("detail", detail);
    err
}
