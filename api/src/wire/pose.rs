//! Poses and motions on the wire.

use feedtrack_solver::{FieldPath, Motion, Pose, SolverError};
use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::vec::{a3, v3};

pub(crate) use feedtrack_solver::error::finite;

/// A pose on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PoseJson {
    /// Centre of mass in the world, m.
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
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
    #[cfg_attr(feature = "openapi", schema(min_items = 4, max_items = 4))]
    pub quaternion_wxyz: Option<[f64; 4]>,
    /// Rotation axis (any length > 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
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
            finite("position_m", x)?;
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
                tilt_deg: Some(feedtrack_solver::rotation::tilt_rad(&q).to_degrees()),
            }),
        }
    }
}

/// `orientation.name`: an orientation's errors name it as it sits in a pose (or a circle).
fn orientation(name: &'static str) -> FieldPath {
    FieldPath::new("orientation").key(name)
}

impl OrientationJson {
    /// The validated rotation; errors name `orientation.…`.
    pub fn to_quaternion(&self) -> Result<UnitQuaternion<f64>, SolverError> {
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
                    finite(orientation("quaternion_wxyz"), *x)?;
                }
                let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                let n = quat.norm();
                if (n - 1.0).abs() > 1e-6 {
                    return Err(SolverError::invalid(
                        orientation("quaternion_wxyz"),
                        format!("must be a unit quaternion (its norm is {n})"),
                    ));
                }
                Ok(UnitQuaternion::from_quaternion(quat))
            }
            (None, Some(a), Some(deg)) => {
                for x in a {
                    finite(orientation("axis"), *x)?;
                }
                finite(orientation("angle_deg"), *deg)?;
                // Scaled first: the norm of a huge axis would overflow.
                let v = v3(*a);
                let scale = v.amax();
                let v = if scale > 0.0 { v / scale } else { v };
                let axis = Unit::try_new(v, 1e-12).ok_or_else(|| {
                    SolverError::invalid(orientation("axis"), "must not be the zero vector")
                })?;
                Ok(UnitQuaternion::from_axis_angle(&axis, deg.to_radians()))
            }
            (None, None, None) => Ok(UnitQuaternion::identity()),
            (None, Some(_), None) => Err(SolverError::invalid(
                orientation("angle_deg"),
                "missing: axis needs angle_deg",
            )),
            (None, None, Some(_)) => Err(SolverError::invalid(
                orientation("axis"),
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
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub velocity_m_s: [f64; 3],
    /// Acceleration of the centre of mass, m/s².
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub acceleration_m_s2: [f64; 3],
    /// Angular velocity (world frame), rad/s.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub angular_velocity_rad_s: [f64; 3],
    /// Angular acceleration (world frame), rad/s².
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub angular_acceleration_rad_s2: [f64; 3],
}

impl MotionJson {
    /// The motion.
    pub fn to_motion(self) -> Motion {
        Motion {
            velocity_m_s: v3(self.velocity_m_s),
            acceleration_m_s2: v3(self.acceleration_m_s2),
            angular_velocity_rad_s: v3(self.angular_velocity_rad_s),
            angular_acceleration_rad_s2: v3(self.angular_acceleration_rad_s2),
        }
    }
    /// The wire form of a motion.
    pub fn from_motion(m: &Motion) -> Self {
        MotionJson {
            velocity_m_s: a3(&m.velocity_m_s),
            acceleration_m_s2: a3(&m.acceleration_m_s2),
            angular_velocity_rad_s: a3(&m.angular_velocity_rad_s),
            angular_acceleration_rad_s2: a3(&m.angular_acceleration_rad_s2),
        }
    }
}
