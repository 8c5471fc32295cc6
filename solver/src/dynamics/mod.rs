//! Cable dynamics (physics.md, "Cable dynamics"): the cabin and its cables in motion — a
//! lumped-mass model of every cable (elastic, heavy, damped, no compression; the winch at the
//! anchor end, the backstay in series), the cabin a rigid body; its linearised natural modes;
//! and a time-domain simulation with an implicit integrator.
//!
//! * [`arrow`] — the model's linear systems (per cable a block-tridiagonal chain coupled to the
//!   body's 6×6) solved in `O(nodes)`, with the Sturm count.
//! * [`lumped`] — the model's state, forces, energy and tangent.
//! * [`build`] — the model of a system at a catenary equilibrium (segment counts by a
//!   convergence criterion), settled into its own equilibrium.
//! * [`integrate`] — generalised-α steps with Newton and step control; the static settle.
//! * [`modes`] — natural modes of the linearised model (subspace iteration: the reference).
//! * [`dynstiff`] — the same modes by dynamic stiffness (each cable condensed per ω²).
//! * [`quasi`] — the cabin on quasi-static catenaries in motion (explicit Runge–Kutta).
//! * [`simulate`] — a run (either model): the starting equilibrium, winch schedule and loads,
//!   samples.
//! * [`wind`], [`servo`], [`closed_loop`] — tracking control: Kaimal gusts and the cabin's
//!   drag, the winches' servos, and a trajectory followed by feedforward and feedback.
//! * [`follow`] — a plant following winch commands as they come (the live demo's telescope).

pub mod arrow;
pub mod build;
pub mod closed_loop;
pub mod dynstiff;
pub mod follow;
pub mod integrate;
pub mod lumped;
pub mod modes;
pub mod quasi;
pub mod servo;
pub mod simulate;
pub mod wind;
