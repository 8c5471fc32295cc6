//! Drawing primitives: the ribbon segment and mesh vertex the renderer uploads, and the
//! shapes built from them (cube, cylinder), shared by the scene and the playback.

use nalgebra::{UnitQuaternion, Vector3};

/// A line segment drawn as a screen-space ribbon (an instance of the ribbon pipeline).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Segment {
    /// Start, world m.
    pub p0: [f32; 3],
    /// Width in CSS pixels.
    pub width: f32,
    /// End, world m.
    pub p1: [f32; 3],
    /// Unused (alignment).
    pub pad: f32,
    /// Colour at the start (sRGB, alpha).
    pub c0: [f32; 4],
    /// Colour at the end.
    pub c1: [f32; 4],
}

/// A vertex of the lit-mesh pipeline.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MeshVertex {
    /// Position, world m.
    pub pos: [f32; 3],
    /// Normal.
    pub normal: [f32; 3],
    /// Colour (sRGB, alpha).
    pub color: [f32; 4],
}

pub(crate) fn f3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

pub(crate) fn seg(p0: [f32; 3], p1: [f32; 3], c0: [f32; 4], c1: [f32; 4], width: f32) -> Segment {
    Segment {
        p0,
        width,
        p1,
        pad: 0.0,
        c0,
        c1,
    }
}

pub(crate) fn rgba(c: [f32; 3], a: f32) -> [f32; 4] {
    [c[0], c[1], c[2], a]
}

/// An axis-aligned cube of half-size `h` at `c`.
pub fn cube(out: &mut Vec<MeshVertex>, c: [f32; 3], h: f32, color: [f32; 4]) {
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, a, b) in faces {
        let corner = |sa: f32, sb: f32| {
            [
                c[0] + h * (n[0] + sa * a[0] + sb * b[0]),
                c[1] + h * (n[1] + sa * a[1] + sb * b[1]),
                c[2] + h * (n[2] + sa * a[2] + sb * b[2]),
            ]
        };
        let q = [
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ];
        for k in [0, 1, 2, 0, 2, 3] {
            out.push(MeshVertex {
                pos: q[k],
                normal: n,
                color,
            });
        }
    }
}

pub(crate) fn cylinder(
    out: &mut Vec<MeshVertex>,
    pos: &Vector3<f64>,
    rot: &UnitQuaternion<f64>,
    radius: f64,
    height: f64,
    color: [f32; 4],
) {
    let n = 32;
    let at = |j: usize, z: f64| {
        let a = std::f64::consts::TAU * j as f64 / n as f64;
        let local = Vector3::new(radius * a.cos(), radius * a.sin(), z);
        (pos + rot * local, rot * Vector3::new(a.cos(), a.sin(), 0.0))
    };
    let (zb, zt) = (-0.5 * height, 0.5 * height);
    let top_n = f3(&(rot * Vector3::z()));
    let bot_n = f3(&(rot * -Vector3::z()));
    let top_c = f3(&(pos + rot * Vector3::new(0.0, 0.0, zt)));
    let bot_c = f3(&(pos + rot * Vector3::new(0.0, 0.0, zb)));
    for j in 0..n {
        let (a0, n0) = at(j, zb);
        let (a1, n1) = at(j + 1, zb);
        let (b0, _) = at(j, zt);
        let (b1, _) = at(j + 1, zt);
        let v = |p: Vector3<f64>, nn: Vector3<f64>| MeshVertex {
            pos: f3(&p),
            normal: f3(&nn),
            color,
        };
        out.extend([
            v(a0, n0),
            v(a1, n1),
            v(b1, n1),
            v(a0, n0),
            v(b1, n1),
            v(b0, n0),
        ]);
        out.extend([
            MeshVertex {
                pos: top_c,
                normal: top_n,
                color,
            },
            MeshVertex {
                pos: f3(&b0),
                normal: top_n,
                color,
            },
            MeshVertex {
                pos: f3(&b1),
                normal: top_n,
                color,
            },
            MeshVertex {
                pos: bot_c,
                normal: bot_n,
                color,
            },
            MeshVertex {
                pos: f3(&a1),
                normal: bot_n,
                color,
            },
            MeshVertex {
                pos: f3(&a0),
                normal: bot_n,
                color,
            },
        ]);
    }
}
