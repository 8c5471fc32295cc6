//! Operations built on the mechanics and the sky: trajectories and tracks solved sample by
//! sample, observation plans and schedules, the workspace map, and runs on a clock.

pub mod live;
pub mod plan;
pub mod schedule;
pub mod trajectory;
pub mod workspace;
