//! `POST /cable`: one cable on the wire.

use feedtrack_solver::CableSolution;
use feedtrack_solver::mechanics::cable::LowestLocation;
use serde::{Deserialize, Serialize};

use super::system::standard_gravity;

/// Where a cable's lowest point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Location {
    /// At the body attachment.
    Body,
    /// At the anchor.
    Anchor,
    /// Between the ends (a sag below both).
    Interior,
}

impl From<LowestLocation> for Location {
    fn from(l: LowestLocation) -> Self {
        match l {
            LowestLocation::Body => Location::Body,
            LowestLocation::Anchor => Location::Anchor,
            LowestLocation::Interior => Location::Interior,
        }
    }
}

/// One cable: geometry, material and either its length or its horizontal tension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CableRequest {
    /// Horizontal distance from the body attachment to the anchor, m.
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub span_m: f64,
    /// Height of the anchor above the attachment (negative: below), m.
    pub rise_m: f64,
    /// Weight per unstretched metre, N/m (or `linear_density_kg_per_m`).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub weight_n_per_m: Option<f64>,
    /// Mass per unstretched metre, kg/m.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub linear_density_kg_per_m: Option<f64>,
    /// Gravity for `linear_density_kg_per_m`, m/s² (default 9.80665).
    #[serde(default = "standard_gravity")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub gravity_m_s2: f64,
    /// Axial stiffness, N; absent = inextensible.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub ea_n: Option<f64>,
    /// Unstretched length, m (give this or `horizontal_tension_n`).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub unstretched_length_m: Option<f64>,
    /// Horizontal tension, N.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub horizontal_tension_n: Option<f64>,
    /// Points of the curve to return (0 = none; at most 1000).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(maximum = 1000))]
    #[serde(deserialize_with = "super::count")]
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
    /// Where it is: at an end, or between them (a sag below both ends).
    pub location: Location,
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

impl CableAnswer {
    /// The wire form of a solved cable (with `curve_points` points if ≥ 2).
    pub fn from_solution(sol: &CableSolution, curve_points: usize) -> Self {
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
                location: lp.location.into(),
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
}
