//! Built-in systems: the paper's example and a FAST-like telescope.
//!
//! `fast-like` is built from the public figures in physics.md ("Facts about FAST"); everything
//! that is not published is an **assumption**, listed in the system's `assumptions`.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::cable::CableParams;
use crate::error::{Result, SolverError};
use crate::system::{Body, CableSpec, Pose, Reflector, Site, System};
use crate::trajectory::Trajectory;

/// A built-in system with a trajectory that shows it working.
#[derive(Debug, Clone)]
pub struct Preset {
    /// The system.
    pub system: System,
    /// A realistic trajectory for it (the live default, the bench).
    pub default_trajectory: Trajectory,
}

/// Names of the built-in presets.
pub const NAMES: [&str; 2] = ["paper-3-cable", "fast-like"];

/// The preset called `name`.
pub fn preset(name: &str) -> Result<Preset> {
    match name {
        "paper-3-cable" => Ok(paper_3_cable()),
        "fast-like" => Ok(fast_like()),
        _ => Err(SolverError::Unknown {
            kind: "preset",
            name: name.to_string(),
            known: NAMES.join(", "),
        }),
    }
}

/// The paper's section 3: a 100 kg point mass on three inextensible 0.1 kg/m cables from anchors
/// on a 300 m circle, 50 m above the plane of its 30 m circular path; `g = 9.8`.
pub fn paper_3_cable() -> Preset {
    let g = 9.8;
    let w = 0.1 * g;
    let s3 = 259.807_621_135_331_6; // 300·sin 60°
    let anchors = [
        Vector3::new(-300.0, 0.0, 50.0),
        Vector3::new(150.0, s3, 50.0),
        Vector3::new(150.0, -s3, 50.0),
    ];
    let params = CableParams {
        weight_n_per_m: w,
        ea_n: None,
    };
    let system = System {
        name: "paper-3-cable".into(),
        description: "The reference paper's example (Liu et al. 2005, section 3): a 100 kg point \
                      mass on three inextensible 0.1 kg/m cables, anchors on a 300 m circle 50 m \
                      above the mass's 30 m circular path, g = 9.8 m/s²."
            .into(),
        gravity_m_s2: g,
        body: Body {
            mass_kg: 100.0,
            inertia_kg_m2: None,
        },
        cables: anchors
            .iter()
            .map(|a| CableSpec {
                anchor_m: *a,
                attachment_m: Vector3::zeros(),
                params,
                tension_limits_n: None,
                backstay_length_m: None,
            })
            .collect(),
        reflector: None,
        site: None,
        home_pose: Some(Pose::at(Vector3::new(30.0, 0.0, 0.0))),
        assumptions: vec![],
    };
    Preset {
        system,
        default_trajectory: Trajectory::Circle {
            center_m: Vector3::zeros(),
            radius_m: 30.0,
            angular_velocity_rad_s: std::f64::consts::PI / 12.0,
            start_angle_rad: 0.0,
            duration_s: 24.0,
            step_s: 0.1,
            orientation: UnitQuaternion::identity(),
        },
    }
}

/// Geometry knobs of the FAST-like preset (all assumed; see [`fast_like`]).
#[derive(Debug, Clone, Copy)]
pub struct FastLikeGeometry {
    /// Height of the tower tops (anchors) in the world frame (origin at the centre of
    /// curvature), m.
    pub anchor_height_m: f64,
    /// Radius of the attachment ring on the cabin, m.
    pub attachment_radius_m: f64,
    /// Height of the attachment ring above the cabin's centre of mass, m.
    pub attachment_height_m: f64,
    /// Angular offset of each attachment from its tower's azimuth, alternating in sign, deg.
    pub attachment_offset_deg: f64,
}

/// Assumed length of each fast-like cable behind its tower-top pulley, down the tower to its
/// winch, m (towers are "over 100 m" high; 150 m down the tower and 50 m to the winch).
pub const BACKSTAY_M: f64 = 200.0;

/// The assumed geometry of the FAST-like preset. Chosen by a design study
/// (`cargo run --release -p feedtrack-solver --example fast_design -- -20 0 40`) for the largest
/// smallest tension over the working range: ±40° offsets and the ring through the centre of mass
/// keep every cable above about 75 kN there (a level ring 2 m above the centre of mass or ±15°
/// offsets leave poses that need a push).
pub const FAST_LIKE_GEOMETRY: FastLikeGeometry = FastLikeGeometry {
    anchor_height_m: -20.0,
    attachment_radius_m: 6.5,
    attachment_height_m: 0.0,
    attachment_offset_deg: 40.0,
};

/// A FAST-like telescope: the 300 m spherical reflector of FAST (aperture 500 m, focal ratio
/// 0.4611, zenith limit 40°), six cables from six towers on a 600 m circle to a 30 t cabin 13 m
/// across. World frame east-north-up, origin at the centre of curvature.
pub fn fast_like() -> Preset {
    fast_like_with(FAST_LIKE_GEOMETRY)
}

/// [`fast_like`] with other geometry knobs (for studies of the design).
pub fn fast_like_with(geo: FastLikeGeometry) -> Preset {
    let g = 9.80665;
    let mass = 30_000.0;
    let r_cab = geo.attachment_radius_m;
    let h_cab = 4.0;
    let ixx = mass * (3.0 * r_cab * r_cab + h_cab * h_cab) / 12.0;
    let izz = 0.5 * mass * r_cab * r_cab;
    let rho = 9.0; // kg/m, assumed
    let params = CableParams {
        weight_n_per_m: rho * g,
        ea_n: Some(1.8e8),
    };
    let reflector = Reflector {
        radius_m: 300.0,
        aperture_m: 500.0,
        focal_ratio: 0.4611,
        center_m: Vector3::zeros(),
        max_zenith_deg: 40.0,
        max_tilt_deg: 14.0,
        clearance_m: 5.0,
        // The rim of the 500 m aperture on the 300 m sphere: z = −√(300² − 250²).
        ground_z_m: Some(-(300.0f64.powi(2) - 250.0f64.powi(2)).sqrt()),
    };
    let cables = (0..6)
        .map(|k| {
            let az = (90.0 + 60.0 * k as f64).to_radians();
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let az_b = az + sign * geo.attachment_offset_deg.to_radians();
            CableSpec {
                anchor_m: Vector3::new(300.0 * az.cos(), 300.0 * az.sin(), geo.anchor_height_m),
                attachment_m: Vector3::new(
                    r_cab * az_b.cos(),
                    r_cab * az_b.sin(),
                    geo.attachment_height_m,
                ),
                params,
                tension_limits_n: Some((20_000.0, 800_000.0)),
                backstay_length_m: Some(BACKSTAY_M),
            }
        })
        .collect();
    let rf = reflector.focal_sphere_radius_m();
    let system = System {
        name: "fast-like".into(),
        description: "A FAST-like telescope: 300 m spherical reflector (aperture 500 m, f/R = \
                      0.4611, zenith ≤ 40°), a 30 t cabin 13 m across on six elastic steel \
                      cables from six towers on a 600 m circle. World frame east-north-up, \
                      origin at the reflector's centre of curvature. Unpublished numbers are \
                      assumed: see assumptions."
            .into(),
        gravity_m_s2: g,
        body: Body {
            mass_kg: mass,
            inertia_kg_m2: Some(Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz))),
        },
        cables,
        reflector: Some(reflector),
        site: Some(Site {
            // FAST, Dawodang, Guizhou (published coordinates, rounded).
            latitude_deg: 25.652_9,
            longitude_deg: 106.856_6,
            height_m: 1110.0,
        }),
        home_pose: Some(Pose::at(Vector3::new(0.0, 0.0, -rf))),
        assumptions: vec![
            format!(
                "tower tops (anchors) all at z = {} m (about {:.0} m above the reflector rim); \
                 real tower heights vary with terrain",
                geo.anchor_height_m,
                geo.anchor_height_m + (300.0f64.powi(2) - 250.0f64.powi(2)).sqrt()
            ),
            "towers at azimuths 0°, 60°, …, 300° from north (cable 1 due north, then \
             counter-clockwise seen from above)"
                .into(),
            format!(
                "cable attachments on a ring of radius {r_cab} m, {} m above the cabin's centre \
                 of mass, each offset ±{}° (alternating) from its tower's azimuth so that the \
                 cables also hold the cabin's yaw",
                geo.attachment_height_m, geo.attachment_offset_deg
            ),
            format!("cable linear density {rho} kg/m (steel rope)"),
            "cable axial stiffness EA = 1.8e8 N".into(),
            format!(
                "each cable runs {BACKSTAY_M} m on from its tower-top pulley to its winch (its \
                 stretch in series with the span's softens the stiffness); no pulley friction"
            ),
            "cable tension limits 20 kN (minimum for stiffness) to 800 kN (breaking load / \
             safety factor)"
                .into(),
            format!(
                "cabin inertia of a uniform cylinder, radius {r_cab} m, height {h_cab} m, 30 t"
            ),
            "cabin mass 30 t and 13 m diameter are published (rounded); the centre of mass is \
             assumed on the cabin's axis"
                .into(),
        ],
    };
    // A tracking arc at the sidereal rate on the focal sphere: zenith 0 → 20° toward the south.
    let default_trajectory =
        Trajectory::focal_arc(&system, 180.0, 0.0, 20.0, 3600.0 * 20.0 / 15.0, 10.0);
    Preset {
        system,
        default_trajectory,
    }
}
