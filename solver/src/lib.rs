//! # feedtrack-solver
//!
//! The mechanics of a body hung from long, sagging cables — the feed cabin of a FAST-like radio
//! telescope, or the point mass of the reference paper (Liu Mingzhi et al., *Applied Mathematics
//! and Mechanics* 26(9), 2005). No I/O, no async, no GPU, no serialisation (the wire contract is the `feedtrack-api`
//! crate): it builds for native targets and for
//! `wasm32-unknown-unknown`.
//!
//! The modules, by what they are about (each group depends only on those above it):
//!
//! * [`error`], [`system`], [`rotation`], [`parallel`] — errors, the description of a body on N
//!   cables (poses, motions, reflector, site), orientation helpers, batch parallelism.
//! * [`mechanics`] — one elastic catenary ([`mechanics::cable`]), the body at a pose
//!   ([`mechanics::body`]), the inverse and forward problems, stiffness and modes, verdicts.
//! * [`astro`] — UTC, the IERS Earth orientation, a source's observed place (IAU SOFA via
//!   `sofars`), passes and zenith windows.
//! * [`ops`] — trajectories, sky tracks and focal arcs solved warm-started with winch speeds;
//!   observation plans and schedules; the workspace map of the focal cap; runs on a clock.
//! * [`fixtures`] — the presets (`paper-3-cable`, `fast-like`), the paper's Table 1, and the
//!   benchmark cases (with a caller-supplied clock, so they also run in a browser).
//!
//! Conventions: SI units inside (m, kg, N, s, rad); world frame z up; names carry units.
//! The physics and its edge cases are described in `docs/physics.md`; `ARCHITECTURE.md` maps each
//! formula to its file.
#![warn(missing_docs)]
// Numeric kernels index several parallel arrays by cable; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod astro;
pub mod dynamics;
pub mod error;
pub mod fixtures;
pub mod mechanics;
pub mod ops;
pub mod parallel;
pub mod rotation;
pub mod system;

pub use error::{FieldPath, Result, Segment, SolverError};
pub use mechanics::body::CableResult;
pub use mechanics::cable::CableSolution;
pub use mechanics::forward::{ForwardSolver, solve_forward};
pub use mechanics::forward_all::{
    ForwardSet, SearchBudget, SearchReport, solve_forward_all, solve_forward_set,
};
pub use mechanics::inverse::{InverseSolver, solve_inverse};
pub use mechanics::solution::{Solution, Unjudged};
pub use mechanics::verdict::{Verdicts, Violation, ViolationKind};
pub use system::{Body, CableParams, CableSpec, Motion, Pose, Reflector, Site, System};
