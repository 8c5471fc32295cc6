//! The batch operations: N poses (inverse) or N sets of lengths (forward) from NumPy arrays,
//! solved on every core (`feedtrack_solver::parallel::map`) with the GIL released, answered as
//! a dict of arrays.
//!
//! The poses are cut into contiguous pieces (one per core when warm). In a piece each pose is solved
//! warm from the one before (as a trajectory is: the equilibrium continuous with it), the first
//! cold (the API's whole search, its taut equilibrium); `warm=False` solves every pose cold,
//! exactly as `POST /inverse` does one. Forward solves are cold by default (from the system's
//! home pose, or `initial_pose`, as `POST /forward`).
//!
//! Every input is checked before anything is solved (the API's pose validation, each error
//! naming its row: `quaternions[17]`); a pose the physics refuses (infeasible, no equilibrium,
//! a vertical cable) is a row with that error code as its `status`, zeros in its numbers and
//! its message in `errors`. No answer holds NaN or infinity: a row that would is `not_finite`.

use std::collections::BTreeMap;

use feedtrack_api::wire::{OrientationJson, PoseJson, SystemJson};
use feedtrack_api::{ApiError, ErrorCode, MAX_TRAJECTORY_SAMPLES, ops, parse};
use feedtrack_solver::mechanics::body::AtPose;
use feedtrack_solver::mechanics::verdict::Judge;
use feedtrack_solver::{
    CableResult, FieldPath, ForwardSolver, InverseSolver, Motion, Pose, Solution, SolverError,
    System, ViolationKind,
};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;

use crate::error::to_py;

/// The columns of `violations`, in order (the API's `violations[].kind`).
pub const VIOLATION_KINDS: [&str; 4] = ["min_tension", "max_tension", "clearance", "unstable"];
/// A row's `status` besides an error code: solved and feasible, or solved with a verdict broken.
/// (`solved`: not judged, `verdicts=False`).
pub const STATUSES: [&str; 3] = ["ok", "limits", "solved"];

fn kind_column(k: ViolationKind) -> usize {
    match k {
        ViolationKind::MinTension => 0,
        ViolationKind::MaxTension => 1,
        ViolationKind::Clearance => 2,
        ViolationKind::Unstable => 3,
    }
}

/// `{"preset": …}` or `{"system": {…}}`: the system of a batch, parsed as a request's.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SystemRef {
    #[serde(default)]
    preset: Option<String>,
    #[serde(default)]
    system: Option<SystemJson>,
}

fn system_of(text: &str) -> Result<System, ApiError> {
    let r: SystemRef = parse(text.as_bytes())?;
    ops::resolve(&r.preset, &r.system)
}

fn invalid(field: FieldPath, message: impl Into<String>) -> ApiError {
    SolverError::invalid(field, message).into()
}

/// The array's rows of `width` numbers, or an error naming `name`.
fn rows(
    name: &'static str,
    a: &PyReadonlyArray2<'_, f64>,
    n: Option<usize>,
    width: usize,
) -> Result<Vec<f64>, ApiError> {
    let shape = a.shape();
    if shape[1] != width || n.is_some_and(|n| shape[0] != n) {
        let rows = n.map_or("N".to_string(), |n| n.to_string());
        return Err(invalid(
            FieldPath::new(name),
            format!("must have shape ({rows}, {width}), got {shape:?}"),
        ));
    }
    if shape[0] > MAX_TRAJECTORY_SAMPLES {
        return Err(ApiError::TooManySamples {
            requested: shape[0],
            limit: MAX_TRAJECTORY_SAMPLES,
            field: name.into(),
        });
    }
    Ok(a.as_array().iter().copied().collect())
}

/// The optional (N, 3) motion arrays, each row finite.
fn motion_rows(
    name: &'static str,
    a: &Option<PyReadonlyArray2<'_, f64>>,
    n: usize,
) -> Result<Option<Vec<f64>>, ApiError> {
    let Some(a) = a else { return Ok(None) };
    let v = rows(name, a, Some(n), 3)?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid(
            FieldPath::new(name).at(i / 3),
            format!("must be finite numbers, got {}", v[i]),
        ));
    }
    Ok(Some(v))
}

/// The validated poses: each through the API's own [`PoseJson::to_pose`], errors naming the
/// row (`positions[i]` or `quaternions[i]`).
fn poses(positions: &[f64], quaternions: Option<&[f64]>) -> Result<Vec<Pose>, ApiError> {
    let n = positions.len() / 3;
    (0..n)
        .map(|i| {
            let p = &positions[3 * i..3 * i + 3];
            let pose = PoseJson {
                position_m: [p[0], p[1], p[2]],
                orientation: quaternions.map(|q| OrientationJson {
                    quaternion_wxyz: Some([q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]]),
                    ..Default::default()
                }),
            };
            pose.to_pose().map_err(|e| {
                let name = match &e {
                    SolverError::InvalidInput { field, .. }
                        if field.to_string().starts_with("orientation") =>
                    {
                        "quaternions"
                    }
                    _ => "positions",
                };
                let message = match e {
                    SolverError::InvalidInput { reason, .. } => reason,
                    other => other.to_string(),
                };
                invalid(FieldPath::new(name).at(i), message)
            })
        })
        .collect()
}

/// The numbers of a solved row (a judged [`Solution`] or an [`Unjudged`] one).
struct Solved<'a> {
    cables: &'a [CableResult],
    pose: &'a Pose,
    residual_n: f64,
    iterations: usize,
}

/// Every row's answers, allocated once for all N rows; each piece writes its own rows through
/// its [`Rows`] (no piece's answers are copied afterwards).
struct Columns {
    n: usize,
    cables: usize,
    /// Whether the rows carry winch speeds (a moving pose).
    has_rates: bool,
    /// Whether the rows carry the pose (the forward problem's answer).
    has_pose: bool,
    /// Per pose × cable, row-major, one vector per column of [`CABLE_COLUMNS`].
    per_cable: Vec<Vec<f64>>,
    rates: Vec<f64>,
    position: Vec<f64>,
    quaternion: Vec<f64>,
    feasible: Vec<bool>,
    violations: Vec<bool>,
    iterations: Vec<u64>,
    residual: Vec<f64>,
    status: Vec<&'static str>,
    errors: Vec<(usize, String)>,
}

/// One piece's rows of [`Columns`], written in order from its first.
struct Rows<'a> {
    cables: usize,
    /// The next row to write, counted from the piece's first.
    next: usize,
    per_cable: Vec<&'a mut [f64]>,
    rates: &'a mut [f64],
    position: &'a mut [f64],
    quaternion: &'a mut [f64],
    feasible: &'a mut [bool],
    violations: &'a mut [bool],
    iterations: &'a mut [u64],
    residual: &'a mut [f64],
    status: &'a mut [&'static str],
    errors: Vec<(usize, String)>,
}

/// `s` cut into consecutive pieces of `lens[k] × width` elements.
fn cut<'a, T>(mut s: &'a mut [T], lens: &[usize], width: usize) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(lens.len());
    for &len in lens {
        let at = (len * width).min(s.len());
        let (head, tail) = std::mem::take(&mut s).split_at_mut(at);
        out.push(head);
        s = tail;
    }
    out
}

/// The per-cable columns, with the API's names (`cables[].…`).
const CABLE_COLUMNS: [&str; 9] = [
    "unstretched_length_m",
    "horizontal_tension_n",
    "vertical_force_body_n",
    "vertical_force_anchor_n",
    "anchor_azimuth_deg",
    "tension_body_n",
    "tension_anchor_n",
    "tension_max_n",
    "tension_min_n",
];

impl Columns {
    fn new(n: usize, cables: usize, has_rates: bool, has_pose: bool) -> Self {
        let pose_rows = if has_pose { n } else { 0 };
        Columns {
            n,
            cables,
            has_rates,
            has_pose,
            per_cable: (0..CABLE_COLUMNS.len())
                .map(|_| vec![0.0; n * cables])
                .collect(),
            rates: vec![0.0; if has_rates { n * cables } else { 0 }],
            position: vec![0.0; 3 * pose_rows],
            quaternion: vec![0.0; 4 * pose_rows],
            feasible: vec![false; n],
            violations: vec![false; 4 * n],
            iterations: vec![0; n],
            residual: vec![0.0; n],
            status: vec![""; n],
            errors: Vec::new(),
        }
    }

    /// Each piece's rows (`ranges`: consecutive, from 0), each in a mutex for the thread that
    /// takes it.
    fn pieces(
        &mut self,
        ranges: &[std::ops::Range<usize>],
    ) -> Vec<std::sync::Mutex<Option<Rows<'_>>>> {
        let lens: Vec<usize> = ranges.iter().map(|r| r.len()).collect();
        let c = self.cables;
        let pose_lens: Vec<usize> = lens
            .iter()
            .map(|l| if self.has_pose { *l } else { 0 })
            .collect();
        let rate_lens: Vec<usize> = lens
            .iter()
            .map(|l| if self.has_rates { *l } else { 0 })
            .collect();
        let mut per_cable: Vec<std::vec::IntoIter<&mut [f64]>> = self
            .per_cable
            .iter_mut()
            .map(|col| cut(col, &lens, c).into_iter())
            .collect();
        let mut rates = cut(&mut self.rates, &rate_lens, c).into_iter();
        let mut position = cut(&mut self.position, &pose_lens, 3).into_iter();
        let mut quaternion = cut(&mut self.quaternion, &pose_lens, 4).into_iter();
        let mut feasible = cut(&mut self.feasible, &lens, 1).into_iter();
        let mut violations = cut(&mut self.violations, &lens, 4).into_iter();
        let mut iterations = cut(&mut self.iterations, &lens, 1).into_iter();
        let mut residual = cut(&mut self.residual, &lens, 1).into_iter();
        let mut status = cut(&mut self.status, &lens, 1).into_iter();
        (0..lens.len())
            .map(|_| {
                std::sync::Mutex::new(Some(Rows {
                    cables: c,
                    next: 0,
                    per_cable: per_cable
                        .iter_mut()
                        .map(|it| it.next().unwrap_or_default())
                        .collect(),
                    rates: rates.next().unwrap_or_default(),
                    position: position.next().unwrap_or_default(),
                    quaternion: quaternion.next().unwrap_or_default(),
                    feasible: feasible.next().unwrap_or_default(),
                    violations: violations.next().unwrap_or_default(),
                    iterations: iterations.next().unwrap_or_default(),
                    residual: residual.next().unwrap_or_default(),
                    status: status.next().unwrap_or_default(),
                    errors: Vec::new(),
                }))
            })
            .collect()
    }

    /// The dict of arrays. `judged`: include `feasible` and `violations` (not when the
    /// verdicts were not asked); the pose columns when the rows carry them.
    fn into_dict<'py>(self, py: Python<'py>, judged: bool) -> PyResult<Bound<'py, PyDict>> {
        let n = self.n;
        let c = self.cables;
        let d = PyDict::new(py);
        if self.has_pose {
            d.set_item(
                "position_m",
                PyArray1::from_vec(py, self.position).reshape([n, 3])?,
            )?;
            d.set_item(
                "quaternion_wxyz",
                PyArray1::from_vec(py, self.quaternion).reshape([n, 4])?,
            )?;
        }
        for (name, col) in CABLE_COLUMNS.iter().zip(self.per_cable) {
            d.set_item(*name, PyArray1::from_vec(py, col).reshape([n, c])?)?;
        }
        if self.has_rates {
            d.set_item(
                "length_rate_m_s",
                PyArray1::from_vec(py, self.rates).reshape([n, c])?,
            )?;
        }
        if judged {
            d.set_item("feasible", PyArray1::from_vec(py, self.feasible))?;
            let v: Bound<'py, PyArray2<bool>> =
                PyArray1::from_vec(py, self.violations).reshape([n, 4])?;
            d.set_item("violations", v)?;
            d.set_item("violation_kinds", VIOLATION_KINDS.to_vec())?;
        }
        d.set_item("iterations", PyArray1::from_vec(py, self.iterations))?;
        d.set_item("residual_n", PyArray1::from_vec(py, self.residual))?;
        // The statuses as indices into the distinct names (the wrapper makes the string array):
        // a list of N Python strings costs more than the solves of a warm batch.
        let mut names: Vec<&'static str> = Vec::new();
        let index: Vec<u8> = self
            .status
            .iter()
            .map(|s| match names.iter().position(|x| x == s) {
                Some(i) => i as u8,
                None => {
                    names.push(s);
                    (names.len() - 1) as u8
                }
            })
            .collect();
        d.set_item("status_index", PyArray1::from_vec(py, index))?;
        d.set_item("status_names", names)?;
        let errors: BTreeMap<usize, String> = self.errors.into_iter().collect();
        d.set_item("errors", errors)?;
        Ok(d)
    }
}

impl Rows<'_> {
    /// Writes a judged solution's row (see [`Rows::push_cables`]).
    fn push(&mut self, row: usize, s: &Solution, rates: Option<&[f64]>) {
        let solved = Solved {
            cables: &s.cables,
            pose: &s.pose,
            residual_n: s.residual_n,
            iterations: s.iterations,
        };
        let mut kinds = [false; 4];
        for x in &s.verdicts.violations {
            kinds[kind_column(x.kind)] = true;
        }
        self.push_cables(row, &solved, Some(kinds), rates);
    }

    /// Writes a solved row (with the kinds of verdict it breaks, indexed as
    /// [`VIOLATION_KINDS`], or `None`: not judged, status `solved`), or a `not_finite` one when
    /// a number is not finite.
    fn push_cables(
        &mut self,
        row: usize,
        s: &Solved<'_>,
        kinds: Option<[bool; 4]>,
        rates: Option<&[f64]>,
    ) {
        let (i, c) = (self.next, self.cables);
        let mut finite = true;
        for (j, cr) in s.cables.iter().enumerate().take(c) {
            let k = &cr.cable;
            let values = [
                k.unstretched_length_m,
                k.horizontal_tension_n,
                k.vertical_force_body_n,
                k.vertical_force_anchor_n(),
                cr.azimuth_deg(),
                k.tension_body_n(),
                k.tension_anchor_n(),
                k.tension_max_n(),
                k.tension_min_n(),
            ];
            for (col, x) in self.per_cable.iter_mut().zip(values) {
                finite &= x.is_finite();
                if let Some(slot) = col.get_mut(i * c + j) {
                    *slot = x;
                }
            }
        }
        let p = s.pose;
        let q = p.orientation;
        let pose = [
            p.position_m.x,
            p.position_m.y,
            p.position_m.z,
            q.w,
            q.i,
            q.j,
            q.k,
        ];
        let finite = finite
            && pose.iter().all(|x| x.is_finite())
            && s.residual_n.is_finite()
            && rates.is_none_or(|r| r.iter().all(|x| x.is_finite()));
        if !finite {
            // Over what was written: zeros.
            self.push_error(
                row,
                ErrorCode::NotFinite,
                "the answer holds a number that is not finite".into(),
            );
            return;
        }
        if let (Some(r), Some(out)) = (rates, self.rates.get_mut(i * c..(i + 1) * c)) {
            out.copy_from_slice(&r[..c.min(r.len())]);
        }
        if let Some(out) = self.position.get_mut(3 * i..3 * i + 3) {
            out.copy_from_slice(&pose[..3]);
        }
        if let Some(out) = self.quaternion.get_mut(4 * i..4 * i + 4) {
            out.copy_from_slice(&pose[3..]);
        }
        let status = match kinds {
            Some(k) if k.iter().any(|x| *x) => "limits",
            Some(_) => "ok",
            None => "solved",
        };
        if let Some(out) = self.violations.get_mut(4 * i..4 * i + 4) {
            out.copy_from_slice(&kinds.unwrap_or_default());
        }
        self.finish(status == "ok", s.iterations as u64, s.residual_n, status);
    }

    /// The row's last columns, and on to the next row.
    fn finish(&mut self, feasible: bool, iterations: u64, residual: f64, status: &'static str) {
        let i = self.next;
        if let Some(x) = self.feasible.get_mut(i) {
            *x = feasible;
        }
        if let Some(x) = self.iterations.get_mut(i) {
            *x = iterations;
        }
        if let Some(x) = self.residual.get_mut(i) {
            *x = residual;
        }
        if let Some(x) = self.status.get_mut(i) {
            *x = status;
        }
        self.next += 1;
    }

    /// Writes a row the solver refused: zeros, its code as the status, its message kept.
    fn push_error(&mut self, row: usize, code: ErrorCode, message: String) {
        let (i, c) = (self.next, self.cables);
        for col in &mut self.per_cable {
            if let Some(out) = col.get_mut(i * c..(i + 1) * c) {
                out.fill(0.0);
            }
        }
        if let Some(out) = self.rates.get_mut(i * c..(i + 1) * c) {
            out.fill(0.0);
        }
        if let Some(out) = self.position.get_mut(3 * i..3 * i + 3) {
            out.fill(0.0);
        }
        if let Some(out) = self.quaternion.get_mut(4 * i..4 * i + 4) {
            out.fill(0.0);
        }
        if let Some(out) = self.violations.get_mut(4 * i..4 * i + 4) {
            out.fill(false);
        }
        self.finish(false, 0, 0.0, code.as_str());
        self.errors.push((row, message));
    }

    fn push_solver_error(&mut self, row: usize, e: SolverError) {
        let e = ApiError::from(e);
        self.push_error(row, e.code(), e.to_string());
    }
}

/// Contiguous pieces of `0..n`. Warm: one per core, since each piece starts with a cold solve
/// (the whole search: 0.5 to 40 ms at fast-like poses, against ~1 µs for a warm one), and the
/// warm solves cost alike. Cold (every pose searched): a few per core, so that uneven pieces
/// balance.
fn pieces(n: usize, warm: bool) -> Vec<std::ops::Range<usize>> {
    let threads = feedtrack_solver::parallel::threads();
    let per_core = if warm { 1 } else { 4 };
    let count = (threads * per_core).clamp(1, n.max(1));
    let size = n.div_ceil(count).max(1);
    (0..n).step_by(size).map(|a| a..(a + size).min(n)).collect()
}

/// `inverse_batch(system_json, positions, …)`: see the module's documentation and
/// `feedtrack.inverse`.
#[pyfunction]
#[pyo3(signature = (system, positions, quaternions=None, velocities=None, accelerations=None,
    angular_velocities=None, angular_accelerations=None, warm=true, verdicts=true))]
#[allow(clippy::too_many_arguments)]
pub fn inverse_batch<'py>(
    py: Python<'py>,
    system: &str,
    positions: PyReadonlyArray2<'py, f64>,
    quaternions: Option<PyReadonlyArray2<'py, f64>>,
    velocities: Option<PyReadonlyArray2<'py, f64>>,
    accelerations: Option<PyReadonlyArray2<'py, f64>>,
    angular_velocities: Option<PyReadonlyArray2<'py, f64>>,
    angular_accelerations: Option<PyReadonlyArray2<'py, f64>>,
    warm: bool,
    verdicts: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let checked = (|| {
        let sys = system_of(system)?;
        let p = rows("positions", &positions, None, 3)?;
        let n = p.len() / 3;
        let q = match &quaternions {
            Some(q) => Some(rows("quaternions", q, Some(n), 4)?),
            None => None,
        };
        let poses = poses(&p, q.as_deref())?;
        let motion = [
            motion_rows("velocities", &velocities, n)?,
            motion_rows("accelerations", &accelerations, n)?,
            motion_rows("angular_velocities", &angular_velocities, n)?,
            motion_rows("angular_accelerations", &angular_accelerations, n)?,
        ];
        // The system checked once (and named), before the pieces each build their solver.
        InverseSolver::new(sys.clone()).map_err(|e| ApiError::from(e.under("system")))?;
        Ok::<_, ApiError>((sys, poses, motion))
    })();
    let (sys, poses, motion) = checked.map_err(|e| to_py(py, &e))?;
    let moving = motion[0].is_some() || motion[2].is_some();
    let motion_at = |i: usize| {
        let v = |m: &Option<Vec<f64>>| {
            m.as_ref().map_or(Vector3::zeros(), |m| {
                Vector3::new(m[3 * i], m[3 * i + 1], m[3 * i + 2])
            })
        };
        Motion {
            velocity_m_s: v(&motion[0]),
            acceleration_m_s2: v(&motion[1]),
            angular_velocity_rad_s: v(&motion[2]),
            angular_acceleration_rad_s2: v(&motion[3]),
        }
    };
    let cables = sys.cables.len();
    let answer = py.detach(|| {
        let pieces = pieces(poses.len(), warm);
        let mut columns = Columns::new(poses.len(), cables, moving, false);
        let slots = columns.pieces(&pieces);
        let errors = feedtrack_solver::parallel::map(pieces.len(), |k| {
            let range = pieces[k].clone();
            let Some(mut out) = slots[k].lock().ok().and_then(|mut s| s.take()) else {
                return Vec::new();
            };
            let Ok(mut solver) = InverseSolver::new(sys.clone()) else {
                // Checked above; kept total rather than unwrapped.
                for i in range {
                    out.push_error(i, ErrorCode::Internal, "the system".into());
                }
                return out.errors;
            };
            // The verdicts' kinds (the exact judge's, its clearance search only where a
            // certified bound cannot clear a cable), the system's constants once per piece.
            let judge = Judge::new(&sys);
            let mut solved = Vec::with_capacity(cables);
            for i in range {
                if !warm {
                    solver.reset();
                }
                let m = motion_at(i);
                match solver.solve_into(&poses[i], &m, &mut solved) {
                    Ok((iterations, residual_n)) => {
                        // Winch speeds for a moving pose, as POST /inverse gives them: exact
                        // for its velocities, the load held steady.
                        let rates = match moving {
                            true => match solver.length_rates(&m, Default::default()) {
                                Some(r) => Some(r),
                                None => {
                                    out.push_error(
                                        i,
                                        ErrorCode::NoEquilibrium,
                                        "the equilibrium matrix is singular: no winch speeds"
                                            .into(),
                                    );
                                    continue;
                                }
                            },
                            false => None,
                        };
                        let row = Solved {
                            cables: &solved,
                            pose: &poses[i],
                            residual_n,
                            iterations,
                        };
                        let kinds = verdicts.then(|| {
                            let k = judge.kinds(&AtPose {
                                pose: &poses[i],
                                cables: &solved,
                            });
                            let mut columns = [false; 4];
                            for (kind, broken) in ViolationKind::ALL.into_iter().zip(k) {
                                columns[kind_column(kind)] = broken;
                            }
                            columns
                        });
                        out.push_cables(i, &row, kinds, rates.as_deref());
                    }
                    Err(e) => out.push_solver_error(i, e),
                }
            }
            out.errors
        });
        drop(slots);
        columns.errors = errors.into_iter().flatten().collect();
        columns
    });
    answer.into_dict(py, verdicts)
}

/// `forward_batch(system_json, lengths, initial_pose_json=None, warm=False)`: see
/// `feedtrack.forward`.
#[pyfunction]
#[pyo3(signature = (system, lengths, initial_pose=None, warm=false))]
pub fn forward_batch<'py>(
    py: Python<'py>,
    system: &str,
    lengths: PyReadonlyArray2<'py, f64>,
    initial_pose: Option<&str>,
    warm: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let checked = (|| {
        let sys = system_of(system)?;
        let l = rows("lengths", &lengths, None, sys.cables.len())?;
        let init = match initial_pose {
            Some(text) => {
                let p: PoseJson = feedtrack_api::from_value(
                    serde_json::from_str(text)
                        .map_err(|e| ApiError::MalformedJson(e.to_string()))?,
                    "initial_pose.",
                )?;
                Some(p.to_pose().map_err(|e| e.under("initial_pose"))?)
            }
            None => None,
        };
        ForwardSolver::new(sys.clone()).map_err(|e| ApiError::from(e.under("system")))?;
        Ok::<_, ApiError>((sys, l, init))
    })();
    let (sys, l, init) = checked.map_err(|e| to_py(py, &e))?;
    let cables = sys.cables.len();
    let n = l.len().checked_div(cables).unwrap_or(0);
    let answer = py.detach(|| {
        let pieces = pieces(n, warm);
        let mut columns = Columns::new(n, cables, false, true);
        let slots = columns.pieces(&pieces);
        let errors = feedtrack_solver::parallel::map(pieces.len(), |k| {
            let range = pieces[k].clone();
            let Some(mut out) = slots[k].lock().ok().and_then(|mut s| s.take()) else {
                return Vec::new();
            };
            let Ok(mut solver) = ForwardSolver::new(sys.clone()) else {
                for i in range {
                    out.push_error(i, ErrorCode::Internal, "the system".into());
                }
                return out.errors;
            };
            for i in range {
                if !warm {
                    solver.reset();
                }
                match solver.solve(&l[i * cables..(i + 1) * cables], init.as_ref()) {
                    Ok(s) => out.push(i, &s, None),
                    Err(e) => {
                        solver.reset();
                        out.push_solver_error(i, e)
                    }
                }
            }
            out.errors
        });
        drop(slots);
        columns.errors = errors.into_iter().flatten().collect();
        columns
    });
    answer.into_dict(py, true)
}
