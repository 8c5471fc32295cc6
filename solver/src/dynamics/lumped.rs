//! The lumped-mass model of the cabin on its cables (physics.md, "Cable dynamics"): each cable
//! a chain of point masses joined by axial spring-dampers that carry no compression, the anchor
//! end fed by the winch (and, with a backstay, in series with the backstay's stretch), gravity
//! on every node; the cabin a rigid body (Newton–Euler about its centre of mass, attitude a unit
//! quaternion) that also carries the half segments at its attachments.
//!
//! This module holds the state and evaluates the forces and their tangent (the Jacobian blocks
//! of the integrator's Newton iteration and the stiffness of the linearised modes).

use nalgebra::{Matrix3, Matrix3x6, Matrix6, UnitQuaternion, Vector3, Vector6};

use crate::dynamics::arrow::{Arrow, ArrowVec};

/// `[v]×`, the cross-product matrix.
pub fn cross(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// One cable of the lumped model.
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedCable {
    /// Anchor (pulley), world, m.
    pub anchor: Vector3<f64>,
    /// Attachment in the body frame, m.
    pub attachment: Vector3<f64>,
    /// Mass per unstretched metre, kg/m.
    pub mu: f64,
    /// Axial stiffness, N.
    pub ea: f64,
    /// Internal damping of every segment on its strain rate, N·s (MoorDyn's `BA = −ζ`:
    /// `B = ζ ΔL √(EA μ)` with the nominal `ΔL`; a segment's damping tension is `B ℓ̇ / l`).
    pub damping_n_s: f64,
    /// Nominal segment length (the unstretched length at the start over the segment count), m:
    /// the anchor segment is split past 1.5 of it and merged below 0.5.
    pub nominal_m: f64,
    /// Unstretched length of every segment, body side first, m.
    pub seg: Vec<f64>,
    /// Interior node positions (node 1 next to the body … node n−1 next to the anchor), m.
    pub x: Vec<Vector3<f64>>,
    /// Their velocities, m/s.
    pub v: Vec<Vector3<f64>>,
    /// Their accelerations, m/s² (the integrator's state).
    pub a: Vec<Vector3<f64>>,
    /// Backstay `(L_b, T_0)`: its unstretched length and the anchor tension at the start.
    pub backstay: Option<(f64, f64)>,
}

/// The law of one segment at a configuration: tension `T = k (ℓ − r) + c ℓ̇` when `ℓ > r`
/// (never negative), else 0. The damping acts on the rate of the stretched length `ℓ̇` only, as
/// MoorDyn's does: a winch's `ṙ` strains the whole cable, not its anchor segment alone.
#[derive(Debug, Clone, Copy)]
pub struct Law {
    /// Stiffness, N/m.
    pub k: f64,
    /// Rest length, m.
    pub rest: f64,
    /// Damping, N·s/m.
    pub c: f64,
}

impl LumpedCable {
    /// Segments.
    pub fn segments(&self) -> usize {
        self.seg.len()
    }
    /// The span's unstretched length as the statics define it (with a backstay: plus the
    /// material the pulley fed since the start, `(L_b/EA)(T − T₀)`), m.
    pub fn unstretched_length_m(&self, anchor_tension_n: f64) -> f64 {
        let l: f64 = self.seg.iter().sum();
        match self.backstay {
            Some((lb, t0)) => l + lb / self.ea * (anchor_tension_n - t0),
            None => l,
        }
    }
    /// Mass of interior node `j` (1-based as along the cable), kg.
    pub fn node_mass(&self, j: usize) -> f64 {
        0.5 * self.mu * (self.seg[j - 1] + self.seg[j])
    }
    /// Mass the body carries at the attachment (half the first segment), kg.
    pub fn end_mass(&self) -> f64 {
        0.5 * self.mu * self.seg[0]
    }
    /// The law of segment `k` (with a backstay, the anchor segment's spring and damper are in
    /// series with the backstay's).
    pub fn law(&self, k: usize, damping: bool) -> Law {
        let l = self.seg[k];
        let last = k + 1 == self.seg.len();
        let b = if damping { self.damping_n_s } else { 0.0 };
        match (last, self.backstay) {
            (true, Some((lb, t0))) => Law {
                k: self.ea / (l + lb),
                rest: l - lb * t0 / self.ea,
                c: b / (l + lb),
            },
            _ => Law {
                k: self.ea / l,
                rest: l,
                c: b / l,
            },
        }
    }
}

/// The rigid body's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre of mass, m.
    pub p: Vector3<f64>,
    /// Attitude (body → world).
    pub q: UnitQuaternion<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Angular velocity, world, rad/s.
    pub w: Vector3<f64>,
    /// Acceleration, m/s².
    pub a: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub alpha: Vector3<f64>,
}

/// The whole model.
#[derive(Debug, Clone, PartialEq)]
pub struct Lumped {
    /// Gravitational acceleration, m/s².
    pub g: f64,
    /// The cabin's mass, kg.
    pub mass: f64,
    /// Its inertia about the centre of mass, body frame; `None`: a point mass (no rotation).
    pub inertia: Option<Matrix3<f64>>,
    /// The cables.
    pub cables: Vec<LumpedCable>,
    /// The body.
    pub body: BodyState,
}

/// A configuration to evaluate: the body's pose and velocity and every node's, at a time.
#[derive(Debug, Clone)]
pub struct Config {
    /// Centre of mass, m.
    pub p: Vector3<f64>,
    /// Attitude.
    pub q: UnitQuaternion<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub w: Vector3<f64>,
    /// Node positions per cable.
    pub x: Vec<Vec<Vector3<f64>>>,
    /// Node velocities per cable.
    pub xv: Vec<Vec<Vector3<f64>>>,
}

/// What [`Lumped::evaluate`] returns: the net force on every node and the body's net wrench
/// (gravity, cables, the given external load; inertia not included), and each segment's tension.
#[derive(Debug, Clone, Default)]
pub struct Forces {
    /// Body: force, then moment about the centre of mass.
    pub body: Vector6<f64>,
    /// Per cable, per interior node, N.
    pub nodes: Vec<Vec<Vector3<f64>>>,
    /// Per cable, per segment: tension, N.
    pub tension: Vec<Vec<f64>>,
}

/// Coefficients of the tangent: `jacobian = cm·M + ck·K + cc·C` (the integrator's Newton
/// matrix; `(0, 1, 0)` is the stiffness, `(−λ, 1, 0)` the modes' `K − λ M`).
#[derive(Debug, Clone, Copy)]
pub struct TangentCoefficients {
    /// On the mass.
    pub cm: f64,
    /// On the stiffness.
    pub ck: f64,
    /// On the damping.
    pub cc: f64,
}

impl Lumped {
    /// The configuration of the current state.
    pub fn config(&self) -> Config {
        Config {
            p: self.body.p,
            q: self.body.q,
            v: self.body.v,
            w: self.body.w,
            x: self.cables.iter().map(|c| c.x.clone()).collect(),
            xv: self.cables.iter().map(|c| c.v.clone()).collect(),
        }
    }

    /// True for a rigid body (6 dof), false for a point mass (3).
    pub fn rigid(&self) -> bool {
        self.inertia.is_some()
    }

    /// The lever `R b` of every cable at attitude `q`.
    pub fn levers(&self, q: &UnitQuaternion<f64>) -> Vec<Vector3<f64>> {
        self.cables
            .iter()
            .map(|c| {
                if self.rigid() {
                    q * c.attachment
                } else {
                    Vector3::zeros()
                }
            })
            .collect()
    }

    /// The body's 6×6 mass matrix about its centre of mass at attitude `q`, with the half
    /// segments at the attachments: `[[m I, −[S]×], [[S]×, J]]`, `S = Σ mᵢ rᵢ`,
    /// `J = R I Rᵀ + Σ mᵢ [rᵢ]×ᵀ [rᵢ]×`.
    pub fn body_mass(&self, q: &UnitQuaternion<f64>) -> Matrix6<f64> {
        let levers = self.levers(q);
        let mut m_tot = self.mass;
        let mut s = Vector3::zeros();
        let mut j = match &self.inertia {
            Some(ib) => {
                let r = q.to_rotation_matrix();
                r.matrix() * ib * r.matrix().transpose()
            }
            None => Matrix3::identity(),
        };
        for (c, r) in self.cables.iter().zip(&levers) {
            let mi = c.end_mass();
            m_tot += mi;
            s += r * mi;
            let rx = cross(r);
            j += rx.transpose() * rx * mi;
        }
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m_tot));
        if self.rigid() {
            let sx = cross(&s);
            m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sx));
            m.fixed_view_mut::<3, 3>(3, 0).copy_from(&sx);
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
        } else {
            m.fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&Matrix3::identity());
        }
        m
    }

    /// The body's velocity-dependent inertial terms (centripetal and gyroscopic), which the
    /// residual adds to `M a`: `[Σ mᵢ ω×(ω×rᵢ); ω × I_w ω + Σ mᵢ rᵢ × (ω×(ω×rᵢ))]`.
    pub fn body_gyro(&self, q: &UnitQuaternion<f64>, w: &Vector3<f64>) -> Vector6<f64> {
        let mut out = Vector6::zeros();
        if !self.rigid() {
            return out;
        }
        let levers = self.levers(q);
        let r = q.to_rotation_matrix();
        let iw = r.matrix() * self.inertia.unwrap_or_else(Matrix3::zeros) * r.matrix().transpose();
        let mut f = Vector3::zeros();
        let mut t = w.cross(&(iw * w));
        for (c, lever) in self.cables.iter().zip(&levers) {
            let cen = w.cross(&w.cross(lever)) * c.end_mass();
            f += cen;
            t += lever.cross(&cen);
        }
        out.fixed_rows_mut::<3>(0).copy_from(&f);
        out.fixed_rows_mut::<3>(3).copy_from(&t);
        out
    }

    /// Forces at `cfg` (gravity and cables), and with
    /// `tangent`, the Jacobian `cm·M + ck·K + cc·C` of the residual `M a − F` into `arrow` (its
    /// `cm·M` body block at `cfg`'s attitude). `K` is the tangent stiffness `−∂F/∂x` with the
    /// cables' moments under rotation; at an equilibrium it is symmetrised.
    pub fn evaluate(
        &self,
        cfg: &Config,
        damping: bool,
        tangent: Option<(TangentCoefficients, &mut Arrow)>,
    ) -> Forces {
        let levers = self.levers(&cfg.q);
        let gvec = Vector3::new(0.0, 0.0, -self.g);
        let mut forces = Forces {
            body: Vector6::zeros(),
            nodes: Vec::with_capacity(self.cables.len()),
            tension: Vec::with_capacity(self.cables.len()),
        };
        let mut body_f = gvec * self.mass;
        let mut body_t = Vector3::zeros();
        let mut tan = tangent;
        if let Some((tc, arrow)) = tan.as_mut() {
            arrow.body = self.body_mass(&cfg.q) * tc.cm;
            arrow.chains.resize(self.cables.len(), Default::default());
        }
        let w_body = cfg.w;
        for (ci, c) in self.cables.iter().enumerate() {
            let n = c.seg.len();
            let lever = levers[ci];
            let p_attach = cfg.p + lever;
            let v_attach = cfg.v + w_body.cross(&lever);
            let xs = &cfg.x[ci];
            let vs = &cfg.xv[ci];
            let mut nf: Vec<Vector3<f64>> = (1..n).map(|j| gvec * c.node_mass(j)).collect();
            let mut tens = Vec::with_capacity(n);
            // The half segment on the body: its weight at the attachment.
            let end_w = gvec * c.end_mass();
            body_f += end_w;
            body_t += lever.cross(&end_w);
            if let Some((tc, arrow)) = tan.as_mut() {
                let chain = &mut arrow.chains[ci];
                chain.reset(n - 1);
                for j in 1..n {
                    chain.diag[j - 1] = Matrix3::identity() * (tc.cm * c.node_mass(j));
                }
                // The end mass's weight turns with the lever (its moment's derivative).
                if self.rigid() {
                    let g = -(cross(&end_w) * cross(&lever)) * tc.ck;
                    let mut b = arrow.body.fixed_view_mut::<3, 3>(3, 3);
                    b += g;
                }
            }
            for k in 0..n {
                // Segment k from node k (body side) to node k+1 (anchor side).
                let (xa, va) = if k == 0 {
                    (p_attach, v_attach)
                } else {
                    (xs[k - 1], vs[k - 1])
                };
                let (xb, vb) = if k + 1 == n {
                    (c.anchor, Vector3::zeros())
                } else {
                    (xs[k], vs[k])
                };
                let d = xb - xa;
                let len = d.norm();
                let e = if len > 0.0 { d / len } else { Vector3::z() };
                let law = c.law(k, damping);
                let taut = len > law.rest;
                let stretch_rate = e.dot(&(vb - va));
                let t = if taut {
                    (law.k * (len - law.rest) + law.c * stretch_rate).max(0.0)
                } else {
                    0.0
                };
                tens.push(t);
                let f = e * t; // on the body-side node, toward the anchor side
                if k == 0 {
                    body_f += f;
                    body_t += lever.cross(&f);
                } else {
                    nf[k - 1] += f;
                }
                if k + 1 < n {
                    nf[k] -= f;
                }
                if let Some((tc, arrow)) = tan.as_mut() {
                    let (kk, cc) = if taut && t > 0.0 {
                        (law.k, law.c)
                    } else {
                        (0.0, 0.0)
                    };
                    let eet = e * e.transpose();
                    let geo = if len > 0.0 { t / len } else { 0.0 };
                    let j =
                        (eet * kk + (Matrix3::identity() - eet) * geo) * tc.ck + eet * (cc * tc.cc);
                    let chain = &mut arrow.chains[ci];
                    // Body-side end.
                    if k == 0 {
                        let tm = lever_map(&lever, self.rigid());
                        let mut b = arrow.body;
                        b += tm.transpose() * j * tm;
                        if self.rigid() {
                            // The moment r × f turns with r: −∂(r × f)/∂θ = −[f]× [r]×.
                            let g = -(cross(&f) * cross(&lever)) * tc.ck;
                            let mut bb = b.fixed_view_mut::<3, 3>(3, 3);
                            bb += g;
                        }
                        arrow.body = b;
                        if k + 1 < n {
                            chain.couple -= j * tm;
                        }
                    } else {
                        chain.diag[k - 1] += j;
                    }
                    if k + 1 < n {
                        chain.diag[k] += j;
                        if k > 0 {
                            chain.off[k - 1] -= j;
                        }
                    }
                }
            }
            forces.nodes.push(nf);
            forces.tension.push(tens);
        }
        forces.body.fixed_rows_mut::<3>(0).copy_from(&body_f);
        if self.rigid() {
            forces.body.fixed_rows_mut::<3>(3).copy_from(&body_t);
        }
        forces
    }

    /// Kinetic plus potential energy (gravity, the segments' springs), J.
    pub fn energy(&self) -> f64 {
        let b = &self.body;
        let m6 = self.body_mass(&b.q);
        let mut vel = Vector6::zeros();
        vel.fixed_rows_mut::<3>(0).copy_from(&b.v);
        if self.rigid() {
            vel.fixed_rows_mut::<3>(3).copy_from(&b.w);
        }
        let mut e = 0.5 * vel.dot(&(m6 * vel));
        let levers = self.levers(&b.q);
        e += self.g * self.mass * b.p.z;
        for (c, lever) in self.cables.iter().zip(&levers) {
            let n = c.seg.len();
            let pa = b.p + lever;
            e += self.g * c.end_mass() * pa.z;
            for j in 1..n {
                let m = c.node_mass(j);
                e += 0.5 * m * c.v[j - 1].norm_squared() + self.g * m * c.x[j - 1].z;
            }
            for k in 0..n {
                let xa = if k == 0 { pa } else { c.x[k - 1] };
                let xb = if k + 1 == n { c.anchor } else { c.x[k] };
                let law = c.law(k, false);
                let s = ((xb - xa).norm() - law.rest).max(0.0);
                e += 0.5 * law.k * s * s;
            }
        }
        e
    }

    /// A vector shaped like this model (body + every interior node).
    pub fn zeros(&self) -> ArrowVec {
        ArrowVec {
            body: Vector6::zeros(),
            nodes: self
                .cables
                .iter()
                .map(|c| vec![Vector3::zeros(); c.x.len()])
                .collect(),
        }
    }
}

/// `T = [I  −[r]×]`: the attachment's move for a body move `(δp, δθ)` (a point mass: `[I 0]`).
pub fn lever_map(lever: &Vector3<f64>, rigid: bool) -> Matrix3x6<f64> {
    let mut t = Matrix3x6::zeros();
    t.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    if rigid {
        t.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-cross(lever)));
    }
    t
}
