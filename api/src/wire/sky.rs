//! The sky on the wire: a source's place at a sample, the catalogue, the workspace map.

use feedtrack_solver::Pose;
use serde::{Deserialize, Serialize};

/// The source's place in the sky at a track sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SkyJson {
    /// Azimuth from north through east, deg.
    pub azimuth_deg: f64,
    /// Elevation, deg (no refraction).
    pub elevation_deg: f64,
    /// Zenith angle, deg.
    pub zenith_deg: f64,
    /// Tilt taken by the cable robot (at most the reflector's tilt limit), deg.
    pub robot_tilt_deg: f64,
    /// The rest, left to the cabin's rotator, deg.
    pub rotator_tilt_deg: f64,
}

/// The sky part of a track sample or frame: azimuth `az` and elevation `el` (rad) and how the
/// tilt toward the source is shared between the cable robot (`pose`) and the rotator.
pub fn sky_json(az: f64, el: f64, pose: &Pose) -> SkyJson {
    let zen = 90.0 - el.to_degrees();
    let robot = feedtrack_solver::rotation::tilt_rad(&pose.orientation).to_degrees();
    SkyJson {
        azimuth_deg: az.to_degrees(),
        elevation_deg: el.to_degrees(),
        zenith_deg: zen,
        robot_tilt_deg: robot,
        rotator_tilt_deg: (zen - robot).max(0.0),
    }
}

/// One source of the built-in catalogue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CatalogueEntry {
    /// Name.
    pub name: String,
    /// Right ascension (J2000), deg.
    pub ra_deg: f64,
    /// Declination (J2000), deg.
    pub dec_deg: f64,
}

/// One point of the workspace map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct WorkspacePoint {
    /// Source azimuth, from north through east, deg.
    pub azimuth_deg: f64,
    /// Source zenith angle, deg.
    pub zenith_deg: f64,
    /// An equilibrium with every cable in tension and no verdict broken (tension limits along
    /// the whole cable, clearance, stability).
    pub feasible: bool,
    /// Smallest distance of any cable's tension (smallest along it, and largest) to its limits
    /// (or to zero tension without limits), N; negative when a limit is broken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_n: Option<f64>,
    /// Cable (from 1) with the smallest margin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critical_cable: Option<usize>,
    /// Smallest gap of any cable or the cabin to the reflector or ground, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_m: Option<f64>,
    /// Lowest natural frequency at this pose, Hz (0 if unstable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_frequency_hz: Option<f64>,
    /// Why there is no solution, if none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// `GET /presets/{name}/workspace`: the tension-feasible region over the focal cap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct WorkspaceJson {
    /// Preset.
    pub preset: String,
    /// Azimuth step, deg.
    pub azimuth_step_deg: f64,
    /// Zenith step, deg.
    pub zenith_step_deg: f64,
    /// The reflector's zenith limit, deg.
    pub max_zenith_deg: f64,
    /// Every grid point (azimuth-major).
    pub points: Vec<WorkspacePoint>,
    /// Points that are feasible.
    pub feasible_points: usize,
    /// Assumed numbers of the system.
    pub assumptions: Vec<String>,
}
