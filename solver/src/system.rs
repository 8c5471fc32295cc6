//! A body on N cables: the system description, poses and motions.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::error::{FieldPath, Result, SolverError, finite, non_negative, positive};

/// The suspended body.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Mass, kg, > 0.
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass in the body frame, kg·m²; `None` for a point mass
    /// (then only the force equations hold and the orientation is irrelevant).
    pub inertia_kg_m2: Option<Matrix3<f64>>,
}

impl Body {
    /// True for a point mass (3 force equations, no orientation).
    pub fn is_point_mass(&self) -> bool {
        self.inertia_kg_m2.is_none()
    }
    /// Degrees of freedom: 3 for a point mass, 6 for a rigid body.
    pub fn dof(&self) -> usize {
        if self.is_point_mass() { 3 } else { 6 }
    }
}

/// One cable of a system.
#[derive(Debug, Clone, PartialEq)]
pub struct CableSpec {
    /// Anchor (the winch's pulley) in the world frame, m.
    pub anchor_m: Vector3<f64>,
    /// Attachment point in the body frame, m (ignored for a point mass).
    pub attachment_m: Vector3<f64>,
    /// Weight per metre and stiffness.
    pub params: CableParams,
    /// Allowed tension range `(min, max)` in N, if configured. A solution outside it is still
    /// returned, with a violation reported.
    pub tension_limits_n: Option<(f64, f64)>,
    /// Unstretched length of the cable behind the anchor (tower-top pulley to winch), m: its
    /// stretch is in series with the span's and softens the stiffness (ignored for an
    /// inextensible cable). `None`: the cable ends at the anchor.
    pub backstay_length_m: Option<f64>,
}

/// A spherical reflector with its focal sphere (for telescope presets).
#[derive(Debug, Clone, PartialEq)]
pub struct Reflector {
    /// Radius of curvature `R`, m.
    pub radius_m: f64,
    /// Aperture diameter, m.
    pub aperture_m: f64,
    /// Focal ratio `f/R`.
    pub focal_ratio: f64,
    /// Centre of curvature `C` in the world frame, m.
    pub center_m: Vector3<f64>,
    /// Largest zenith angle at which the feed can observe, deg.
    pub max_zenith_deg: f64,
    /// Largest tilt of the cabin that the cable robot takes (the rest is the cabin's rotator), deg.
    pub max_tilt_deg: f64,
    /// Margin every cable and the cabin must keep above the reflector surface and the ground, m.
    pub clearance_m: f64,
    /// Height of the ground plane around the aperture (world z), m; `None`: no ground checked.
    pub ground_z_m: Option<f64>,
}

impl Reflector {
    /// Radius of the focal sphere `R − f`, m.
    pub fn focal_sphere_radius_m(&self) -> f64 {
        self.radius_m * (1.0 - self.focal_ratio)
    }

    /// Feed pose on the focal sphere for a source at azimuth `az_rad` (from north through east)
    /// and zenith angle `zen_rad`: position `C − (R − f) s` and the cabin tilted toward `s` by
    /// at most [`Reflector::max_tilt_deg`] (the rest is the cabin rotator's).
    pub fn focal_pose(&self, az_rad: f64, zen_rad: f64) -> Pose {
        let s = Vector3::new(
            zen_rad.sin() * az_rad.sin(),
            zen_rad.sin() * az_rad.cos(),
            zen_rad.cos(),
        );
        let position = self.center_m - s * self.focal_sphere_radius_m();
        let tilt = zen_rad.min(self.max_tilt_deg.to_radians());
        let axis = Vector3::z().cross(&s);
        let orientation = if axis.norm() < 1e-12 {
            UnitQuaternion::identity()
        } else {
            UnitQuaternion::from_scaled_axis(axis.normalize() * tilt)
        };
        Pose {
            position_m: position,
            orientation,
        }
    }
}

/// A site on the Earth (for sky tracking).
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// Geodetic latitude, deg (north positive).
    pub latitude_deg: f64,
    /// Longitude, deg (east positive).
    pub longitude_deg: f64,
    /// Height above the ellipsoid, m.
    pub height_m: f64,
}

/// A complete description of a cable-suspended body.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// Short name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Gravitational acceleration, m/s², > 0.
    pub gravity_m_s2: f64,
    /// The body.
    pub body: Body,
    /// The cables, in order (cable 1 first).
    pub cables: Vec<CableSpec>,
    /// The reflector, if any.
    pub reflector: Option<Reflector>,
    /// The site, if any.
    pub site: Option<Site>,
    /// A pose inside the working range, used as the default start of the forward problem.
    pub home_pose: Option<Pose>,
    /// Numbers in this description that are assumed rather than published.
    pub assumptions: Vec<String>,
}

impl System {
    /// Checks every number; errors name the field within the system (`cables[2].ea_n`).
    pub fn validate(&self) -> Result<()> {
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive(FieldPath::new("body").key("mass_kg"), self.body.mass_kg)?;
        if let Some(i) = &self.body.inertia_kg_m2 {
            if i.iter().any(|v| !v.is_finite()) {
                return Err(SolverError::invalid(
                    FieldPath::new("body").key("inertia_kg_m2"),
                    "must hold finite numbers",
                ));
            }
            if (i - i.transpose()).abs().max() > 1e-9 * i.abs().max() {
                return Err(SolverError::invalid(
                    FieldPath::new("body").key("inertia_kg_m2"),
                    "must be symmetric",
                ));
            }
            let eig = i.symmetric_eigenvalues();
            if eig.iter().any(|&e| e <= 0.0) {
                return Err(SolverError::invalid(
                    FieldPath::new("body").key("inertia_kg_m2"),
                    "must be positive definite",
                ));
            }
        }
        if self.cables.is_empty() {
            return Err(SolverError::invalid(
                "cables",
                "at least one cable is needed",
            ));
        }
        for (k, c) in self.cables.iter().enumerate() {
            let f = |name: &'static str| FieldPath::new("cables").at(k).key(name);
            for (name, v) in [("anchor_m", &c.anchor_m), ("attachment_m", &c.attachment_m)] {
                for x in v.iter() {
                    finite(f(name), *x)?;
                }
            }
            positive(f("weight_n_per_m"), c.params.weight_n_per_m)?;
            if let Some(ea) = c.params.ea_n {
                positive(f("ea_n"), ea)?;
            }
            if let Some(lb) = c.backstay_length_m {
                non_negative(f("backstay_length_m"), lb)?;
            }
            if let Some((lo, hi)) = c.tension_limits_n {
                finite(f("tension_limits_n"), lo)?;
                finite(f("tension_limits_n"), hi)?;
                if lo < 0.0 || hi <= lo {
                    return Err(SolverError::invalid(
                        f("tension_limits_n"),
                        format!("must be [min, max] with 0 ≤ min < max, got [{lo}, {hi}]"),
                    ));
                }
            }
        }
        if let Some(r) = &self.reflector {
            positive(FieldPath::new("reflector").key("radius_m"), r.radius_m)?;
            positive(FieldPath::new("reflector").key("aperture_m"), r.aperture_m)?;
            positive(
                FieldPath::new("reflector").key("focal_ratio"),
                r.focal_ratio,
            )?;
            if r.focal_ratio >= 1.0 {
                return Err(SolverError::invalid(
                    FieldPath::new("reflector").key("focal_ratio"),
                    "must be < 1",
                ));
            }
            positive(
                FieldPath::new("reflector").key("max_zenith_deg"),
                r.max_zenith_deg,
            )?;
            finite(
                FieldPath::new("reflector").key("max_tilt_deg"),
                r.max_tilt_deg,
            )?;
            non_negative(
                FieldPath::new("reflector").key("clearance_m"),
                r.clearance_m,
            )?;
            if let Some(z) = r.ground_z_m {
                finite(FieldPath::new("reflector").key("ground_z_m"), z)?;
            }
            if r.aperture_m > 2.0 * r.radius_m {
                return Err(SolverError::invalid(
                    FieldPath::new("reflector").key("aperture_m"),
                    format!("must be at most twice radius_m ({})", 2.0 * r.radius_m),
                ));
            }
        }
        if let Some(s) = &self.site {
            finite(FieldPath::new("site").key("latitude_deg"), s.latitude_deg)?;
            finite(FieldPath::new("site").key("longitude_deg"), s.longitude_deg)?;
            finite(FieldPath::new("site").key("height_m"), s.height_m)?;
            if s.latitude_deg.abs() > 90.0 {
                return Err(SolverError::invalid(
                    FieldPath::new("site").key("latitude_deg"),
                    "must be within [-90, 90]",
                ));
            }
        }
        if let Some(p) = &self.home_pose {
            p.validate("home_pose")?;
        }
        Ok(())
    }

    /// Weight scale for residual tolerances: body weight plus all cables' weight (roughly), N.
    pub(crate) fn force_scale(&self) -> f64 {
        self.body.mass_kg * self.gravity_m_s2
    }

    /// A start pose for the forward problem: `home_pose`, or one below the anchors' centroid.
    pub fn default_pose(&self) -> Pose {
        if let Some(p) = &self.home_pose {
            return p.clone();
        }
        let n = self.cables.len() as f64;
        let c: Vector3<f64> = self.cables.iter().map(|c| c.anchor_m).sum::<Vector3<f64>>() / n;
        let spread = self
            .cables
            .iter()
            .map(|k| (k.anchor_m - c).xy().norm())
            .sum::<f64>()
            / n;
        let zmin = self
            .cables
            .iter()
            .map(|k| k.anchor_m.z)
            .fold(f64::INFINITY, f64::min);
        Pose::at(Vector3::new(c.x, c.y, zmin - 0.3 * spread.max(1.0)))
    }
}

/// Position of the body's centre of mass and its orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Centre of mass in the world frame, m.
    pub position_m: Vector3<f64>,
    /// World-from-body rotation.
    pub orientation: UnitQuaternion<f64>,
}

impl Pose {
    /// A pose at `position` with identity orientation.
    pub fn at(position_m: Vector3<f64>) -> Self {
        Self {
            position_m,
            orientation: UnitQuaternion::identity(),
        }
    }
    /// Checks every number; `field` is where the pose sits (built only for an error).
    pub(crate) fn validate(&self, field: impl Into<FieldPath>) -> Result<()> {
        let bad = first_non_finite(self.position_m.as_slice())
            .map(|x| ("position_m", x))
            .or_else(|| {
                first_non_finite(self.orientation.coords.as_slice()).map(|x| ("orientation", x))
            });
        not_finite(field, bad)
    }
}

/// Velocities and accelerations of the body (all zero for a static pose).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Velocity of the centre of mass, m/s.
    pub velocity_m_s: Vector3<f64>,
    /// Acceleration of the centre of mass, m/s².
    pub acceleration_m_s2: Vector3<f64>,
    /// Angular velocity in the world frame, rad/s.
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Angular acceleration in the world frame, rad/s².
    pub angular_acceleration_rad_s2: Vector3<f64>,
}

impl Motion {
    /// Checks every number; `field` is where the motion sits (built only for an error).
    pub(crate) fn validate(&self, field: impl Into<FieldPath>) -> Result<()> {
        let bad = [
            ("velocity_m_s", &self.velocity_m_s),
            ("acceleration_m_s2", &self.acceleration_m_s2),
            ("angular_velocity_rad_s", &self.angular_velocity_rad_s),
            (
                "angular_acceleration_rad_s2",
                &self.angular_acceleration_rad_s2,
            ),
        ]
        .into_iter()
        .find_map(|(name, v)| first_non_finite(v.as_slice()).map(|x| (name, x)));
        not_finite(field, bad)
    }
}

fn first_non_finite(values: &[f64]) -> Option<f64> {
    values.iter().copied().find(|x| !x.is_finite())
}

/// An error naming `field.name` when `bad` holds a non-finite value (`(name, value)`); the
/// path is built only then (no allocation on the hot path).
fn not_finite(field: impl Into<FieldPath>, bad: Option<(&'static str, f64)>) -> Result<()> {
    match bad {
        None => Ok(()),
        Some((name, x)) => Err(SolverError::invalid(
            field.into().key(name),
            format!("must be a finite number, got {x}"),
        )),
    }
}

/// Material of one cable: weight per unstretched metre and axial stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableParams {
    /// Weight per unstretched metre `w = ρ g`, N/m, > 0.
    pub weight_n_per_m: f64,
    /// Axial stiffness `EA` in N; `None` for an inextensible cable (the paper's model).
    pub ea_n: Option<f64>,
}

impl CableParams {
    /// Validated parameters.
    pub fn new(weight_n_per_m: f64, ea_n: Option<f64>) -> Result<Self> {
        positive("weight_n_per_m", weight_n_per_m)?;
        if let Some(ea) = ea_n {
            positive("ea_n", ea)?;
        }
        Ok(Self {
            weight_n_per_m,
            ea_n,
        })
    }

    /// Inextensible cable of weight `w` N/m.
    pub fn inextensible(weight_n_per_m: f64) -> Result<Self> {
        Self::new(weight_n_per_m, None)
    }

    /// `1/EA`, 0 for an inextensible cable.
    #[inline]
    pub fn compliance(&self) -> f64 {
        match self.ea_n {
            Some(ea) => 1.0 / ea,
            None => 0.0,
        }
    }
}
