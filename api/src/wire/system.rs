//! Systems on the wire: the body, its cables, the reflector and the site.

use feedtrack_solver::mechanics::cable::CableParams;
use feedtrack_solver::{Body, CableSpec, FieldPath, Reflector, Site, SolverError, System};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::pose::PoseJson;
use super::vec::{a3, v3};
use crate::STANDARD_GRAVITY_M_S2;

/// Most cables of one system (real cable robots have a few dozen at most; each cable costs
/// every Newton iteration of the forward problem).
pub const MAX_CABLES: usize = 1000;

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
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub gravity_m_s2: f64,
    /// The body.
    pub body: BodyJson,
    /// The cables.
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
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

pub(crate) fn standard_gravity() -> f64 {
    STANDARD_GRAVITY_M_S2
}

/// The body on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct BodyJson {
    /// Mass, kg.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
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
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub anchor_m: [f64; 3],
    /// Attachment in the body frame, m (default the centre of mass).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub attachment_m: [f64; 3],
    /// Weight per unstretched metre, N/m (give this or `linear_density_kg_per_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub weight_n_per_m: Option<f64>,
    /// Mass per unstretched metre, kg/m (times gravity gives the weight).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub linear_density_kg_per_m: Option<f64>,
    /// Axial stiffness, N; absent or null = inextensible.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub ea_n: Option<f64>,
    /// `[min, max]` allowed tension, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub tension_limits_n: Option<[f64; 2]>,
    /// Unstretched length behind the anchor (pulley to winch), m: in series with the span's
    /// stretch in the stiffness and modes (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub backstay_length_m: Option<f64>,
}

/// The reflector on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ReflectorJson {
    /// Radius of curvature, m.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub radius_m: f64,
    /// Aperture, m.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub aperture_m: f64,
    /// Focal ratio f/R.
    #[cfg_attr(
        feature = "openapi",
        schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)
    )]
    pub focal_ratio: f64,
    /// Centre of curvature, m (default the origin).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub center_m: [f64; 3],
    /// Zenith limit, deg (default 40).
    #[serde(default = "default_zenith")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 90.0))]
    pub max_zenith_deg: f64,
    /// Cable-robot tilt limit, deg (default 14).
    #[serde(default = "default_tilt")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 90.0))]
    pub max_tilt_deg: f64,
    /// Margin cables and cabin must keep above the reflector and the ground, m (default 0).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub clearance_m: f64,
    /// Height of the ground around the aperture (world z), m (default: not checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_z_m: Option<f64>,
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
    #[cfg_attr(feature = "openapi", schema(minimum = -90.0, maximum = 90.0))]
    pub latitude_deg: f64,
    /// Longitude east, deg.
    #[cfg_attr(feature = "openapi", schema(minimum = -180.0, maximum = 360.0))]
    pub longitude_deg: f64,
    /// Height, m.
    #[serde(default)]
    pub height_m: f64,
}

/// The weight per metre from exactly one of `weight_n_per_m` and `linear_density_kg_per_m`.
pub(crate) fn weight(
    w: Option<f64>,
    rho: Option<f64>,
    g: f64,
    field: impl Into<FieldPath>,
) -> Result<f64, SolverError> {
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

impl SystemJson {
    /// The validated system; errors name the field under `system` (`system.cables[2].ea_n`), as
    /// in every request that carries one.
    pub fn to_system(&self) -> Result<System, SolverError> {
        self.to_system_within().map_err(|e| e.under("system"))
    }

    /// [`SystemJson::to_system`], errors naming fields within the system.
    fn to_system_within(&self) -> Result<System, SolverError> {
        let g = self.gravity_m_s2;
        if self.cables.len() > MAX_CABLES {
            return Err(SolverError::invalid(
                "cables",
                format!("at most {MAX_CABLES} cables, got {}", self.cables.len()),
            ));
        }
        let mut cables = Vec::with_capacity(self.cables.len());
        for (k, c) in self.cables.iter().enumerate() {
            let w = weight(
                c.weight_n_per_m,
                c.linear_density_kg_per_m,
                g,
                FieldPath::new("cables").at(k).key("weight_n_per_m"),
            )?;
            cables.push(CableSpec {
                anchor_m: v3(c.anchor_m),
                attachment_m: v3(c.attachment_m),
                params: CableParams {
                    weight_n_per_m: w,
                    ea_n: c.ea_n,
                },
                tension_limits_n: c.tension_limits_n.map(|[a, b]| (a, b)),
                backstay_length_m: c.backstay_length_m,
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
                clearance_m: r.clearance_m,
                ground_z_m: r.ground_z_m,
            }),
            site: self.site.as_ref().map(|s| Site {
                latitude_deg: s.latitude_deg,
                longitude_deg: s.longitude_deg,
                height_m: s.height_m,
            }),
            home_pose: match &self.home_pose {
                Some(p) => Some(p.to_pose().map_err(|e| e.under("home_pose"))?),
                None => None,
            },
            assumptions: self.assumptions.clone(),
        };
        sys.validate()?;
        // Ranges the OpenAPI document states beyond what the solver needs.
        if let Some(r) = &self.reflector {
            if r.max_zenith_deg > 90.0 {
                return Err(SolverError::invalid(
                    FieldPath::new("reflector").key("max_zenith_deg"),
                    "must be within (0, 90]",
                ));
            }
            if !(0.0..=90.0).contains(&r.max_tilt_deg) {
                return Err(SolverError::invalid(
                    FieldPath::new("reflector").key("max_tilt_deg"),
                    "must be within [0, 90]",
                ));
            }
        }
        if let Some(s) = &self.site
            && !(-180.0..=360.0).contains(&s.longitude_deg)
        {
            return Err(SolverError::invalid(
                FieldPath::new("site").key("longitude_deg"),
                "must be within [-180, 360]",
            ));
        }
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
                    backstay_length_m: c.backstay_length_m,
                })
                .collect(),
            reflector: s.reflector.as_ref().map(|r| ReflectorJson {
                radius_m: r.radius_m,
                aperture_m: r.aperture_m,
                focal_ratio: r.focal_ratio,
                center_m: a3(&r.center_m),
                max_zenith_deg: r.max_zenith_deg,
                max_tilt_deg: r.max_tilt_deg,
                clearance_m: r.clearance_m,
                ground_z_m: r.ground_z_m,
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
