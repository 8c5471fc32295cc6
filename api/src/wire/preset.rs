//! Presets on the wire (`GET /presets`, `GET /presets/{name}`).

use serde::{Deserialize, Serialize};

use super::system::SystemJson;
use super::trajectory::TrajectoryJson;

/// `GET /presets/{name}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PresetJson {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The full system (usable as `system` in any request).
    pub system: SystemJson,
    /// A realistic trajectory for it.
    pub default_trajectory: TrajectoryJson,
    /// Assumed (unpublished) numbers.
    pub assumptions: Vec<String>,
}
