//! # feedtrack-solver
//!
//! The mechanics of a body hung from long, sagging cables — the feed cabin of a FAST-like radio
//! telescope, or the point mass of the reference paper (Liu Mingzhi et al., *Applied Mathematics
//! and Mechanics* 26(9), 2005). No I/O, no async, no GPU, no serialisation (the wire contract is the `feedtrack-api`
//! crate): it builds for native targets and for
//! `wasm32-unknown-unknown`.
//!
//! * [`cable`] — one elastic catenary: closure equations, analytic Jacobian, solves from the
//!   unstretched length or from the horizontal tension, lowest point, curve points.
//! * [`system`] — the description of a body on N cables, poses and motions.
//! * [`inverse`] — pose (and motion, d'Alembert inertia) → every cable's `L0`, `H`, `V` and the
//!   anchor command.
//! * [`forward`] — unstretched lengths → pose and cable forces.
//! * [`trajectory`] — circle, waypoints, sampled poses, sky tracks and focal arcs; solving along
//!   them warm-started, with winch speeds `dL0/dt`.
//! * [`presets`] — `paper-3-cable` and `fast-like`.
//! * [`paper`] — the paper's Table 1 and the residuals of its equations.
//! * [`sky`] — ICRS → observed place (IAU SOFA via `sofars`), UTC, the source catalogue, the
//!   site's frame and the sidereal rate.
//! * [`plan`] — observation plans: tracks, trapezoidal slews, per-item feasibility report.
//! * [`workspace`] — the feasible region over a reflector's focal cap.
//! * [`live`] — a trajectory solved at the instants of a clock (speed, pause, seek, loop).
//! * [`bench`] — the benchmark cases, with a caller-supplied clock (so it also runs in a browser).
//!
//! Conventions: SI units inside (m, kg, N, s, rad); world frame z up; names carry units.
//! The physics and its edge cases are described in `docs/physics.md`; `ARCHITECTURE.md` maps each
//! formula to its file.
#![warn(missing_docs)]
// Numeric kernels index several parallel arrays by cable; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod cable;
pub mod eigen;
pub mod error;
pub mod forward;
pub mod iers;
pub mod inverse;
mod linalg;
pub mod live;
pub mod paper;
pub mod parallel;
pub mod plan;
pub mod presets;
pub mod rotation;
pub mod schedule;
pub mod sky;
pub mod solution;
pub mod stiffness;
pub mod system;
pub mod trajectory;
pub mod verdict;
pub mod workspace;

pub use cable::{CableParams, CableSolution};
pub use error::{Result, SolverError};
pub use forward::{ForwardSolver, solve_forward, solve_forward_all};
pub use inverse::{InverseSolver, solve_inverse};
pub use solution::{CableResult, Solution, Violation};
pub use system::{Body, CableSpec, Motion, Pose, Reflector, Site, System};
