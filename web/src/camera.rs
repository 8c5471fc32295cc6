//! Orbit camera around a target: drag to rotate, wheel to zoom, right-drag to pan.
//!
//! The view basis is built from yaw and pitch directly (right = (sin yaw, −cos yaw, 0)), not from
//! a "look-at with up = z", so looking straight down or up (pitch ±90°) is not singular.

use nalgebra::{Matrix4, Vector3};

/// An orbit camera (world frame z up).
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at, m.
    pub target: Vector3<f32>,
    /// Azimuth of the viewing direction from +x, rad.
    pub yaw: f32,
    /// Elevation of the viewing direction (negative: looking down), rad, within ±π/2.
    pub pitch: f32,
    /// Distance from the target, m.
    pub distance: f32,
    /// Vertical field of view, rad.
    pub fov_y: f32,
    /// Nearest the camera may come to its target, m (outside the cabin).
    pub min_distance: f32,
    /// Farthest, m.
    pub max_distance: f32,
}

impl OrbitCamera {
    /// Looking at `target` from `distance`, down 25°.
    pub fn new(target: Vector3<f32>, distance: f32) -> Self {
        Self {
            target,
            yaw: 0.9,
            pitch: -0.45,
            distance,
            fov_y: 0.8,
            min_distance: 1.0,
            max_distance: 1e5,
        }
    }

    /// This camera with zoom limits `[near, far]`, m (the distance clamped into them).
    pub fn with_limits(mut self, near: f32, far: f32) -> Self {
        self.min_distance = near.max(0.01);
        self.max_distance = far.max(self.min_distance);
        self.distance = self.distance.clamp(self.min_distance, self.max_distance);
        self
    }

    /// This camera moved (its target and distance; its direction and field of view kept) so
    /// that every point of `points` is on screen, within `fill` of the half-width and
    /// half-height (normalised device coordinates) for a viewport of `aspect` (width / height),
    /// as near as that allows (the points span ±`fill` in the tighter dimension) and centred
    /// in both; the target is the middle of the points' depths, on the view's axis.
    ///
    /// In the view's frame (right r, up u, forward f) a point p is within ±fill across when
    /// `|(p − e)·r| · tx ≤ fill · (p − e)·f` for the eye e: two half-planes per point whose
    /// normals are the same for every point, so the eyes that hold all of them form a wedge
    /// (the r–f plane, and likewise the u–f plane) whose apex is found exactly. The eye goes to
    /// the nearer of the two apexes' depths; across the looser dimension it is then moved
    /// (which changes no point's depth nor its place in the other dimension) until the points'
    /// extremes there are symmetric.
    pub fn framed(mut self, points: &[Vector3<f32>], aspect: f32, fill: f32) -> Self {
        if points.is_empty() || !(aspect.is_finite() && aspect > 0.0) {
            return self;
        }
        let fill = fill.clamp(0.05, 1.0);
        let (r, u, f) = (self.right(), self.up(), self.forward());
        let ty = 1.0 / (0.5 * self.fov_y).tan();
        let k = [ty / aspect / fill, ty / fill];
        // Each point in the view's frame: across (r), up (u), along (f), in f64.
        let q: Vec<[f64; 3]> = points
            .iter()
            .map(|p| [p.dot(&r) as f64, p.dot(&u) as f64, p.dot(&f) as f64])
            .collect();
        let (c0, c1) = q
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[2]), b.max(p[2])));
        let extent = points
            .iter()
            .fold(0.0f32, |m, p| m.max((p - points[0]).norm()))
            .max(1e-3) as f64;
        // Per dimension the wedge's apex: (the eye's coordinate there, its depth).
        let apex = |i: usize| {
            let k = k[i] as f64;
            let lo = q.iter().map(|p| p[2] - k * p[i]).fold(f64::MAX, f64::min);
            let hi = q.iter().map(|p| p[2] + k * p[i]).fold(f64::MAX, f64::min);
            ((hi - lo) / (2.0 * k), 0.5 * (lo + hi))
        };
        let (ax, ay) = (apex(0), apex(1));
        // A hair behind, so that no point is at the eye.
        let depth = ax.1.min(ay.1).min(c0 - 1e-3 * extent);
        let mut eye = [ax.0, ay.0];
        // The looser dimension centred: the sum of its extremes falls as the eye moves along it.
        let loose = usize::from(ax.1 < ay.1);
        let sum = |e: f64| {
            let (mut a, mut b) = (f64::MAX, f64::MIN);
            for p in &q {
                let x = (p[loose] - e) / (p[2] - depth);
                (a, b) = (a.min(x), b.max(x));
            }
            a + b
        };
        let (mut lo, mut hi) = (eye[loose] - 2.0 * extent, eye[loose] + 2.0 * extent);
        if sum(lo) >= 0.0 && sum(hi) <= 0.0 {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if sum(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            eye[loose] = 0.5 * (lo + hi);
        }
        let distance = (0.5 * (c0 + c1) - depth).max(1e-3 * extent);
        let e = r * eye[0] as f32 + u * eye[1] as f32 + f * depth as f32;
        self.distance = distance as f32;
        self.target = e + f * self.distance;
        self
    }

    /// `p` on screen: normalised device coordinates (x right, y up, in ±1 when visible), or
    /// `None` when behind the camera.
    pub fn project(&self, p: Vector3<f32>, aspect: f32, scene_radius: f32) -> Option<[f32; 2]> {
        let v = self.view_proj(aspect, scene_radius) * nalgebra::Vector4::new(p.x, p.y, p.z, 1.0);
        (v.w > 1e-6).then(|| [v.x / v.w, v.y / v.w])
    }

    /// Unit vector from the eye toward the target.
    pub fn forward(&self) -> Vector3<f32> {
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        Vector3::new(cp * cy, cp * sy, sp)
    }

    /// Screen-right unit vector.
    pub fn right(&self) -> Vector3<f32> {
        let (sy, cy) = self.yaw.sin_cos();
        Vector3::new(sy, -cy, 0.0)
    }

    /// Screen-up unit vector.
    pub fn up(&self) -> Vector3<f32> {
        self.right().cross(&self.forward())
    }

    /// The eye position.
    pub fn eye(&self) -> Vector3<f32> {
        self.target - self.forward() * self.distance
    }

    /// View-projection matrix (right-handed, depth in [0, 1] as wgpu expects).
    pub fn view_proj(&self, aspect: f32, scene_radius: f32) -> Matrix4<f32> {
        let (r, u, f) = (self.right(), self.up(), self.forward());
        let e = self.eye();
        #[rustfmt::skip]
        let view = Matrix4::new(
            r.x, r.y, r.z, -r.dot(&e),
            u.x, u.y, u.z, -u.dot(&e),
            -f.x, -f.y, -f.z, f.dot(&e),
            0.0, 0.0, 0.0, 1.0,
        );
        let near = (self.distance * 0.01).max(0.05);
        let far = self.distance + 4.0 * scene_radius.max(1.0);
        let t = 1.0 / (0.5 * self.fov_y).tan();
        #[rustfmt::skip]
        let proj = Matrix4::new(
            t / aspect.max(1e-6), 0.0, 0.0, 0.0,
            0.0, t, 0.0, 0.0,
            0.0, 0.0, far / (near - far), near * far / (near - far),
            0.0, 0.0, -1.0, 0.0,
        );
        proj * view
    }

    /// Rotates by a drag of `(dx, dy)` CSS pixels.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.006;
        self.pitch = (self.pitch - dy * 0.006)
            .clamp(-std::f32::consts::FRAC_PI_2, std::f32::consts::FRAC_PI_2);
    }

    /// Zooms by `factor` (< 1: closer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(self.min_distance, self.max_distance);
        }
    }

    /// Pans by a drag of `(dx, dy)` CSS pixels in a viewport `height` pixels tall.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let per_px = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height.max(1.0);
        self.target += (-self.right() * dx + self.up() * dy) * per_px;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    fn project(c: &OrbitCamera, p: Vector3<f32>) -> Vector3<f32> {
        let v = c.view_proj(1.5, 300.0) * Vector4::new(p.x, p.y, p.z, 1.0);
        Vector3::new(v.x / v.w, v.y / v.w, v.z / v.w)
    }

    #[test]
    fn the_target_is_at_the_centre_of_the_screen() {
        let c = OrbitCamera::new(Vector3::new(10.0, -5.0, -150.0), 600.0);
        let p = project(&c, c.target);
        assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5, "{p}");
        assert!(p.z > 0.0 && p.z < 1.0);
        // Something to the right of the target appears right of centre, above appears above.
        assert!(project(&c, c.target + c.right() * 10.0).x > 0.0);
        assert!(project(&c, c.target + c.up() * 10.0).y > 0.0);
    }

    #[test]
    fn no_singularity_looking_straight_down() {
        let mut c = OrbitCamera::new(Vector3::zeros(), 500.0);
        c.rotate(0.0, 1e6); // far past the pole: clamped, looking straight down
        assert_eq!(c.pitch, -std::f32::consts::FRAC_PI_2);
        let m = c.view_proj(1.0, 300.0);
        assert!(m.iter().all(|x| x.is_finite()));
        let (r, u, f) = (c.right(), c.up(), c.forward());
        assert!((r.norm() - 1.0).abs() < 1e-5 && (u.norm() - 1.0).abs() < 1e-5);
        assert!(r.dot(&f).abs() < 1e-5 && u.dot(&f).abs() < 1e-5 && r.dot(&u).abs() < 1e-5);
        let p = project(&c, Vector3::zeros());
        assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5);
    }

    #[test]
    fn framing_fills_the_view_with_every_point() {
        // A ring of towers 600 m across and a cabin 150 m below, as the fast-like preset.
        let mut pts: Vec<Vector3<f32>> = (0..6)
            .map(|k| {
                let a = (90.0 + 60.0 * k as f32).to_radians();
                Vector3::new(300.0 * a.cos(), 300.0 * a.sin(), -20.0)
            })
            .collect();
        pts.push(Vector3::new(0.0, 0.0, -160.0));
        for aspect in [0.6, 1.0, 1.6, 2.5] {
            let c = OrbitCamera::new(Vector3::new(50.0, 50.0, -300.0), 1000.0)
                .framed(&pts, aspect, 0.9);
            let ndc: Vec<[f32; 2]> = pts
                .iter()
                .map(|p| c.project(*p, aspect, 400.0).unwrap())
                .collect();
            let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for [x, y] in &ndc {
                (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
            }
            assert!(
                x0 >= -0.9001 && x1 <= 0.9001 && y0 >= -0.9001 && y1 <= 0.9001,
                "{aspect}: {ndc:?}"
            );
            // Filled in the tighter dimension, centred in both.
            assert!((x1 - x0).max(y1 - y0) > 1.79, "{aspect}: {ndc:?}");
            assert!(
                (x0 + x1).abs() < 2e-3 && (y0 + y1).abs() < 2e-3,
                "{aspect}: {ndc:?}"
            );
        }
    }

    #[test]
    fn zoom_and_pan() {
        let mut c = OrbitCamera::new(Vector3::zeros(), 100.0);
        c.zoom(0.5);
        assert_eq!(c.distance, 50.0);
        c.zoom(f32::NAN);
        assert_eq!(c.distance, 50.0);
        // Limits: never nearer than the near limit (inside the cabin), nor beyond the far one.
        let mut near = OrbitCamera::new(Vector3::zeros(), 100.0).with_limits(20.0, 5000.0);
        for _ in 0..40 {
            near.zoom(0.8);
        }
        assert_eq!(near.distance, 20.0);
        for _ in 0..80 {
            near.zoom(1.25);
        }
        assert_eq!(near.distance, 5000.0);
        assert_eq!(near.project(near.target, 1.5, 300.0), Some([0.0, 0.0]));
        assert_eq!(
            near.project(near.eye() - near.forward() * 10.0, 1.5, 300.0),
            None
        );
        let before = c.target;
        c.pan(100.0, 0.0, 800.0);
        assert!(
            (c.target - before).dot(&c.right()) < 0.0,
            "drag right moves the scene right"
        );
    }
}
