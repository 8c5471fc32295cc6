//! The viewer's static files: nothing outside the static directory (no `..`, no symlink that
//! leads out of it), no dotfiles; and the security headers every answer carries.

use axum::extract::{Request, State};
use axum::http::{HeaderValue, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use feedtrack_api::ErrorCode;
use tower::ServiceBuilder;
use tower::layer::util::{Identity, Stack};
use tower_http::set_header::SetResponseHeaderLayer;

use super::AppState;
use super::error::HttpError;

/// The Content-Security-Policy of every answer: the viewer's own scripts and styles (uPlot
/// sets inline styles), its wasm (`wasm-unsafe-eval`), its live socket, and no framing by
/// other sites.
pub const CSP: &str = "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self' ws: wss:; \
     object-src 'none'; base-uri 'none'; frame-ancestors 'self'";

type Headers = Stack<
    SetResponseHeaderLayer<HeaderValue>,
    Stack<
        SetResponseHeaderLayer<HeaderValue>,
        Stack<SetResponseHeaderLayer<HeaderValue>, Identity>,
    >,
>;

/// `X-Content-Type-Options: nosniff`, the CSP, `Referrer-Policy: no-referrer`.
pub fn security_headers() -> ServiceBuilder<Headers> {
    ServiceBuilder::new()
        .layer(SetResponseHeaderLayer::if_not_present(
            header::X_CONTENT_TYPE_OPTIONS,
            HeaderValue::from_static("nosniff"),
        ))
        .layer(SetResponseHeaderLayer::if_not_present(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(CSP),
        ))
        .layer(SetResponseHeaderLayer::if_not_present(
            header::REFERRER_POLICY,
            HeaderValue::from_static("no-referrer"),
        ))
}

fn not_found(path: &str) -> Response {
    HttpError::new(ErrorCode::NotFound, format!("no such file: {path}")).into_response()
}

/// Refuses dotfiles and anything that resolves outside the static directory.
pub async fn guard(State(app): State<AppState>, req: Request, next: Next) -> Response {
    let path = req.uri().path().to_string();
    let decoded = percent_decode(&path);
    if decoded
        .split('/')
        .any(|seg| seg.starts_with('.') || seg.contains('\\') || seg.len() > 255)
    {
        return not_found(&path);
    }
    let root = &app.config.static_dir;
    let candidate = root.join(decoded.trim_start_matches('/'));
    if let (Ok(root), Ok(real)) = (root.canonicalize(), candidate.canonicalize())
        && !real.starts_with(&root)
    {
        return not_found(&path);
    }
    next.run(req).await
}

/// `%2e` and friends decoded (for the checks only; the file server decodes on its own).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Ok(v) = u8::from_str_radix(s.get(i + 1..i + 3).unwrap_or(""), 16)
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
