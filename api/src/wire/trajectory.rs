//! Trajectories on the wire (`POST /trajectory`, the live scenario): by `type`.

use feedtrack_solver::astro::sky;
use feedtrack_solver::ops::trajectory::{TimedPose, Trajectory};
use feedtrack_solver::{FieldPath, SolverError, System};
use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

use super::pose::{OrientationJson, PoseJson, finite};
use super::system::SystemJson;
use super::vec::{a3, v3};

/// A waypoint or a sample: a pose at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TimedPoseJson {
    /// Time, s.
    pub t_s: f64,
    /// Position of the centre of mass, m.
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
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
        #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
        center_m: [f64; 3],
        /// Radius, m.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        radius_m: f64,
        /// Angular velocity about +z, rad/s.
        angular_velocity_rad_s: f64,
        /// Angle at t = 0 from +x, deg (default 0).
        #[serde(default)]
        start_angle_deg: f64,
        /// Duration, s.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        duration_s: f64,
        /// Sampling step, s.
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        step_s: f64,
        /// Fixed orientation (default identity).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[serde(deserialize_with = "crate::parse::object")]
        orientation: Option<OrientationJson>,
    },
    /// Waypoints joined by a smooth quintic time law (rest at every waypoint).
    Waypoints {
        /// At least two, with increasing `t_s`.
        #[cfg_attr(feature = "openapi", schema(min_items = 2))]
        #[serde(deserialize_with = "crate::parse::object")]
        waypoints: Vec<TimedPoseJson>,
        /// Sampling step, s.
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        step_s: f64,
    },
    /// Poses as sampled (motion by central differences).
    Samples {
        /// Increasing `t_s`.
        #[cfg_attr(feature = "openapi", schema(min_items = 1))]
        #[serde(deserialize_with = "crate::parse::object")]
        samples: Vec<TimedPoseJson>,
    },
    /// The feed tracking a source across the sky (needs a system with a reflector and a site).
    Track {
        /// The source (ICRS, J2000).
        #[serde(deserialize_with = "crate::parse::object")]
        source: SourceJson,
        /// Start of the track: RFC 3339 in UTC, 1900–2099 (`2026-12-12T22:00:00Z`).
        #[cfg_attr(feature = "openapi", schema(format = DateTime))]
        start_utc: String,
        /// Duration, s.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        duration_s: f64,
        /// Sampling step, s.
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        step_s: f64,
        /// UT1 − UTC, s (default: the compiled IERS table's at each instant, 1973 to the end
        /// of its predictions; 0 outside it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ut1_minus_utc_s: Option<f64>,
        /// Polar motion `[x, y]`, arcsec (default: the IERS table's, as for UT1 − UTC).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
        polar_motion_arcsec: Option<[f64; 2]>,
    },
    /// The feed on the system's focal sphere, zenith angle swept at constant rate at one
    /// azimuth (needs a system with a reflector).
    FocalArc {
        /// Azimuth of the source from north through east, deg.
        azimuth_deg: f64,
        /// Zenith angle at the start, deg.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 90.0))]
        zenith_start_deg: f64,
        /// Zenith angle at the end, deg.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 90.0))]
        zenith_end_deg: f64,
        /// Duration, s.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
        duration_s: f64,
        /// Sampling step, s.
        #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
        step_s: f64,
    },
}

/// A source in the ICRS (J2000).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SourceJson {
    /// Right ascension, deg.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 360.0))]
    pub ra_deg: f64,
    /// Declination, deg.
    #[cfg_attr(feature = "openapi", schema(minimum = -90.0, maximum = 90.0))]
    pub dec_deg: f64,
    /// A name, for display (at most 200 characters, not blank, no control or invisible
    /// formatting characters).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(max_length = 200))]
    pub name: Option<String>,
}

fn timed(list: &[TimedPoseJson], field: &'static str) -> Result<Vec<TimedPose>, SolverError> {
    list.iter()
        .enumerate()
        .map(|(k, p)| {
            let pose = PoseJson {
                position_m: p.position_m,
                orientation: p.orientation.clone(),
            }
            .to_pose()
            .map_err(|e| e.under(FieldPath::new(field).at(k)))?;
            Ok(TimedPose { t_s: p.t_s, pose })
        })
        .collect()
}

impl TrajectoryJson {
    /// The trajectory for `system`; errors name the field under `trajectory`
    /// (`trajectory.waypoints[1].t_s`), as in every request and socket op that carries one.
    pub fn to_trajectory(&self, system: &System) -> Result<Trajectory, SolverError> {
        self.to_trajectory_within(system)
            .map_err(|e| e.under("trajectory"))
    }

    /// [`TrajectoryJson::to_trajectory`], errors naming fields within the trajectory.
    fn to_trajectory_within(&self, system: &System) -> Result<Trajectory, SolverError> {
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
                    Some(o) => o.to_quaternion()?,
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
            } => track(
                system,
                source,
                start_utc,
                *duration_s,
                *step_s,
                *ut1_minus_utc_s,
                *polar_motion_arcsec,
            )?,
            TrajectoryJson::FocalArc {
                azimuth_deg,
                zenith_start_deg,
                zenith_end_deg,
                duration_s,
                step_s,
            } => {
                let Some(reflector) = system.reflector.clone() else {
                    return Err(SolverError::invalid(
                        "type",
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
                            name,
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
                polar_motion_arcsec: eop.polar_motion_arcsec.map(|(x, y)| [x, y]),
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
    #[cfg_attr(feature = "openapi", schema(maximum = 1000))]
    #[serde(deserialize_with = "super::count")]
    pub curve_points: usize,
    /// Also give each sample's lowest natural frequency (`min_frequency_hz`, JSON and NDJSON).
    #[serde(default)]
    pub modes: bool,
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

/// Longest name shown to operators (a source, a schedule), characters.
pub const MAX_NAME_CHARS: usize = 200;

/// Characters a name may not hold: control characters (`char::is_control`) and invisible
/// formatting ones (zero-width, bidirectional overrides, soft hyphen, BOM).
pub const INVISIBLE_CHARS: [(char, char); 7] = [
    ('\u{0}', '\u{1F}'),
    ('\u{7F}', '\u{9F}'),
    ('\u{AD}', '\u{AD}'),
    ('\u{200B}', '\u{200F}'),
    ('\u{202A}', '\u{202E}'),
    ('\u{2060}', '\u{206F}'),
    ('\u{FEFF}', '\u{FEFF}'),
];

/// Unicode White_Space (what `str::trim` removes) beyond [`INVISIBLE_CHARS`].
const WHITE_SPACE: [(char, char); 8] = [
    ('\u{20}', '\u{20}'),
    ('\u{A0}', '\u{A0}'),
    ('\u{1680}', '\u{1680}'),
    ('\u{2000}', '\u{200A}'),
    ('\u{2028}', '\u{2029}'),
    ('\u{202F}', '\u{202F}'),
    ('\u{205F}', '\u{205F}'),
    ('\u{3000}', '\u{3000}'),
];

/// The JSON Schema `pattern` of a name [`display_name_problem`] accepts (with `maxLength`
/// [`MAX_NAME_CHARS`]): no [`INVISIBLE_CHARS`], and one character at least that is not white
/// space.
pub fn display_name_pattern() -> String {
    let class = |ranges: &[(char, char)]| {
        let mut c = String::from("[^");
        for (a, b) in ranges {
            c.push_str(&format!("\\u{:04X}", *a as u32));
            if a != b {
                c.push_str(&format!("-\\u{:04X}", *b as u32));
            }
        }
        c.push(']');
        c
    };
    let visible = class(&INVISIBLE_CHARS);
    let not_blank = class(&[&INVISIBLE_CHARS[..], &WHITE_SPACE[..]].concat());
    format!("^{visible}*{not_blank}{visible}*$")
}

/// Why `name` cannot be shown as a name: blank, longer than [`MAX_NAME_CHARS`], or holding
/// control or invisible formatting characters (zero-width, bidirectional overrides), which
/// would let a name hide or disguise itself on the operator's screen.
pub fn display_name_problem(name: &str) -> Option<String> {
    let invisible = |c: char| INVISIBLE_CHARS.iter().any(|(a, b)| (*a..=*b).contains(&c));
    if name.chars().count() > MAX_NAME_CHARS {
        return Some(format!("at most {MAX_NAME_CHARS} characters"));
    }
    if name.chars().any(invisible) {
        return Some("may not hold control or invisible formatting characters".into());
    }
    if name.trim().is_empty() {
        return Some("may not be blank".into());
    }
    None
}

/// Why a system cannot be tracked on.
pub(crate) const NO_SKY: &str = "a track needs a system with a reflector and a site";

/// A track of `source` from `start_utc` for `system` (which needs a reflector and a site);
/// errors name fields within the track (`source.ra_deg`, `start_utc`; `type` for a system
/// without a sky): its caller puts them where the track sits (`trajectory`, `observations[2]`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn track(
    system: &System,
    source: &SourceJson,
    start_utc: &str,
    duration_s: f64,
    step_s: f64,
    ut1_minus_utc_s: Option<f64>,
    polar_motion_arcsec: Option<[f64; 2]>,
) -> Result<Trajectory, SolverError> {
    let source_f = |name: &'static str| FieldPath::new("source").key(name);
    let (Some(reflector), Some(site)) = (system.reflector.clone(), system.site.clone()) else {
        return Err(SolverError::invalid("type", NO_SKY));
    };
    if let Some(name) = &source.name
        && let Some(why) = display_name_problem(name)
    {
        return Err(SolverError::invalid(source_f("name"), why));
    }
    finite(source_f("ra_deg"), source.ra_deg)?;
    if !(0.0..=360.0).contains(&source.ra_deg) {
        return Err(SolverError::invalid(
            source_f("ra_deg"),
            "must be within [0, 360]",
        ));
    }
    finite(source_f("dec_deg"), source.dec_deg)?;
    if source.dec_deg.abs() > 90.0 {
        return Err(SolverError::invalid(
            source_f("dec_deg"),
            "must be within [-90, 90]",
        ));
    }
    if let Some(d) = ut1_minus_utc_s {
        finite("ut1_minus_utc_s", d)?;
        if d.abs() > 1.0 {
            return Err(SolverError::invalid(
                "ut1_minus_utc_s",
                format!("must be within [-1, 1] s (UTC is kept within 0.9 s of UT1), got {d}"),
            ));
        }
    }
    for x in polar_motion_arcsec.iter().flatten() {
        finite("polar_motion_arcsec", *x)?;
        if x.abs() > 2.0 {
            return Err(SolverError::invalid(
                "polar_motion_arcsec",
                format!("each must be within [-2, 2] arcsec (it stays below 0.6), got {x}"),
            ));
        }
    }
    let t = Trajectory::Track {
        reflector,
        site,
        source: sky::Source {
            ra_deg: source.ra_deg,
            dec_deg: source.dec_deg,
        },
        start: feedtrack_solver::astro::Utc::parse(start_utc, "start_utc")?,
        eop: feedtrack_solver::astro::iers::EopChoice {
            ut1_minus_utc_s,
            polar_motion_arcsec: polar_motion_arcsec.map(|p| (p[0], p[1])),
        },
        duration_s,
        step_s,
    };
    t.validate()?;
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn in_ranges(ranges: &[(char, char)], c: char) -> bool {
        ranges.iter().any(|(a, b)| (*a..=*b).contains(&c))
    }

    /// The pattern's two classes are exactly the characters `display_name_problem` refuses
    /// anywhere (control, invisible) and those `trim` removes (white space), over all of
    /// Unicode.
    #[test]
    fn the_name_pattern_states_what_display_name_problem_checks() {
        for c in (0..=0x10FFFF_u32).filter_map(char::from_u32) {
            let invisible = c.is_control()
                || matches!(c, '\u{200B}'..='\u{200F}' | '\u{202A}'..='\u{202E}'
                    | '\u{2060}'..='\u{206F}' | '\u{FEFF}' | '\u{00AD}');
            assert_eq!(
                in_ranges(&INVISIBLE_CHARS, c),
                invisible,
                "{:04X}",
                c as u32
            );
            let blank = c.is_whitespace() || invisible;
            assert_eq!(
                in_ranges(&INVISIBLE_CHARS, c) || in_ranges(&WHITE_SPACE, c),
                blank,
                "{:04X}",
                c as u32
            );
            assert_eq!(
                display_name_problem(&format!("a{c}")).is_none(),
                !invisible,
                "{:04X}",
                c as u32
            );
            assert_eq!(
                display_name_problem(&c.to_string()).is_none(),
                !blank,
                "{:04X}",
                c as u32
            );
        }
        assert_eq!(
            display_name_pattern(),
            "^[^\\u0000-\\u001F\\u007F-\\u009F\\u00AD\\u200B-\\u200F\\u202A-\\u202E\\u2060-\\u206F\
             \\uFEFF]*[^\\u0000-\\u001F\\u007F-\\u009F\\u00AD\\u200B-\\u200F\\u202A-\\u202E\
             \\u2060-\\u206F\\uFEFF\\u0020\\u00A0\\u1680\\u2000-\\u200A\\u2028-\\u2029\\u202F\
             \\u205F\\u3000][^\\u0000-\\u001F\\u007F-\\u009F\\u00AD\\u200B-\\u200F\\u202A-\\u202E\
             \\u2060-\\u206F\\uFEFF]*$"
        );
    }
}
