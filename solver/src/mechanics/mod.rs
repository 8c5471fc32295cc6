//! The mechanics of a body on cables: one catenary, the body's balance, the inverse and forward
//! problems, the tangent stiffness and modes, and the verdicts of an equilibrium. Depends only
//! on the system's description ([`crate::system`]) and [`crate::error`].

pub mod body;
pub mod cable;
pub mod eigen;
pub mod forward;
pub mod forward_all;
pub mod inverse;
pub(crate) mod linalg;
pub mod solution;
pub mod stiffness;
pub mod verdict;
