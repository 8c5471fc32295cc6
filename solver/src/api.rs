//! The JSON wire shapes of the API contract (v1) and the request handlers shared by the command
//! line (`feedtrack solve …`), the HTTP server and the viewer: one code path, so the same request
//! gets the same answer everywhere.
//!
//! Field names carry units (`_m`, `_n`, `_kg`, `_s`, `_deg`, `_n_per_m`); angles are degrees at
//! this edge only. Cables are numbered from 1 on the wire. Unknown fields are refused (a typo
//! should not silently fall back to a default).

use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::cable::{CableParams, CableSolution, solve_from_horizontal_tension, solve_from_length};
use crate::error::SolverError;
use crate::forward::ForwardSolver;
use crate::inverse::InverseSolver;
use crate::presets;
use crate::solution::{CableResult, Solution};
use crate::system::{Body, CableSpec, Motion, Pose, Reflector, Site, System};
use crate::trajectory::{Sample, TimedPose, Trajectory, TrajectoryRun};

/// Most samples one trajectory request may ask for.
pub const MAX_TRAJECTORY_SAMPLES: usize = 1_000_000;
/// Most curve points per cable a request may ask for.
pub const MAX_CURVE_POINTS: usize = 1_000;
/// The gravity used when a request gives none.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

// ---------------------------------------------------------------------------------------------
// Errors

/// Why a request got no answer. [`ApiError::status`] is the HTTP status the server uses.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// The body is not JSON at all.
    MalformedJson(String),
    /// JSON, but not of the request's shape: a wrong type, a missing or unknown field.
    Shape {
        /// Path of the field (e.g. `pose.position_m`), when known.
        field: Option<String>,
        /// What serde said.
        message: String,
    },
    /// The solver refused or failed.
    Solver(SolverError),
    /// More samples than [`MAX_TRAJECTORY_SAMPLES`].
    TooManySamples {
        /// Samples asked for.
        requested: usize,
        /// The limit.
        limit: usize,
    },
}

impl From<SolverError> for ApiError {
    fn from(e: SolverError) -> Self {
        ApiError::Solver(e)
    }
}

/// The error body shared by every front end: `{"error": {"code", "message", "field"?}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

/// Inside [`ErrorBody`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorDetail {
    /// Machine-readable class, e.g. `malformed_json`, `invalid_request`, `infeasible`.
    pub code: String,
    /// What went wrong, in words.
    pub message: String,
    /// The request field to blame, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// For `infeasible`: the cables (numbered from 1) that would have to push, with the
    /// estimated tension (N, negative = push).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cables: Option<Vec<InfeasibleCable>>,
}

/// A cable that makes a pose infeasible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct InfeasibleCable {
    /// Cable number (from 1).
    pub cable: usize,
    /// Straight-chord tension estimate, N (negative: it would have to push).
    pub tension_estimate_n: f64,
}

impl ApiError {
    /// HTTP status: 400 malformed JSON, 404 unknown preset, 422 everything else.
    pub fn status(&self) -> u16 {
        match self {
            ApiError::MalformedJson(_) => 400,
            ApiError::Solver(SolverError::Unknown { .. }) => 404,
            _ => 422,
        }
    }

    /// The shared error body.
    pub fn body(&self) -> ErrorBody {
        let (code, message, field, cables) = match self {
            ApiError::MalformedJson(m) => ("malformed_json".into(), m.clone(), None, None),
            ApiError::Shape { field, message } => (
                "invalid_request".into(),
                message.clone(),
                field.clone(),
                None,
            ),
            ApiError::TooManySamples { requested, limit } => (
                "too_many_samples".into(),
                format!(
                    "the trajectory has {requested} samples; the limit is {limit} per request \
                     (use a larger step_s or split it)"
                ),
                Some("trajectory.step_s".into()),
                None,
            ),
            ApiError::Solver(e) => {
                let cables = match e {
                    SolverError::Infeasible { cables } => Some(
                        cables
                            .iter()
                            .map(|(i, t)| InfeasibleCable {
                                cable: i + 1,
                                tension_estimate_n: *t,
                            })
                            .collect(),
                    ),
                    _ => None,
                };
                (e.code().into(), e.to_string(), e.field(), cables)
            }
        };
        ErrorBody {
            error: ErrorDetail {
                code,
                message,
                field,
                cables,
            },
        }
    }
}

/// Parses a request from JSON text; errors name the offending field.
pub fn parse<T: DeserializeOwned>(text: &[u8]) -> Result<T, ApiError> {
    let value: serde_json::Value =
        serde_json::from_slice(text).map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    from_value(value, "")
}

/// Converts an already-parsed JSON value to a request; `prefix` is prepended to field paths.
pub fn from_value<T: DeserializeOwned>(
    value: serde_json::Value,
    prefix: &str,
) -> Result<T, ApiError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = match (prefix.is_empty(), path.as_str()) {
            (_, ".") if prefix.is_empty() => None,
            (_, ".") => Some(prefix.trim_end_matches('.').to_string()),
            (true, p) => Some(p.to_string()),
            (false, p) => Some(format!("{prefix}{p}")),
        };
        ApiError::Shape {
            field,
            message: e.into_inner().to_string(),
        }
    })
}

fn prefixed(e: SolverError, prefix: &str) -> SolverError {
    match e {
        SolverError::InvalidInput { field, reason } => SolverError::InvalidInput {
            field: format!("{prefix}{field}"),
            reason,
        },
        other => other,
    }
}

// ---------------------------------------------------------------------------------------------
// Systems

/// A system description on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SystemJson {
    /// Short name.
    #[serde(default)]
    pub name: String,
    /// Description.
    #[serde(default)]
    pub description: String,
    /// Gravity, m/s² (default 9.80665).
    #[serde(default = "standard_gravity")]
    pub gravity_m_s2: f64,
    /// The body.
    pub body: BodyJson,
    /// The cables.
    pub cables: Vec<CableSpecJson>,
    /// A spherical reflector (telescope presets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reflector: Option<ReflectorJson>,
    /// The site (sky tracking).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub site: Option<SiteJson>,
    /// A pose in the working range (default start of the forward problem).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home_pose: Option<PoseJson>,
    /// Numbers that are assumed rather than published.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}

fn standard_gravity() -> f64 {
    STANDARD_GRAVITY_M_S2
}

/// The body on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct BodyJson {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Inertia about the centre of mass in the body frame, kg·m²: a 3×3 matrix (rows) or its
    /// diagonal `[Ixx, Iyy, Izz]`; absent or null for a point mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_kg_m2: Option<InertiaJson>,
}

/// Inertia: full matrix or diagonal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum InertiaJson {
    /// Rows of the 3×3 tensor.
    Matrix([[f64; 3]; 3]),
    /// Principal moments `[Ixx, Iyy, Izz]`.
    Diagonal([f64; 3]),
}

/// One cable on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CableSpecJson {
    /// Anchor in the world, m.
    pub anchor_m: [f64; 3],
    /// Attachment in the body frame, m (default the centre of mass).
    #[serde(default)]
    pub attachment_m: [f64; 3],
    /// Weight per unstretched metre, N/m (give this or `linear_density_kg_per_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_n_per_m: Option<f64>,
    /// Mass per unstretched metre, kg/m (times gravity gives the weight).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_density_kg_per_m: Option<f64>,
    /// Axial stiffness, N; absent or null = inextensible.
    #[serde(default)]
    pub ea_n: Option<f64>,
    /// `[min, max]` allowed tension, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_limits_n: Option<[f64; 2]>,
}

/// The reflector on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ReflectorJson {
    /// Radius of curvature, m.
    pub radius_m: f64,
    /// Aperture, m.
    pub aperture_m: f64,
    /// Focal ratio f/R.
    pub focal_ratio: f64,
    /// Centre of curvature, m (default the origin).
    #[serde(default)]
    pub center_m: [f64; 3],
    /// Zenith limit, deg (default 40).
    #[serde(default = "default_zenith")]
    pub max_zenith_deg: f64,
    /// Cable-robot tilt limit, deg (default 14).
    #[serde(default = "default_tilt")]
    pub max_tilt_deg: f64,
}

fn default_zenith() -> f64 {
    40.0
}
fn default_tilt() -> f64 {
    14.0
}

/// The site on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SiteJson {
    /// Latitude, deg.
    pub latitude_deg: f64,
    /// Longitude east, deg.
    pub longitude_deg: f64,
    /// Height, m.
    #[serde(default)]
    pub height_m: f64,
}

/// The weight per metre from exactly one of `weight_n_per_m` and `linear_density_kg_per_m`.
fn weight(w: Option<f64>, rho: Option<f64>, g: f64, field: &str) -> Result<f64, SolverError> {
    match (w, rho) {
        (Some(w), None) => Ok(w),
        (None, Some(rho)) => Ok(rho * g),
        (Some(_), Some(_)) => Err(SolverError::invalid(
            field,
            "give weight_n_per_m or linear_density_kg_per_m, not both",
        )),
        (None, None) => Err(SolverError::invalid(
            field,
            "missing: give weight_n_per_m or linear_density_kg_per_m",
        )),
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}
fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl SystemJson {
    /// The validated system; errors name the field under `system.`.
    pub fn to_system(&self) -> Result<System, SolverError> {
        let g = self.gravity_m_s2;
        let mut cables = Vec::with_capacity(self.cables.len());
        for (k, c) in self.cables.iter().enumerate() {
            let f = |n: &str| format!("system.cables[{k}].{n}");
            let w = weight(
                c.weight_n_per_m,
                c.linear_density_kg_per_m,
                g,
                &f("weight_n_per_m"),
            )?;
            cables.push(CableSpec {
                anchor_m: v3(c.anchor_m),
                attachment_m: v3(c.attachment_m),
                params: CableParams {
                    weight_n_per_m: w,
                    ea_n: c.ea_n,
                },
                tension_limits_n: c.tension_limits_n.map(|[a, b]| (a, b)),
            });
        }
        let inertia = self.body.inertia_kg_m2.as_ref().map(|i| match i {
            InertiaJson::Matrix(m) => Matrix3::from_fn(|r, c| m[r][c]),
            InertiaJson::Diagonal(d) => Matrix3::from_diagonal(&v3(*d)),
        });
        let sys = System {
            name: self.name.clone(),
            description: self.description.clone(),
            gravity_m_s2: g,
            body: Body {
                mass_kg: self.body.mass_kg,
                inertia_kg_m2: inertia,
            },
            cables,
            reflector: self.reflector.as_ref().map(|r| Reflector {
                radius_m: r.radius_m,
                aperture_m: r.aperture_m,
                focal_ratio: r.focal_ratio,
                center_m: v3(r.center_m),
                max_zenith_deg: r.max_zenith_deg,
                max_tilt_deg: r.max_tilt_deg,
            }),
            site: self.site.as_ref().map(|s| Site {
                latitude_deg: s.latitude_deg,
                longitude_deg: s.longitude_deg,
                height_m: s.height_m,
            }),
            home_pose: match &self.home_pose {
                Some(p) => Some(p.to_pose().map_err(|e| prefixed(e, "system.home_pose."))?),
                None => None,
            },
            assumptions: self.assumptions.clone(),
        };
        sys.validate().map_err(|e| prefixed(e, "system."))?;
        Ok(sys)
    }

    /// The wire form of a system.
    pub fn from_system(s: &System) -> Self {
        SystemJson {
            name: s.name.clone(),
            description: s.description.clone(),
            gravity_m_s2: s.gravity_m_s2,
            body: BodyJson {
                mass_kg: s.body.mass_kg,
                inertia_kg_m2: s.body.inertia_kg_m2.map(|m| {
                    InertiaJson::Matrix([
                        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
                    ])
                }),
            },
            cables: s
                .cables
                .iter()
                .map(|c| CableSpecJson {
                    anchor_m: a3(&c.anchor_m),
                    attachment_m: a3(&c.attachment_m),
                    weight_n_per_m: Some(c.params.weight_n_per_m),
                    linear_density_kg_per_m: None,
                    ea_n: c.params.ea_n,
                    tension_limits_n: c.tension_limits_n.map(|(a, b)| [a, b]),
                })
                .collect(),
            reflector: s.reflector.as_ref().map(|r| ReflectorJson {
                radius_m: r.radius_m,
                aperture_m: r.aperture_m,
                focal_ratio: r.focal_ratio,
                center_m: a3(&r.center_m),
                max_zenith_deg: r.max_zenith_deg,
                max_tilt_deg: r.max_tilt_deg,
            }),
            site: s.site.as_ref().map(|x| SiteJson {
                latitude_deg: x.latitude_deg,
                longitude_deg: x.longitude_deg,
                height_m: x.height_m,
            }),
            home_pose: s.home_pose.as_ref().map(PoseJson::from_pose),
            assumptions: s.assumptions.clone(),
        }
    }
}

/// A system given in full or by preset name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SystemChoice {
    /// Name of a built-in preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A full system description.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
}

fn resolve(preset: &Option<String>, system: &Option<SystemJson>) -> Result<System, ApiError> {
    match (preset, system) {
        (Some(name), None) => Ok(presets::preset(name)?.system),
        (None, Some(s)) => Ok(s.to_system()?),
        (Some(_), Some(_)) => Err(ApiError::Shape {
            field: Some("preset".into()),
            message: "give either preset or system, not both".into(),
        }),
        (None, None) => Err(ApiError::Shape {
            field: Some("preset".into()),
            message: format!(
                "missing: give preset (one of {}) or a full system",
                presets::NAMES.join(", ")
            ),
        }),
    }
}

// ---------------------------------------------------------------------------------------------
// Poses and motions

/// A pose on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PoseJson {
    /// Centre of mass in the world, m.
    pub position_m: [f64; 3],
    /// Orientation (default identity; irrelevant for a point mass).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<OrientationJson>,
}

/// An orientation: `quaternion_wxyz`, or `axis` with `angle_deg`. Answers carry all three.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct OrientationJson {
    /// Unit quaternion `[w, x, y, z]` (the paper's Euler parameters θ0…θ3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion_wxyz: Option<[f64; 4]>,
    /// Rotation axis (any length > 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// Rotation angle about `axis`, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// Tilt of the body's z axis from vertical, deg (in answers only; ignored on input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_deg: Option<f64>,
}

impl PoseJson {
    /// The validated pose.
    pub fn to_pose(&self) -> Result<Pose, SolverError> {
        for x in self.position_m {
            crate::error::finite("position_m", x)?;
        }
        let orientation = match &self.orientation {
            None => UnitQuaternion::identity(),
            Some(o) => o.to_quaternion()?,
        };
        Ok(Pose {
            position_m: v3(self.position_m),
            orientation,
        })
    }

    /// The wire form (orientation in all three forms).
    pub fn from_pose(p: &Pose) -> Self {
        let q = p.orientation;
        let (axis, angle) = q
            .axis_angle()
            .map(|(a, t)| (a.into_inner(), t))
            .unwrap_or((Vector3::z(), 0.0));
        PoseJson {
            position_m: a3(&p.position_m),
            orientation: Some(OrientationJson {
                quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
                axis: Some(a3(&axis)),
                angle_deg: Some(angle.to_degrees()),
                tilt_deg: Some(crate::rotation::tilt_rad(&q).to_degrees()),
            }),
        }
    }
}

impl OrientationJson {
    fn to_quaternion(&self) -> Result<UnitQuaternion<f64>, SolverError> {
        match (&self.quaternion_wxyz, &self.axis, &self.angle_deg) {
            (Some(_), Some(_), Some(_)) => {
                // All three (as in our answers): they must describe the same rotation.
                let a = OrientationJson {
                    axis: None,
                    angle_deg: None,
                    ..self.clone()
                }
                .to_quaternion()?;
                let b = OrientationJson {
                    quaternion_wxyz: None,
                    ..self.clone()
                }
                .to_quaternion()?;
                if a.angle_to(&b) > 1e-6 {
                    return Err(SolverError::invalid(
                        "orientation",
                        "quaternion_wxyz and axis/angle_deg describe different rotations",
                    ));
                }
                Ok(a)
            }
            (Some(q), None, None) => {
                for x in q {
                    crate::error::finite("orientation.quaternion_wxyz", *x)?;
                }
                let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                let n = quat.norm();
                if (n - 1.0).abs() > 1e-6 {
                    return Err(SolverError::invalid(
                        "orientation.quaternion_wxyz",
                        format!("must be a unit quaternion (its norm is {n})"),
                    ));
                }
                Ok(UnitQuaternion::from_quaternion(quat))
            }
            (None, Some(a), Some(deg)) => {
                for x in a {
                    crate::error::finite("orientation.axis", *x)?;
                }
                crate::error::finite("orientation.angle_deg", *deg)?;
                let axis = Unit::try_new(v3(*a), 1e-12).ok_or_else(|| {
                    SolverError::invalid("orientation.axis", "must not be the zero vector")
                })?;
                Ok(UnitQuaternion::from_axis_angle(&axis, deg.to_radians()))
            }
            (None, None, None) => Ok(UnitQuaternion::identity()),
            (None, Some(_), None) => Err(SolverError::invalid(
                "orientation.angle_deg",
                "missing: axis needs angle_deg",
            )),
            (None, None, Some(_)) => Err(SolverError::invalid(
                "orientation.axis",
                "missing: angle_deg needs axis",
            )),
            _ => Err(SolverError::invalid(
                "orientation",
                "give either quaternion_wxyz or axis with angle_deg, not both",
            )),
        }
    }
}

/// Motion on the wire (every field optional, zero by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct MotionJson {
    /// Velocity of the centre of mass, m/s.
    #[serde(default)]
    pub velocity_m_s: [f64; 3],
    /// Acceleration of the centre of mass, m/s².
    #[serde(default)]
    pub acceleration_m_s2: [f64; 3],
    /// Angular velocity (world frame), rad/s.
    #[serde(default)]
    pub angular_velocity_rad_s: [f64; 3],
    /// Angular acceleration (world frame), rad/s².
    #[serde(default)]
    pub angular_acceleration_rad_s2: [f64; 3],
}

impl MotionJson {
    fn to_motion(self) -> Motion {
        Motion {
            velocity_m_s: v3(self.velocity_m_s),
            acceleration_m_s2: v3(self.acceleration_m_s2),
            angular_velocity_rad_s: v3(self.angular_velocity_rad_s),
            angular_acceleration_rad_s2: v3(self.angular_acceleration_rad_s2),
        }
    }
    fn from_motion(m: &Motion) -> Self {
        MotionJson {
            velocity_m_s: a3(&m.velocity_m_s),
            acceleration_m_s2: a3(&m.acceleration_m_s2),
            angular_velocity_rad_s: a3(&m.angular_velocity_rad_s),
            angular_acceleration_rad_s2: a3(&m.angular_acceleration_rad_s2),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// POST /cable

/// One cable: geometry, material and either its length or its horizontal tension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CableRequest {
    /// Horizontal distance from the body attachment to the anchor, m.
    pub span_m: f64,
    /// Height of the anchor above the attachment (negative: below), m.
    pub rise_m: f64,
    /// Weight per unstretched metre, N/m (or `linear_density_kg_per_m`).
    #[serde(default)]
    pub weight_n_per_m: Option<f64>,
    /// Mass per unstretched metre, kg/m.
    #[serde(default)]
    pub linear_density_kg_per_m: Option<f64>,
    /// Gravity for `linear_density_kg_per_m`, m/s² (default 9.80665).
    #[serde(default = "standard_gravity")]
    pub gravity_m_s2: f64,
    /// Axial stiffness, N; absent = inextensible.
    #[serde(default)]
    pub ea_n: Option<f64>,
    /// Unstretched length, m (give this or `horizontal_tension_n`).
    #[serde(default)]
    pub unstretched_length_m: Option<f64>,
    /// Horizontal tension, N.
    #[serde(default)]
    pub horizontal_tension_n: Option<f64>,
    /// Points of the curve to return (0 = none; at most 1000).
    #[serde(default)]
    pub curve_points: usize,
}

/// The lowest point of a cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LowestPointJson {
    /// Horizontal distance from the body attachment, m.
    pub span_m: f64,
    /// Height relative to the body attachment, m.
    pub rise_m: f64,
    /// Unstretched arc length from the body attachment, m.
    pub arc_length_m: f64,
    /// `body`, `anchor` or `interior` (a sag below both ends).
    pub location: String,
}

/// The answer of `POST /cable`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CableAnswer {
    /// Span, m.
    pub span_m: f64,
    /// Rise, m.
    pub rise_m: f64,
    /// Horizontal tension, N.
    pub horizontal_tension_n: f64,
    /// Vertical force of the cable on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force of the cable on the anchor, down positive, N (`V + w L0`).
    pub vertical_force_anchor_n: f64,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Tension at the body end, N.
    pub tension_body_n: f64,
    /// Tension at the anchor end, N.
    pub tension_anchor_n: f64,
    /// Largest tension, N.
    pub tension_max_n: f64,
    /// The lowest point.
    pub lowest_point: LowestPointJson,
    /// Newton iterations (0 for a closed form).
    pub iterations: usize,
    /// Points `[span, rise]` along the cable from the body end, m (if asked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curve_m: Vec<[f64; 2]>,
}

fn check_curve_points(n: usize) -> Result<(), ApiError> {
    if n > MAX_CURVE_POINTS {
        return Err(SolverError::invalid(
            "curve_points",
            format!("at most {MAX_CURVE_POINTS}, got {n}"),
        )
        .into());
    }
    Ok(())
}

/// `POST /cable`.
pub fn cable(req: &CableRequest) -> Result<CableAnswer, ApiError> {
    check_curve_points(req.curve_points)?;
    if req.linear_density_kg_per_m.is_some() {
        crate::error::positive("gravity_m_s2", req.gravity_m_s2)?;
    }
    let w = weight(
        req.weight_n_per_m,
        req.linear_density_kg_per_m,
        req.gravity_m_s2,
        "weight_n_per_m",
    )?;
    let params = CableParams::new(w, req.ea_n)?;
    let sol = match (req.unstretched_length_m, req.horizontal_tension_n) {
        (Some(l), None) => solve_from_length(req.span_m, req.rise_m, &params, l, None)?,
        (None, Some(h)) => solve_from_horizontal_tension(req.span_m, req.rise_m, &params, h)?,
        (Some(_), Some(_)) => {
            return Err(SolverError::invalid(
                "unstretched_length_m",
                "give unstretched_length_m or horizontal_tension_n, not both",
            )
            .into());
        }
        (None, None) => {
            return Err(SolverError::invalid(
                "unstretched_length_m",
                "missing: give unstretched_length_m or horizontal_tension_n",
            )
            .into());
        }
    };
    Ok(cable_answer(&sol, req.curve_points))
}

fn cable_answer(sol: &CableSolution, curve_points: usize) -> CableAnswer {
    let lp = sol.lowest_point();
    CableAnswer {
        span_m: sol.span_m,
        rise_m: sol.rise_m,
        horizontal_tension_n: sol.horizontal_tension_n,
        vertical_force_body_n: sol.vertical_force_body_n,
        vertical_force_anchor_n: sol.vertical_force_anchor_n(),
        unstretched_length_m: sol.unstretched_length_m,
        tension_body_n: sol.tension_body_n(),
        tension_anchor_n: sol.tension_anchor_n(),
        tension_max_n: sol.tension_max_n(),
        lowest_point: LowestPointJson {
            span_m: lp.span_m,
            rise_m: lp.rise_m,
            arc_length_m: lp.arc_length_m,
            location: lp.location.as_str().into(),
        },
        iterations: sol.iterations,
        curve_m: if curve_points >= 2 {
            sol.curve(curve_points)
                .into_iter()
                .map(|(x, z)| [x, z])
                .collect()
        } else {
            vec![]
        },
    }
}

// ---------------------------------------------------------------------------------------------
// Solutions (inverse, forward, trajectory samples)

/// The anchor command of the paper's section 2.3 for one cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AnchorJson {
    /// Anchor position in the world, m.
    pub position_m: [f64; 3],
    /// Horizontal force on the anchor (toward the body), N — equal to `H`.
    pub horizontal_force_n: f64,
    /// Vertical force on the anchor, down positive, N — `V + w L0`.
    pub vertical_force_n: f64,
    /// Azimuth of the cable's horizontal pull on the body (from the body toward the anchor),
    /// from +x counter-clockwise, deg (the paper's α).
    pub azimuth_deg: f64,
}

/// One cable of a solution on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CableJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Horizontal tension, N.
    pub horizontal_tension_n: f64,
    /// Vertical force on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// The anchor command.
    pub anchor: AnchorJson,
    /// Tension at the body end, N.
    pub tension_body_n: f64,
    /// Tension at the anchor end, N.
    pub tension_anchor_n: f64,
    /// Largest tension, N.
    pub tension_max_n: f64,
    /// Attachment point in the world, m.
    pub attachment_m: [f64; 3],
    /// Horizontal span, m.
    pub span_m: f64,
    /// Rise of the anchor above the attachment, m.
    pub rise_m: f64,
    /// Lowest point of the cable in the world, m.
    pub lowest_point_m: [f64; 3],
    /// `body`, `anchor` or `interior`.
    pub lowest_point_location: String,
    /// Winch speed `dL0/dt`, m/s (trajectories only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_rate_m_s: Option<f64>,
    /// Curve points in the world, m (if asked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curve_m: Vec<[f64; 3]>,
}

/// A configured tension limit broken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ViolationJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// `min` or `max`.
    pub limit: String,
    /// The tension compared, N.
    pub tension_n: f64,
    /// The limit, N.
    pub limit_n: f64,
    /// By how much it is broken, N.
    pub by_n: f64,
}

/// A solution on the wire (`POST /inverse`, `POST /forward`, each trajectory sample).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolutionJson {
    /// The pose.
    pub pose: PoseJson,
    /// The motion used for the inertial load.
    pub motion: MotionJson,
    /// Every cable.
    pub cables: Vec<CableJson>,
    /// Force balance residual, N.
    pub residual_n: f64,
    /// Moment balance residual, N·m.
    pub moment_residual_n_m: f64,
    /// Largest cable closure residual, m.
    pub closure_residual_m: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// True when no configured tension limit is broken.
    pub feasible: bool,
    /// Tension limits broken.
    pub violations: Vec<ViolationJson>,
}

impl SolutionJson {
    /// The wire form of a solution (with `curve_points` per cable if ≥ 2, and winch speeds).
    pub fn from_solution(s: &Solution, curve_points: usize, rates: Option<&[f64]>) -> Self {
        SolutionJson {
            pose: PoseJson::from_pose(&s.pose),
            motion: MotionJson::from_motion(&s.motion),
            cables: s
                .cables
                .iter()
                .map(|c| cable_json(c, curve_points, rates.map(|r| r[c.index])))
                .collect(),
            residual_n: s.residual_n,
            moment_residual_n_m: s.moment_residual_n_m,
            closure_residual_m: s.closure_residual_m,
            iterations: s.iterations,
            feasible: s.feasible(),
            violations: s
                .violations
                .iter()
                .map(|v| ViolationJson {
                    cable: v.cable + 1,
                    limit: v.limit.as_str().into(),
                    tension_n: v.tension_n,
                    limit_n: v.limit_n,
                    by_n: v.by_n(),
                })
                .collect(),
        }
    }
}

fn cable_json(c: &CableResult, curve_points: usize, rate: Option<f64>) -> CableJson {
    let (low, loc) = c.lowest_point_world();
    CableJson {
        cable: c.index + 1,
        unstretched_length_m: c.cable.unstretched_length_m,
        horizontal_tension_n: c.cable.horizontal_tension_n,
        vertical_force_body_n: c.cable.vertical_force_body_n,
        anchor: AnchorJson {
            position_m: a3(&c.anchor_m),
            horizontal_force_n: c.cable.horizontal_tension_n,
            vertical_force_n: c.cable.vertical_force_anchor_n(),
            azimuth_deg: c.azimuth_deg(),
        },
        tension_body_n: c.cable.tension_body_n(),
        tension_anchor_n: c.cable.tension_anchor_n(),
        tension_max_n: c.cable.tension_max_n(),
        attachment_m: a3(&c.attachment_world_m),
        span_m: c.cable.span_m,
        rise_m: c.cable.rise_m,
        lowest_point_m: a3(&low),
        lowest_point_location: loc.as_str().into(),
        length_rate_m_s: rate,
        curve_m: if curve_points >= 2 {
            c.curve_world(curve_points).iter().map(a3).collect()
        } else {
            vec![]
        },
    }
}

// ---------------------------------------------------------------------------------------------
// POST /inverse, POST /forward

/// `POST /inverse`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct InverseRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// The pose.
    pub pose: PoseJson,
    /// Velocities and accelerations (default: static).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionJson>,
    /// Curve points per cable to return (0 = none).
    #[serde(default)]
    pub curve_points: usize,
}

/// The answer of `POST /inverse` and `POST /forward`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolveAnswer {
    /// The solution.
    #[serde(flatten)]
    pub solution: SolutionJson,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}

/// `POST /inverse`.
pub fn inverse(req: &InverseRequest) -> Result<SolveAnswer, ApiError> {
    check_curve_points(req.curve_points)?;
    let sys = resolve(&req.preset, &req.system)?;
    let pose = req.pose.to_pose().map_err(|e| prefixed(e, "pose."))?;
    let motion = req.motion.unwrap_or_default().to_motion();
    let assumptions = sys.assumptions.clone();
    let mut solver = InverseSolver::new(sys).map_err(|e| prefixed(e, "system."))?;
    let sol = solver.solve(&pose, &motion)?;
    Ok(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, None),
        assumptions,
    })
}

/// `POST /forward`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ForwardRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// Unstretched length of every cable, m (e.g. from the winch encoders).
    pub unstretched_lengths_m: Vec<f64>,
    /// Start of the search (default: the system's home pose). The answer is the equilibrium
    /// connected to it; others may exist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pose: Option<PoseJson>,
    /// Curve points per cable to return (0 = none).
    #[serde(default)]
    pub curve_points: usize,
}

/// `POST /forward`.
pub fn forward(req: &ForwardRequest) -> Result<SolveAnswer, ApiError> {
    check_curve_points(req.curve_points)?;
    let sys = resolve(&req.preset, &req.system)?;
    let init = match &req.initial_pose {
        Some(p) => Some(p.to_pose().map_err(|e| prefixed(e, "initial_pose."))?),
        None => None,
    };
    let assumptions = sys.assumptions.clone();
    let mut solver = ForwardSolver::new(sys).map_err(|e| prefixed(e, "system."))?;
    let sol = solver.solve(&req.unstretched_lengths_m, init.as_ref())?;
    Ok(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, None),
        assumptions,
    })
}

// ---------------------------------------------------------------------------------------------
// POST /trajectory

/// A waypoint or a sample: a pose at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TimedPoseJson {
    /// Time, s.
    pub t_s: f64,
    /// Position of the centre of mass, m.
    pub position_m: [f64; 3],
    /// Orientation (default identity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<OrientationJson>,
}

fn default_center() -> [f64; 3] {
    [0.0; 3]
}

/// A trajectory on the wire, by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryJson {
    /// The paper's circle: horizontal, around a vertical axis through `center_m`.
    Circle {
        /// Centre, m (default the origin).
        #[serde(default = "default_center")]
        center_m: [f64; 3],
        /// Radius, m.
        radius_m: f64,
        /// Angular velocity about +z, rad/s.
        angular_velocity_rad_s: f64,
        /// Angle at t = 0 from +x, deg (default 0).
        #[serde(default)]
        start_angle_deg: f64,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
        /// Fixed orientation (default identity).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        orientation: Option<OrientationJson>,
    },
    /// Waypoints joined by a smooth quintic time law (rest at every waypoint).
    Waypoints {
        /// At least two, with increasing `t_s`.
        waypoints: Vec<TimedPoseJson>,
        /// Sampling step, s.
        step_s: f64,
    },
    /// Poses as sampled (motion by central differences).
    Samples {
        /// Increasing `t_s`.
        samples: Vec<TimedPoseJson>,
    },
    /// The feed tracking a source across the sky (needs a system with a reflector and a site).
    Track {
        /// The source (ICRS, J2000).
        source: SourceJson,
        /// Start of the track, UTC (`2026-12-12T22:00:00Z`).
        start_utc: String,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
        /// UT1 − UTC, s (default 0).
        #[serde(default)]
        ut1_minus_utc_s: f64,
        /// Polar motion `[x, y]`, arcsec (default 0).
        #[serde(default)]
        polar_motion_arcsec: [f64; 2],
    },
    /// The feed on the system's focal sphere, zenith angle swept at constant rate at one
    /// azimuth (needs a system with a reflector).
    FocalArc {
        /// Azimuth of the source from north through east, deg.
        azimuth_deg: f64,
        /// Zenith angle at the start, deg.
        zenith_start_deg: f64,
        /// Zenith angle at the end, deg.
        zenith_end_deg: f64,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
    },
}

/// A source in the ICRS (J2000).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SourceJson {
    /// Right ascension, deg.
    pub ra_deg: f64,
    /// Declination, deg.
    pub dec_deg: f64,
    /// A name, for display.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

fn timed(list: &[TimedPoseJson], field: &str) -> Result<Vec<TimedPose>, SolverError> {
    list.iter()
        .enumerate()
        .map(|(k, p)| {
            let pose = PoseJson {
                position_m: p.position_m,
                orientation: p.orientation.clone(),
            }
            .to_pose()
            .map_err(|e| prefixed(e, &format!("trajectory.{field}[{k}].")))?;
            Ok(TimedPose { t_s: p.t_s, pose })
        })
        .collect()
}

impl TrajectoryJson {
    /// The trajectory for `system`.
    pub fn to_trajectory(&self, system: &System) -> Result<Trajectory, SolverError> {
        let t = match self {
            TrajectoryJson::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s,
                start_angle_deg,
                duration_s,
                step_s,
                orientation,
            } => Trajectory::Circle {
                center_m: v3(*center_m),
                radius_m: *radius_m,
                angular_velocity_rad_s: *angular_velocity_rad_s,
                start_angle_rad: start_angle_deg.to_radians(),
                duration_s: *duration_s,
                step_s: *step_s,
                orientation: match orientation {
                    Some(o) => o.to_quaternion().map_err(|e| prefixed(e, "trajectory."))?,
                    None => UnitQuaternion::identity(),
                },
            },
            TrajectoryJson::Waypoints { waypoints, step_s } => Trajectory::Waypoints {
                points: timed(waypoints, "waypoints")?,
                step_s: *step_s,
            },
            TrajectoryJson::Samples { samples } => Trajectory::Samples {
                samples: timed(samples, "samples")?,
            },
            TrajectoryJson::Track {
                source,
                start_utc,
                duration_s,
                step_s,
                ut1_minus_utc_s,
                polar_motion_arcsec,
            } => {
                let (Some(reflector), Some(site)) = (system.reflector.clone(), system.site.clone())
                else {
                    return Err(SolverError::invalid(
                        "trajectory.type",
                        "track needs a system with a reflector and a site",
                    ));
                };
                crate::error::finite("trajectory.source.ra_deg", source.ra_deg)?;
                crate::error::finite("trajectory.source.dec_deg", source.dec_deg)?;
                if source.dec_deg.abs() > 90.0 {
                    return Err(SolverError::invalid(
                        "trajectory.source.dec_deg",
                        "must be within [-90, 90]",
                    ));
                }
                crate::error::finite("trajectory.ut1_minus_utc_s", *ut1_minus_utc_s)?;
                for x in polar_motion_arcsec {
                    crate::error::finite("trajectory.polar_motion_arcsec", *x)?;
                }
                Trajectory::Track {
                    reflector,
                    site,
                    source: crate::sky::Source {
                        ra_deg: source.ra_deg,
                        dec_deg: source.dec_deg,
                    },
                    start: crate::sky::Utc::parse(start_utc, "trajectory.start_utc")?,
                    eop: crate::sky::EarthOrientation {
                        ut1_minus_utc_s: *ut1_minus_utc_s,
                        polar_x_arcsec: polar_motion_arcsec[0],
                        polar_y_arcsec: polar_motion_arcsec[1],
                    },
                    duration_s: *duration_s,
                    step_s: *step_s,
                }
            }
            TrajectoryJson::FocalArc {
                azimuth_deg,
                zenith_start_deg,
                zenith_end_deg,
                duration_s,
                step_s,
            } => {
                let Some(reflector) = system.reflector.clone() else {
                    return Err(SolverError::invalid(
                        "trajectory.type",
                        "focal_arc needs a system with a reflector",
                    ));
                };
                let max = reflector.max_zenith_deg;
                for (name, z) in [
                    ("zenith_start_deg", zenith_start_deg),
                    ("zenith_end_deg", zenith_end_deg),
                ] {
                    if !(0.0..=max).contains(z) {
                        return Err(SolverError::invalid(
                            format!("trajectory.{name}"),
                            format!("must be within [0, {max}]° (the reflector's zenith limit)"),
                        ));
                    }
                }
                Trajectory::FocalArc {
                    reflector,
                    azimuth_rad: azimuth_deg.to_radians(),
                    zenith_start_rad: zenith_start_deg.to_radians(),
                    zenith_end_rad: zenith_end_deg.to_radians(),
                    duration_s: *duration_s,
                    step_s: *step_s,
                }
            }
        };
        t.validate()?;
        Ok(t)
    }

    /// The wire form of a trajectory.
    pub fn from_trajectory(t: &Trajectory) -> Self {
        let tp = |l: &[TimedPose]| {
            l.iter()
                .map(|p| {
                    let j = PoseJson::from_pose(&p.pose);
                    TimedPoseJson {
                        t_s: p.t_s,
                        position_m: j.position_m,
                        orientation: j.orientation,
                    }
                })
                .collect()
        };
        match t {
            Trajectory::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s,
                start_angle_rad,
                duration_s,
                step_s,
                orientation,
            } => TrajectoryJson::Circle {
                center_m: a3(center_m),
                radius_m: *radius_m,
                angular_velocity_rad_s: *angular_velocity_rad_s,
                start_angle_deg: start_angle_rad.to_degrees(),
                duration_s: *duration_s,
                step_s: *step_s,
                orientation: Some(OrientationJson {
                    quaternion_wxyz: Some([
                        orientation.w,
                        orientation.i,
                        orientation.j,
                        orientation.k,
                    ]),
                    ..Default::default()
                }),
            },
            Trajectory::Waypoints { points, step_s } => TrajectoryJson::Waypoints {
                waypoints: tp(points),
                step_s: *step_s,
            },
            Trajectory::Samples { samples } => TrajectoryJson::Samples {
                samples: tp(samples),
            },
            Trajectory::Track {
                source,
                start,
                eop,
                duration_s,
                step_s,
                ..
            } => TrajectoryJson::Track {
                source: SourceJson {
                    ra_deg: source.ra_deg,
                    dec_deg: source.dec_deg,
                    name: None,
                },
                start_utc: start.to_iso(),
                duration_s: *duration_s,
                step_s: *step_s,
                ut1_minus_utc_s: eop.ut1_minus_utc_s,
                polar_motion_arcsec: [eop.polar_x_arcsec, eop.polar_y_arcsec],
            },
            Trajectory::FocalArc {
                azimuth_rad,
                zenith_start_rad,
                zenith_end_rad,
                duration_s,
                step_s,
                ..
            } => TrajectoryJson::FocalArc {
                azimuth_deg: azimuth_rad.to_degrees(),
                zenith_start_deg: zenith_start_rad.to_degrees(),
                zenith_end_deg: zenith_end_rad.to_degrees(),
                duration_s: *duration_s,
                step_s: *step_s,
            },
        }
    }
}

/// `POST /trajectory`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TrajectoryRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// The trajectory with its sampling.
    pub trajectory: TrajectoryJson,
    /// `compact` (default): per sample the time series a controller follows (lengths, winch
    /// speeds, forces at both ends, anchor commands); `full`: each sample's full solution, as
    /// `POST /inverse` answers it.
    #[serde(default)]
    pub detail: Detail,
    /// Curve points per cable and sample (0 = none; `full` detail only).
    #[serde(default)]
    pub curve_points: usize,
}

/// How much each trajectory sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Detail {
    /// The time series per cable.
    #[default]
    Compact,
    /// The full solution per sample.
    Full,
}

/// One cable of a compact trajectory sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SampleCableJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Winch speed `dL0/dt`, m/s (absent when no neighbouring sample was solved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_rate_m_s: Option<f64>,
    /// Horizontal tension (= horizontal force on the anchor), N.
    pub horizontal_tension_n: f64,
    /// Vertical force on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force on the anchor, down positive, N.
    pub anchor_vertical_force_n: f64,
    /// Azimuth of the horizontal force (paper's α), deg.
    pub anchor_azimuth_deg: f64,
    /// Largest tension along the cable (at one of its ends), N.
    pub tension_max_n: f64,
}

/// The compact solution of a trajectory sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CompactSolutionJson {
    /// Pose: position and `quaternion_wxyz`.
    pub pose: PoseJson,
    /// Motion of the sample.
    pub motion: MotionJson,
    /// Every cable.
    pub cables: Vec<SampleCableJson>,
    /// Force balance residual, N.
    pub residual_n: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// True when no configured tension limit is broken.
    pub feasible: bool,
    /// Tension limits broken.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<ViolationJson>,
}

/// What a sample carries besides its time and status.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum SampleBody {
    /// `detail: compact`.
    Compact(CompactSolutionJson),
    /// `detail: full`.
    Full(SolutionJson),
    /// No solution at this sample.
    Failed {
        /// The pose asked for.
        pose_requested: PoseJson,
        /// Why there is no solution.
        error: ErrorDetail,
    },
}

/// One sample of a trajectory answer. A sample that cannot be solved carries its own `status`
/// and `error` instead of failing the request.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SampleJson {
    /// Time, s.
    pub t_s: f64,
    /// `ok` (solved, limits kept), `limits` (solved, a tension limit broken), `infeasible`
    /// (some cable would have to push), `not_observable` (a track's source beyond the zenith
    /// limit) or `error` (no equilibrium found, or bad geometry).
    pub status: &'static str,
    /// For a `track`: where the source is and how the cabin follows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky: Option<SkyJson>,
    /// The solution or the error.
    #[serde(flatten)]
    pub body: SampleBody,
}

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

impl SampleJson {
    /// The wire form of a solved sample.
    pub fn from_sample(s: &Sample, detail: Detail, curve_points: usize) -> Self {
        let rates = s.length_rates_m_s.as_deref();
        let sky = s.sky.map(|(az, el)| sky_json(az, el, &s.pose));
        match &s.result {
            Ok(sol) => SampleJson {
                t_s: s.t_s,
                sky,
                status: if sol.feasible() { "ok" } else { "limits" },
                body: match detail {
                    Detail::Full => {
                        SampleBody::Full(SolutionJson::from_solution(sol, curve_points, rates))
                    }
                    Detail::Compact => SampleBody::Compact(compact(sol, rates)),
                },
            },
            Err(e) => SampleJson {
                t_s: s.t_s,
                sky,
                status: match e {
                    SolverError::Infeasible { .. } => "infeasible",
                    SolverError::NotObservable { .. } => "not_observable",
                    _ => "error",
                },
                body: SampleBody::Failed {
                    pose_requested: PoseJson::from_pose(&s.pose),
                    error: ApiError::Solver(e.clone()).body().error,
                },
            },
        }
    }
}

fn compact(sol: &Solution, rates: Option<&[f64]>) -> CompactSolutionJson {
    let q = sol.pose.orientation;
    CompactSolutionJson {
        pose: PoseJson {
            position_m: a3(&sol.pose.position_m),
            orientation: Some(OrientationJson {
                quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
                ..Default::default()
            }),
        },
        motion: MotionJson::from_motion(&sol.motion),
        cables: sol
            .cables
            .iter()
            .map(|c| SampleCableJson {
                cable: c.index + 1,
                unstretched_length_m: c.cable.unstretched_length_m,
                length_rate_m_s: rates.map(|r| r[c.index]),
                horizontal_tension_n: c.cable.horizontal_tension_n,
                vertical_force_body_n: c.cable.vertical_force_body_n,
                anchor_vertical_force_n: c.cable.vertical_force_anchor_n(),
                anchor_azimuth_deg: c.azimuth_deg(),
                tension_max_n: c.cable.tension_max_n(),
            })
            .collect(),
        residual_n: sol.residual_n,
        iterations: sol.iterations,
        feasible: sol.feasible(),
        violations: sol
            .violations
            .iter()
            .map(|v| ViolationJson {
                cable: v.cable + 1,
                limit: v.limit.as_str().into(),
                tension_n: v.tension_n,
                limit_n: v.limit_n,
                by_n: v.by_n(),
            })
            .collect(),
    }
}

/// Running totals of a trajectory: what `POST /trajectory` reports after its samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TrajectorySummary {
    /// Number of samples.
    pub sample_count: usize,
    /// Samples that could not be solved (`infeasible` or `error`).
    pub failed_samples: usize,
    /// Samples breaking a tension limit.
    pub limit_samples: usize,
    /// Per cable, the largest `|dL0/dt|` over the trajectory, m/s.
    pub max_length_rate_m_s: Vec<f64>,
    /// Per cable, the smallest and largest end tension over the solved samples, N.
    pub tension_range_n: Vec<[f64; 2]>,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}

impl TrajectorySummary {
    fn new(cables: usize, assumptions: Vec<String>) -> Self {
        Self {
            sample_count: 0,
            failed_samples: 0,
            limit_samples: 0,
            max_length_rate_m_s: vec![0.0; cables],
            tension_range_n: vec![[f64::INFINITY, 0.0]; cables],
            assumptions,
        }
    }

    fn add(&mut self, s: &Sample) {
        self.sample_count += 1;
        let Ok(sol) = &s.result else {
            self.failed_samples += 1;
            return;
        };
        if !sol.feasible() {
            self.limit_samples += 1;
        }
        for c in &sol.cables {
            let i = c.index;
            if let Some(r) = s.length_rates_m_s.as_ref().map(|r| r[i]) {
                self.max_length_rate_m_s[i] = self.max_length_rate_m_s[i].max(r.abs());
            }
            let r = &mut self.tension_range_n[i];
            let (tb, ta) = (c.cable.tension_body_n(), c.cable.tension_anchor_n());
            r[0] = r[0].min(tb.min(ta));
            r[1] = r[1].max(tb.max(ta));
        }
    }

    fn finish(mut self) -> Self {
        for r in &mut self.tension_range_n {
            if !r[0].is_finite() {
                *r = [0.0, 0.0];
            }
        }
        self
    }
}

/// A trajectory being solved, sample by sample (for streaming).
pub struct TrajectoryStream {
    run: TrajectoryRun,
    detail: Detail,
    curve_points: usize,
    summary: TrajectorySummary,
}

impl TrajectoryStream {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.run.len()
    }
    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }
    /// The totals over the samples read so far.
    pub fn summary(&self) -> TrajectorySummary {
        self.summary.clone().finish()
    }
}

impl Iterator for TrajectoryStream {
    type Item = SampleJson;
    fn next(&mut self) -> Option<SampleJson> {
        let s = self.run.next()?;
        self.summary.add(&s);
        Some(SampleJson::from_sample(&s, self.detail, self.curve_points))
    }
}

/// Starts `POST /trajectory`: validates everything and checks the sample limit, then solves as
/// the stream is read.
pub fn trajectory_stream(req: &TrajectoryRequest) -> Result<TrajectoryStream, ApiError> {
    check_curve_points(req.curve_points)?;
    let sys = resolve(&req.preset, &req.system)?;
    let traj = req.trajectory.to_trajectory(&sys)?;
    let n = traj.len();
    if n > MAX_TRAJECTORY_SAMPLES {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: MAX_TRAJECTORY_SAMPLES,
        });
    }
    let summary = TrajectorySummary::new(sys.cables.len(), sys.assumptions.clone());
    let run = TrajectoryRun::new(sys, traj).map_err(|e| prefixed(e, "system."))?;
    Ok(TrajectoryStream {
        run,
        detail: req.detail,
        curve_points: req.curve_points,
        summary,
    })
}

/// Output formats of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// One JSON document: `{"samples": [...], "sample_count", …}` (the summary after the
    /// samples, so it streams too).
    Json,
    /// One sample per line.
    Ndjson,
    /// One row per sample and cable, after a header row.
    Csv,
}

/// Encodes trajectory samples in one of the [`TrajectoryFormat`]s, piece by piece (so a caller
/// can solve on one thread and encode on another).
#[derive(Debug, Clone)]
pub struct TrajectoryEncoder {
    format: TrajectoryFormat,
    first: bool,
}

impl TrajectoryEncoder {
    /// An encoder; [`TrajectoryEncoder::start`] writes the opening.
    pub fn new(format: TrajectoryFormat) -> Self {
        Self {
            format,
            first: true,
        }
    }

    /// The opening (`{"samples":[` for JSON, the header row for CSV).
    pub fn start(&mut self, buf: &mut Vec<u8>) {
        match self.format {
            TrajectoryFormat::Json => buf.extend_from_slice(b"{\"samples\":["),
            TrajectoryFormat::Csv => {
                buf.extend_from_slice(CSV_HEADER.as_bytes());
                buf.push(b'\n');
            }
            TrajectoryFormat::Ndjson => {}
        }
    }

    /// One sample.
    pub fn sample(&mut self, buf: &mut Vec<u8>, s: &SampleJson) {
        match self.format {
            TrajectoryFormat::Json => {
                if !self.first {
                    buf.push(b',');
                }
                // Serialising our own types into memory cannot fail.
                let _ = serde_json::to_writer(&mut *buf, s);
            }
            TrajectoryFormat::Ndjson => {
                let _ = serde_json::to_writer(&mut *buf, s);
                buf.push(b'\n');
            }
            TrajectoryFormat::Csv => csv_rows(s, buf),
        }
        self.first = false;
    }

    /// The closing: for JSON, the summary's fields after the samples.
    pub fn finish(&mut self, buf: &mut Vec<u8>, summary: &TrajectorySummary) {
        if self.format != TrajectoryFormat::Json {
            return;
        }
        buf.extend_from_slice(b"]");
        if let Ok(serde_json::Value::Object(map)) = serde_json::to_value(summary) {
            for (k, v) in map {
                buf.push(b',');
                let _ = serde_json::to_writer(&mut *buf, &k);
                buf.push(b':');
                let _ = serde_json::to_writer(&mut *buf, &v);
            }
        }
        buf.extend_from_slice(b"}\n");
    }
}

/// Writes a trajectory in `format` to `out` as it is solved, in pieces of about `chunk_bytes`
/// (each handed to `out` whole). Stops early (returning `false`) if `out` returns `false`.
pub fn write_trajectory(
    mut stream: TrajectoryStream,
    format: TrajectoryFormat,
    chunk_bytes: usize,
    out: &mut dyn FnMut(Vec<u8>) -> bool,
) -> bool {
    let mut enc = TrajectoryEncoder::new(format);
    let fresh = || Vec::with_capacity(chunk_bytes.min(1 << 24) + 8192);
    let mut buf = fresh();
    enc.start(&mut buf);
    for s in stream.by_ref() {
        enc.sample(&mut buf, &s);
        if buf.len() >= chunk_bytes && !out(std::mem::replace(&mut buf, fresh())) {
            return false;
        }
    }
    enc.finish(&mut buf, &stream.summary());
    buf.is_empty() || out(buf)
}

/// `POST /trajectory`, the whole JSON answer at once (as a JSON value).
pub fn trajectory(req: &TrajectoryRequest) -> Result<serde_json::Value, ApiError> {
    let stream = trajectory_stream(req)?;
    let mut bytes = Vec::new();
    write_trajectory(stream, TrajectoryFormat::Json, usize::MAX, &mut |b| {
        bytes.extend_from_slice(&b);
        true
    });
    serde_json::from_slice(&bytes).map_err(|e| ApiError::MalformedJson(e.to_string()))
}

/// Header of the CSV form of a trajectory: one row per sample and cable.
pub const CSV_HEADER: &str = "t_s,status,cable,x_m,y_m,z_m,unstretched_length_m,length_rate_m_s,horizontal_tension_n,vertical_force_body_n,anchor_vertical_force_n,anchor_azimuth_deg,tension_max_n";

/// Appends the CSV rows of one sample; a failed sample gives one row with empty cable fields.
pub fn csv_rows(s: &SampleJson, out: &mut Vec<u8>) {
    use std::io::Write;
    let (pos, cables): (_, Vec<_>) = match &s.body {
        SampleBody::Compact(c) => (
            c.pose.position_m,
            c.cables
                .iter()
                .map(|k| {
                    (
                        k.cable,
                        k.unstretched_length_m,
                        k.length_rate_m_s,
                        k.horizontal_tension_n,
                        k.vertical_force_body_n,
                        k.anchor_vertical_force_n,
                        k.anchor_azimuth_deg,
                        k.tension_max_n,
                    )
                })
                .collect(),
        ),
        SampleBody::Full(f) => (
            f.pose.position_m,
            f.cables
                .iter()
                .map(|k| {
                    (
                        k.cable,
                        k.unstretched_length_m,
                        k.length_rate_m_s,
                        k.horizontal_tension_n,
                        k.vertical_force_body_n,
                        k.anchor.vertical_force_n,
                        k.anchor.azimuth_deg,
                        k.tension_max_n,
                    )
                })
                .collect(),
        ),
        SampleBody::Failed { pose_requested, .. } => {
            let p = pose_requested.position_m;
            let _ = writeln!(
                out,
                "{},{},,{},{},{},,,,,,,",
                s.t_s, s.status, p[0], p[1], p[2]
            );
            return;
        }
    };
    for (n, l, r, h, v, va, az, tm) in cables {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.t_s,
            s.status,
            n,
            pos[0],
            pos[1],
            pos[2],
            l,
            r.map(|r| r.to_string()).unwrap_or_default(),
            h,
            v,
            va,
            az,
            tm
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Presets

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

/// `GET /presets/{name}`.
pub fn preset(name: &str) -> Result<PresetJson, ApiError> {
    let p = presets::preset(name)?;
    Ok(PresetJson {
        name: p.system.name.clone(),
        description: p.system.description.clone(),
        system: SystemJson::from_system(&p.system),
        default_trajectory: TrajectoryJson::from_trajectory(&p.default_trajectory),
        assumptions: p.system.assumptions.clone(),
    })
}

/// `GET /presets`: every preset.
pub fn presets() -> Vec<PresetJson> {
    presets::NAMES
        .iter()
        .filter_map(|n| preset(n).ok())
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The live stream (GET /live, WebSocket): messages, documented in docs/live.md.

/// One cable in a live frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FrameCableJson {
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Winch speed since the previous frame, m/s.
    pub length_rate_m_s: f64,
    /// Horizontal tension (= horizontal force on the anchor), N.
    pub horizontal_tension_n: f64,
    /// Vertical force on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force on the anchor, down positive, N.
    pub anchor_vertical_force_n: f64,
    /// Azimuth of the horizontal force, from +x counter-clockwise, deg.
    pub anchor_azimuth_deg: f64,
    /// Tension at the body end, N.
    pub tension_body_n: f64,
    /// Tension at the anchor end, N.
    pub tension_anchor_n: f64,
    /// Attachment point in the world, m (the anchor is in the `hello` message's system).
    pub attachment_m: [f64; 3],
    /// False when this cable breaks a configured tension limit.
    pub within_limits: bool,
}

/// A live frame: the scenario's state at scenario time `t_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FrameJson {
    /// Frame counter of the run (increases by one per computed frame; a client that skips
    /// frames sees gaps).
    pub seq: u64,
    /// Scenario this frame belongs to (changes when a client sets a new scenario).
    pub scenario_id: u64,
    /// Scenario time, s.
    pub t_s: f64,
    /// UTC time the frame was computed, ms since the Unix epoch (for lag measurements).
    pub wall_ms: f64,
    /// Clock speed factor.
    pub speed: f64,
    /// True while the clock is paused.
    pub paused: bool,
    /// `ok`, `limits` (a tension limit broken), `infeasible` or `error`.
    pub status: String,
    /// Why there is no solution (when `status` is `infeasible` or `error`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Body position, m.
    pub position_m: [f64; 3],
    /// Body orientation `[w, x, y, z]`.
    pub quaternion_wxyz: [f64; 4],
    /// Every cable (empty when there is no solution).
    pub cables: Vec<FrameCableJson>,
    /// For a track: the scenario time as UTC.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub utc: Option<String>,
    /// For a track: where the source is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sky: Option<SkyJson>,
}

impl FrameJson {
    /// Builds a frame from a solve at `t_s` (`prev` = the previous frame's lengths and time, for
    /// the winch speeds).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        seq: u64,
        scenario_id: u64,
        t_s: f64,
        wall_ms: f64,
        speed: f64,
        paused: bool,
        pose: &Pose,
        result: &Result<Solution, SolverError>,
        prev: Option<(f64, &[f64])>,
    ) -> Self {
        let q = pose.orientation;
        let mut f = FrameJson {
            seq,
            scenario_id,
            t_s,
            wall_ms,
            speed,
            paused,
            status: "ok".into(),
            error: None,
            position_m: a3(&pose.position_m),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
            cables: vec![],
            utc: None,
            sky: None,
        };
        match result {
            Ok(sol) => {
                if !sol.feasible() {
                    f.status = "limits".into();
                }
                f.cables = sol
                    .cables
                    .iter()
                    .map(|c| {
                        let l = c.cable.unstretched_length_m;
                        let rate = match prev {
                            Some((tp, lp)) if t_s != tp && lp.len() > c.index => {
                                (l - lp[c.index]) / (t_s - tp)
                            }
                            _ => 0.0,
                        };
                        FrameCableJson {
                            unstretched_length_m: l,
                            length_rate_m_s: rate,
                            horizontal_tension_n: c.cable.horizontal_tension_n,
                            vertical_force_body_n: c.cable.vertical_force_body_n,
                            anchor_vertical_force_n: c.cable.vertical_force_anchor_n(),
                            anchor_azimuth_deg: c.azimuth_deg(),
                            tension_body_n: c.cable.tension_body_n(),
                            tension_anchor_n: c.cable.tension_anchor_n(),
                            attachment_m: a3(&c.attachment_world_m),
                            within_limits: !sol.violations.iter().any(|v| v.cable == c.index),
                        }
                    })
                    .collect();
            }
            Err(e) => {
                f.status = match e {
                    SolverError::Infeasible { .. } => "infeasible",
                    SolverError::NotObservable { .. } => "not_observable",
                    _ => "error",
                }
                .into();
                f.error = Some(e.to_string());
            }
        }
        f
    }
}

fn sky_json(az: f64, el: f64, pose: &Pose) -> SkyJson {
    let zen = 90.0 - el.to_degrees();
    let robot = crate::rotation::tilt_rad(&pose.orientation).to_degrees();
    SkyJson {
        azimuth_deg: az.to_degrees(),
        elevation_deg: el.to_degrees(),
        zenith_deg: zen,
        robot_tilt_deg: robot,
        rotator_tilt_deg: (zen - robot).max(0.0),
    }
}

/// What a live client is told when it connects and whenever the scenario changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScenarioJson {
    /// Scenario id (as in frames).
    pub scenario_id: u64,
    /// Preset name.
    pub preset: String,
    /// The system (anchors, attachments, reflector…), for drawing.
    pub system: SystemJson,
    /// The trajectory being run (it loops).
    pub trajectory: TrajectoryJson,
    /// Its duration, s.
    pub duration_s: f64,
    /// Assumed numbers of the system.
    pub assumptions: Vec<String>,
}

/// A control message from a live client, by `op`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControlJson {
    /// Stop the clock (all clients).
    Pause {
        /// Bearer token, when the server requires one for changes.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Restart the clock.
    Resume {
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Set the clock's speed factor (0 < factor ≤ 100 000).
    Speed {
        /// Scenario seconds per wall-clock second.
        factor: f64,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Jump to scenario time `t_s` (within the trajectory's duration).
    Seek {
        /// Scenario time, s.
        t_s: f64,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Set this client's frame rate (default 30 Hz, at most 60).
    Subscribe {
        /// Frames per second.
        rate_hz: f64,
    },
    /// Run another preset and trajectory (all clients see it).
    Scenario {
        /// Preset name.
        preset: String,
        /// Trajectory (default: the preset's own).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        trajectory: Option<TrajectoryJson>,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
}

impl ControlJson {
    /// The op's name.
    pub fn op(&self) -> &'static str {
        match self {
            ControlJson::Pause { .. } => "pause",
            ControlJson::Resume { .. } => "resume",
            ControlJson::Speed { .. } => "speed",
            ControlJson::Seek { .. } => "seek",
            ControlJson::Subscribe { .. } => "subscribe",
            ControlJson::Scenario { .. } => "scenario",
        }
    }
    /// The token sent with the message, if any.
    pub fn token(&self) -> Option<&str> {
        match self {
            ControlJson::Pause { token }
            | ControlJson::Resume { token }
            | ControlJson::Speed { token, .. }
            | ControlJson::Seek { token, .. }
            | ControlJson::Scenario { token, .. } => token.as_deref(),
            ControlJson::Subscribe { .. } => None,
        }
    }
}

/// The live clock's state, as acknowledgements report it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ClockJson {
    /// Scenario time, s.
    pub t_s: f64,
    /// Speed factor.
    pub speed: f64,
    /// Paused?
    pub paused: bool,
    /// Current scenario.
    pub scenario_id: u64,
    /// This client's frame rate, Hz.
    pub rate_hz: f64,
}

/// A message from the server on the live stream, by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// The scenario: sent first, and again whenever it changes.
    Scenario(Box<ScenarioJson>),
    /// A frame.
    Frame(FrameJson),
    /// A control message was applied.
    Ack {
        /// Its op.
        op: String,
        /// The clock after it.
        clock: ClockJson,
    },
    /// A control message was refused.
    Error {
        /// The op, when it could be read.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        op: Option<String>,
        /// Why.
        error: ErrorDetail,
    },
}

/// Builds the scenario description for a preset and trajectory.
pub fn scenario(
    scenario_id: u64,
    preset_name: &str,
    trajectory: Option<&TrajectoryJson>,
) -> Result<(ScenarioJson, System, Trajectory), ApiError> {
    let p = presets::preset(preset_name)?;
    let traj = match trajectory {
        Some(t) => t.to_trajectory(&p.system)?,
        None => p.default_trajectory.clone(),
    };
    let duration = traj.time(traj.len().saturating_sub(1)) - traj.time(0);
    Ok((
        ScenarioJson {
            scenario_id,
            preset: p.system.name.clone(),
            system: SystemJson::from_system(&p.system),
            trajectory: TrajectoryJson::from_trajectory(&traj),
            duration_s: duration,
            assumptions: p.system.assumptions.clone(),
        },
        p.system,
        traj,
    ))
}

/// A live scenario being run: the clock-driven solve shared by the server's live stream and the
/// viewer's offline mode (so both produce the same frames).
pub struct LiveRun {
    /// The scenario description (sent to clients).
    pub scenario: ScenarioJson,
    trajectory: Trajectory,
    solver: InverseSolver,
    /// Scenario time of the trajectory's first sample, s.
    pub start_s: f64,
    prev: Option<(f64, Vec<f64>)>,
    seq: u64,
}

impl LiveRun {
    /// Runs `preset` along `trajectory` (default: the preset's own).
    pub fn new(
        scenario_id: u64,
        preset: &str,
        trajectory: Option<&TrajectoryJson>,
    ) -> Result<Self, ApiError> {
        let (scenario, system, trajectory) = scenario(scenario_id, preset, trajectory)?;
        let start_s = trajectory.time(0);
        Ok(Self {
            scenario,
            trajectory,
            solver: InverseSolver::new(system)?,
            start_s,
            prev: None,
            seq: 0,
        })
    }

    /// `t` folded into the trajectory's time span (the run loops).
    pub fn wrap(&self, t: f64) -> f64 {
        let d = self.scenario.duration_s;
        if d > 0.0 {
            self.start_s + (t - self.start_s).rem_euclid(d)
        } else {
            self.start_s
        }
    }

    /// Solves the scenario at time `t` (folded with [`LiveRun::wrap`]) and builds the frame.
    pub fn frame(&mut self, t: f64, wall_ms: f64, speed: f64, paused: bool) -> FrameJson {
        let t = self.wrap(t);
        let (pose, motion) = self.trajectory.at(t);
        let (result, sky) =
            crate::trajectory::solve_at(&mut self.solver, &self.trajectory, t, &pose, &motion);
        self.seq += 1;
        let prev = self
            .prev
            .as_ref()
            .filter(|(tp, _)| *tp < t)
            .map(|(tp, l)| (*tp, l.as_slice()));
        let frame = FrameJson::new(
            self.seq,
            self.scenario.scenario_id,
            t,
            wall_ms,
            speed,
            paused,
            &pose,
            &result,
            prev,
        );
        if let Ok(sol) = &result
            && self.prev.as_ref().is_none_or(|p| p.0 != t)
        {
            self.prev = Some((t, sol.unstretched_lengths_m()));
        }
        let mut frame = frame;
        if let (Some((az, el)), crate::trajectory::Trajectory::Track { start, .. }) =
            (sky, &self.trajectory)
        {
            frame.utc = Some(start.plus_seconds(t).to_iso());
            frame.sky = Some(sky_json(az, el, &pose));
        }
        frame
    }

    /// Frames computed so far.
    pub fn seq(&self) -> u64 {
        self.seq
    }
}

// ---------------------------------------------------------------------------------------------
// Sky: the default live run, the catalogue, the workspace map

/// `now` as UTC from milliseconds since the Unix epoch.
pub fn utc_from_unix_ms(ms: f64) -> crate::sky::Utc {
    crate::sky::Utc {
        jd1: 2_440_587.5,
        jd2: ms / 86_400_000.0,
    }
}

/// A track of the catalogue source best placed at `now` (nearest the zenith) for a preset with a
/// site and a reflector, for as long as it stays observable (at most `max_s`). `None` when the
/// preset has no site, or no catalogue source is up.
pub fn best_track(
    preset_name: &str,
    now: crate::sky::Utc,
    max_s: f64,
    step_s: f64,
) -> Option<(String, TrajectoryJson)> {
    let p = presets::preset(preset_name).ok()?;
    let (site, refl) = (p.system.site.as_ref()?, p.system.reflector.as_ref()?);
    let (name, src, _) = crate::sky::best_source(site, now, refl.max_zenith_deg - 0.5)?;
    let dur = crate::sky::observable_for(site, now, src, refl.max_zenith_deg, 60.0, max_s);
    let dur = (dur / step_s).floor() * step_s;
    Some((
        name.to_string(),
        TrajectoryJson::Track {
            source: SourceJson {
                ra_deg: src.ra_deg,
                dec_deg: src.dec_deg,
                name: Some(name.to_string()),
            },
            start_utc: now.to_iso(),
            duration_s: dur.max(step_s),
            step_s,
            ut1_minus_utc_s: 0.0,
            polar_motion_arcsec: [0.0, 0.0],
        },
    ))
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

/// The built-in source catalogue (positions rounded; an assumption to check before real use).
pub fn catalogue() -> Vec<CatalogueEntry> {
    crate::sky::CATALOGUE
        .iter()
        .map(|&(n, ra, dec)| CatalogueEntry {
            name: n.into(),
            ra_deg: ra,
            dec_deg: dec,
        })
        .collect()
}

/// One point of the workspace map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct WorkspacePoint {
    /// Source azimuth, from north through east, deg.
    pub azimuth_deg: f64,
    /// Source zenith angle, deg.
    pub zenith_deg: f64,
    /// All cables in tension and within their configured limits.
    pub feasible: bool,
    /// Smallest distance of any cable's end tensions to its limits (or to zero tension without
    /// limits), N; negative when a limit is broken.
    pub margin_n: Option<f64>,
    /// Cable (from 1) with the smallest margin.
    pub critical_cable: Option<usize>,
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

/// The workspace map of a preset with a reflector: a grid over azimuth × zenith angle (cabin
/// tilted toward the source as when tracking), each point solved.
pub fn workspace(
    name: &str,
    azimuth_step_deg: f64,
    zenith_step_deg: f64,
) -> Result<WorkspaceJson, ApiError> {
    for (f, v) in [
        ("azimuth_step_deg", azimuth_step_deg),
        ("zenith_step_deg", zenith_step_deg),
    ] {
        if !(v.is_finite() && (0.5..=90.0).contains(&v)) {
            return Err(
                SolverError::invalid(f, format!("must be within [0.5, 90], got {v}")).into(),
            );
        }
    }
    let p = presets::preset(name)?;
    let Some(refl) = p.system.reflector.clone() else {
        return Err(
            SolverError::invalid("preset", "this preset has no reflector (no focal cap)").into(),
        );
    };
    let mut solver = InverseSolver::new(p.system.clone())?;
    let mut points = Vec::new();
    let na = (360.0 / azimuth_step_deg).round() as usize;
    let nz = (refl.max_zenith_deg / zenith_step_deg).floor() as usize;
    for i in 0..na {
        let az = i as f64 * azimuth_step_deg;
        solver.reset();
        for j in 0..=nz {
            let zen = j as f64 * zenith_step_deg;
            let pose = presets::focal_pose(&refl, az.to_radians(), zen.to_radians());
            let pt = match solver.solve(&pose, &Motion::default()) {
                Ok(sol) => {
                    let mut best: Option<(f64, usize)> = None;
                    for c in &sol.cables {
                        let (lo, hi) = p.system.cables[c.index]
                            .tension_limits_n
                            .unwrap_or((0.0, f64::INFINITY));
                        let tmin = c.cable.tension_body_n().min(c.cable.tension_anchor_n());
                        let m = (tmin - lo).min(hi - c.cable.tension_max_n());
                        if best.is_none_or(|b| m < b.0) {
                            best = Some((m, c.index + 1));
                        }
                    }
                    WorkspacePoint {
                        azimuth_deg: az,
                        zenith_deg: zen,
                        feasible: sol.feasible(),
                        margin_n: best.map(|b| b.0),
                        critical_cable: best.map(|b| b.1),
                        error: None,
                    }
                }
                Err(e) => {
                    solver.reset();
                    WorkspacePoint {
                        azimuth_deg: az,
                        zenith_deg: zen,
                        feasible: false,
                        margin_n: None,
                        critical_cable: None,
                        error: Some(e.to_string()),
                    }
                }
            };
            points.push(pt);
        }
    }
    Ok(WorkspaceJson {
        preset: p.system.name.clone(),
        azimuth_step_deg,
        zenith_step_deg,
        max_zenith_deg: refl.max_zenith_deg,
        feasible_points: points.iter().filter(|p| p.feasible).count(),
        points,
        assumptions: p.system.assumptions.clone(),
    })
}

// ---------------------------------------------------------------------------------------------
// POST /plan: an observation schedule

/// One observation of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ObservationJson {
    /// The source.
    pub source: SourceJson,
    /// Start, UTC.
    pub start_utc: String,
    /// Duration, s.
    pub duration_s: f64,
}

/// Limits of the slews between observations. **Assumed defaults** (FAST's slew figures are not
/// published in what we found).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SlewJson {
    /// Largest cabin speed, m/s (default 0.4, assumed).
    #[serde(default = "default_slew_speed")]
    pub max_speed_m_s: f64,
    /// Largest cabin acceleration, m/s² (default 0.01, assumed).
    #[serde(default = "default_slew_acc")]
    pub max_acceleration_m_s2: f64,
}

fn default_slew_speed() -> f64 {
    0.4
}
fn default_slew_acc() -> f64 {
    0.01
}

impl Default for SlewJson {
    fn default() -> Self {
        Self {
            max_speed_m_s: default_slew_speed(),
            max_acceleration_m_s2: default_slew_acc(),
        }
    }
}

/// `POST /plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    /// Preset with a site and a reflector (`fast-like`).
    pub preset: String,
    /// The observations, in time order.
    pub observations: Vec<ObservationJson>,
    /// Sampling step of tracks and slews, s (default 10).
    #[serde(default = "default_plan_step")]
    pub step_s: f64,
    /// Slew limits.
    #[serde(default)]
    pub slew: SlewJson,
    /// Largest allowed winch speed `|dL0/dt|`, m/s (default 0.5, assumed).
    #[serde(default = "default_winch")]
    pub max_winch_speed_m_s: f64,
    /// Include every sample of every track and slew (compact form).
    #[serde(default)]
    pub include_samples: bool,
}

fn default_plan_step() -> f64 {
    10.0
}
fn default_winch() -> f64 {
    0.5
}

/// A limit broken in a plan item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanWarning {
    /// `not_observable`, `tension_min`, `tension_max`, `winch_speed`, `infeasible`, `no_time`.
    pub kind: String,
    /// First time it happens, s from the item's start.
    pub t_s: f64,
    /// The same as UTC.
    pub utc: String,
    /// Cable (from 1), when one is to blame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable: Option<usize>,
    /// In words.
    pub message: String,
}

/// Per-cable summary of a plan item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanCable {
    /// Cable (from 1).
    pub cable: usize,
    /// Smallest end tension, N.
    pub tension_min_n: f64,
    /// Largest tension, N.
    pub tension_max_n: f64,
    /// Its configured limits, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_limits_n: Option<[f64; 2]>,
    /// Largest `|dL0/dt|`, m/s.
    pub max_length_rate_m_s: f64,
}

/// One observation or slew of a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanItem {
    /// `observation` or `slew`.
    pub kind: String,
    /// Observation index (from 0); for a slew, the observation it leads to.
    pub index: usize,
    /// Source name (or "RA … Dec …").
    pub name: String,
    /// Start, UTC.
    pub start_utc: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Samples solved.
    pub sample_count: usize,
    /// Time with the source beyond the zenith limit, s.
    pub time_above_zenith_limit_s: f64,
    /// Per cable.
    pub cables: Vec<PlanCable>,
    /// Largest winch speed of any cable, m/s.
    pub max_winch_speed_m_s: f64,
    /// Limits broken, each at its first time.
    pub warnings: Vec<PlanWarning>,
    /// No warning.
    pub ok: bool,
    /// The samples (with `include_samples`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<SampleJson>,
}

/// The answer of `POST /plan`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanAnswer {
    /// Observations and slews, in time order.
    pub items: Vec<PlanItem>,
    /// Items with warnings.
    pub items_with_warnings: usize,
    /// The slew limits used.
    pub slew: SlewJson,
    /// The winch speed limit used, m/s.
    pub max_winch_speed_m_s: f64,
    /// Assumed numbers (system, slew and winch defaults).
    pub assumptions: Vec<String>,
}

/// Summarises solved samples of one plan item.
#[allow(clippy::too_many_arguments)]
fn plan_item(
    kind: &str,
    index: usize,
    name: String,
    start: crate::sky::Utc,
    duration_s: f64,
    system: &System,
    samples: Vec<Sample>,
    max_winch: f64,
    keep: bool,
    step_s: f64,
) -> PlanItem {
    let n = system.cables.len();
    let mut cables: Vec<PlanCable> = (0..n)
        .map(|i| PlanCable {
            cable: i + 1,
            tension_min_n: f64::INFINITY,
            tension_max_n: 0.0,
            tension_limits_n: system.cables[i].tension_limits_n.map(|(a, b)| [a, b]),
            max_length_rate_m_s: 0.0,
        })
        .collect();
    let mut warnings: Vec<PlanWarning> = Vec::new();
    let mut warn = |kind: &str, t: f64, cable: Option<usize>, message: String| {
        if !warnings.iter().any(|w| w.kind == kind && w.cable == cable) {
            warnings.push(PlanWarning {
                kind: kind.into(),
                t_s: t,
                utc: start.plus_seconds(t).to_iso(),
                cable,
                message,
            });
        }
    };
    let mut above = 0.0;
    let mut kept = Vec::new();
    let t0 = samples.first().map_or(0.0, |s| s.t_s);
    for s in &samples {
        let t = s.t_s - t0;
        match &s.result {
            Ok(sol) => {
                for c in &sol.cables {
                    let pc = &mut cables[c.index];
                    let tmin = c.cable.tension_body_n().min(c.cable.tension_anchor_n());
                    pc.tension_min_n = pc.tension_min_n.min(tmin);
                    pc.tension_max_n = pc.tension_max_n.max(c.cable.tension_max_n());
                    if let Some(r) = s.length_rates_m_s.as_ref().map(|r| r[c.index]) {
                        pc.max_length_rate_m_s = pc.max_length_rate_m_s.max(r.abs());
                        if r.abs() > max_winch {
                            warn(
                                "winch_speed",
                                t,
                                Some(c.index + 1),
                                format!(
                                    "cable {} winch speed {:.4} m/s exceeds {max_winch} m/s",
                                    c.index + 1,
                                    r.abs()
                                ),
                            );
                        }
                    }
                }
                for v in &sol.violations {
                    let kind = if v.limit == crate::solution::LimitKind::Min {
                        "tension_min"
                    } else {
                        "tension_max"
                    };
                    warn(
                        kind,
                        t,
                        Some(v.cable + 1),
                        format!(
                            "cable {} tension {:.0} N beyond its {} limit {:.0} N",
                            v.cable + 1,
                            v.tension_n,
                            v.limit.as_str(),
                            v.limit_n
                        ),
                    );
                }
            }
            Err(SolverError::NotObservable {
                zenith_deg,
                limit_deg,
            }) => {
                above += step_s;
                warn(
                    "not_observable",
                    t,
                    None,
                    format!(
                        "the source is {zenith_deg:.2}° from the zenith, beyond the {limit_deg}° limit"
                    ),
                );
            }
            Err(e) => warn("infeasible", t, None, e.to_string()),
        }
        if keep {
            kept.push(SampleJson::from_sample(s, Detail::Compact, 0));
        }
    }
    for c in &mut cables {
        if !c.tension_min_n.is_finite() {
            c.tension_min_n = 0.0;
        }
    }
    let max_winch_seen = cables
        .iter()
        .map(|c| c.max_length_rate_m_s)
        .fold(0.0, f64::max);
    PlanItem {
        kind: kind.into(),
        index,
        name,
        start_utc: start.to_iso(),
        duration_s,
        sample_count: samples.len(),
        time_above_zenith_limit_s: above,
        cables,
        max_winch_speed_m_s: max_winch_seen,
        ok: warnings.is_empty(),
        warnings,
        samples: kept,
    }
}

/// `POST /plan`: each observation's track, then a slew to the next (straight line, trapezoidal
/// speed profile within the slew limits, orientation interpolated), with a feasibility report.
pub fn plan(req: &PlanRequest) -> Result<PlanAnswer, ApiError> {
    crate::error::positive("step_s", req.step_s)?;
    crate::error::positive("slew.max_speed_m_s", req.slew.max_speed_m_s)?;
    crate::error::positive("slew.max_acceleration_m_s2", req.slew.max_acceleration_m_s2)?;
    crate::error::positive("max_winch_speed_m_s", req.max_winch_speed_m_s)?;
    if req.observations.is_empty() {
        return Err(SolverError::invalid("observations", "give at least one observation").into());
    }
    let sys = presets::preset(&req.preset)?.system;
    let mut total = 0usize;
    let mut tracks = Vec::new();
    for (k, o) in req.observations.iter().enumerate() {
        let field = format!("observations[{k}].");
        let tj = TrajectoryJson::Track {
            source: o.source.clone(),
            start_utc: o.start_utc.clone(),
            duration_s: o.duration_s,
            step_s: req.step_s,
            ut1_minus_utc_s: 0.0,
            polar_motion_arcsec: [0.0, 0.0],
        };
        let t = tj.to_trajectory(&sys).map_err(|e| prefixed(e, &field))?;
        total += t.len();
        tracks.push(t);
    }
    if total > MAX_TRAJECTORY_SAMPLES {
        return Err(ApiError::TooManySamples {
            requested: total,
            limit: MAX_TRAJECTORY_SAMPLES,
        });
    }
    let name_of = |o: &ObservationJson| {
        o.source
            .name
            .clone()
            .unwrap_or_else(|| format!("RA {} Dec {}", o.source.ra_deg, o.source.dec_deg))
    };
    let mut items = Vec::new();
    let mut last_end: Option<(crate::sky::Utc, Pose)> = None;
    for (k, (o, t)) in req.observations.iter().zip(&tracks).enumerate() {
        let Trajectory::Track { start, .. } = t else {
            continue;
        };
        let (_, first_pose, _) = t.sample(0);
        // Slew from where the previous observation ended.
        if let Some((end_utc, end_pose)) = last_end.take() {
            let gap = (start.jd1 - end_utc.jd1 + start.jd2 - end_utc.jd2) * 86_400.0;
            let d = (first_pose.position_m - end_pose.position_m).norm();
            let (v, a) = (req.slew.max_speed_m_s, req.slew.max_acceleration_m_s2);
            let dur = if d <= v * v / a {
                2.0 * (d / a).sqrt()
            } else {
                d / v + v / a
            };
            // Sampled finely enough to resolve the acceleration phases (winch speeds by differences).
            let dt = req.step_s.min(0.25 * v / a).max(1e-3);
            let n = ((dur / dt).ceil() as usize).clamp(2, 20_000);
            let poses: Vec<TimedPose> = (0..=n)
                .map(|j| {
                    let time = dur * j as f64 / n as f64;
                    let s = trapezoid(time, d, v, a);
                    let frac = if d > 0.0 { s / d } else { 1.0 };
                    TimedPose {
                        t_s: time,
                        pose: Pose {
                            position_m: end_pose.position_m
                                + (first_pose.position_m - end_pose.position_m) * frac,
                            orientation: end_pose.orientation.slerp(&first_pose.orientation, frac),
                        },
                    }
                })
                .collect();
            let samples: Vec<Sample> =
                match TrajectoryRun::new(sys.clone(), Trajectory::Samples { samples: poses }) {
                    Ok(run) => run.collect(),
                    Err(_) => vec![],
                };
            let mut item = plan_item(
                "slew",
                k,
                format!("slew to {}", name_of(o)),
                end_utc,
                dur,
                &sys,
                samples,
                req.max_winch_speed_m_s,
                req.include_samples,
                dur / n as f64,
            );
            if dur > gap {
                item.warnings.push(PlanWarning {
                    kind: "no_time".into(),
                    t_s: gap.max(0.0),
                    utc: end_utc.plus_seconds(gap.max(0.0)).to_iso(),
                    cable: None,
                    message: format!("the slew of {d:.1} m needs {dur:.0} s within the limits; the gap is {gap:.0} s"),
                });
                item.ok = false;
            }
            items.push(item);
        }
        let samples: Vec<Sample> = TrajectoryRun::new(sys.clone(), t.clone())?.collect();
        let end = samples
            .iter()
            .rev()
            .find(|s| s.result.is_ok())
            .map(|s| s.pose.clone())
            .unwrap_or_else(|| first_pose.clone());
        last_end = Some((start.plus_seconds(o.duration_s), end));
        items.push(plan_item(
            "observation",
            k,
            name_of(o),
            *start,
            o.duration_s,
            &sys,
            samples,
            req.max_winch_speed_m_s,
            req.include_samples,
            req.step_s,
        ));
    }
    let mut assumptions = sys.assumptions.clone();
    assumptions.push(format!(
        "slew limits {} m/s and {} m/s², winch speed limit {} m/s (defaults assumed unless given)",
        req.slew.max_speed_m_s, req.slew.max_acceleration_m_s2, req.max_winch_speed_m_s
    ));
    Ok(PlanAnswer {
        items_with_warnings: items.iter().filter(|i| !i.ok).count(),
        items,
        slew: req.slew,
        max_winch_speed_m_s: req.max_winch_speed_m_s,
        assumptions,
    })
}

/// Distance covered at `t` by a rest-to-rest trapezoidal profile over `d` (speed ≤ `v`,
/// acceleration ≤ `a`).
fn trapezoid(t: f64, d: f64, v: f64, a: f64) -> f64 {
    if d <= v * v / a {
        let th = (d / a).sqrt();
        if t <= th {
            0.5 * a * t * t
        } else {
            d - 0.5 * a * (2.0 * th - t).max(0.0).powi(2)
        }
    } else {
        let ta = v / a;
        let tc = d / v - ta;
        if t <= ta {
            0.5 * a * t * t
        } else if t <= ta + tc {
            0.5 * a * ta * ta + v * (t - ta)
        } else {
            let tt = (2.0 * ta + tc - t).max(0.0);
            d - 0.5 * a * tt * tt
        }
    }
}

/// CSV of a plan: one row per item and cable.
pub fn plan_csv(p: &PlanAnswer) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "kind,index,name,start_utc,duration_s,cable,tension_min_n,tension_max_n,max_length_rate_m_s,time_above_zenith_limit_s,warnings\n",
    );
    for it in &p.items {
        let w: Vec<String> = it
            .warnings
            .iter()
            .map(|w| format!("{}@{:.0}s", w.kind, w.t_s))
            .collect();
        for c in &it.cables {
            let _ = writeln!(
                s,
                "{},{},\"{}\",{},{},{},{},{},{},{},{}",
                it.kind,
                it.index,
                it.name.replace('"', "'"),
                it.start_utc,
                it.duration_s,
                c.cable,
                c.tension_min_n,
                c.tension_max_n,
                c.max_length_rate_m_s,
                it.time_above_zenith_limit_s,
                w.join(" ")
            );
        }
    }
    s
}
