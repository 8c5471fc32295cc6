//! Cross-crate tests live in browser.rs (this library is empty).
