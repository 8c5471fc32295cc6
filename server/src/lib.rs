//! The `feedtrack` server as a library (the binary in `main.rs` is its command line; the
//! browser tests start it in-process).

pub mod serve;
