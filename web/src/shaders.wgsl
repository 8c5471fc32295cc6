// feedtrack viewer shaders: screen-space ribbons for lines (cables, towers, grid, trail) and
// simply lit meshes (anchors, cabin, reflector bowl). Colours arrive in sRGB; when the target
// format is an sRGB one they are linearised so both backends show the same colours.

struct Globals {
    view_proj: mat4x4<f32>,
    // viewport size in device pixels, device pixels per CSS pixel, 1 if the target is sRGB
    viewport: vec2<f32>,
    pixel_ratio: f32,
    srgb_target: f32,
    light_dir: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
};

fn to_target(c: vec3<f32>) -> vec3<f32> {
    if (g.srgb_target > 0.5) {
        let lo = c / 12.92;
        let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
        return select(hi, lo, c <= vec3<f32>(0.04045));
    }
    return c;
}

struct SegIn {
    @location(0) p0_width: vec4<f32>,
    @location(1) p1_pad: vec4<f32>,
    @location(2) c0: vec4<f32>,
    @location(3) c1: vec4<f32>,
};

@vertex
fn vs_seg(@builtin(vertex_index) vi: u32, s: SegIn) -> VOut {
    var ends = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var sides = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    let e = ends[vi];
    let side = sides[vi];
    var out: VOut;
    var a = g.view_proj * vec4<f32>(s.p0_width.xyz, 1.0);
    var b = g.view_proj * vec4<f32>(s.p1_pad.xyz, 1.0);
    let eps = 1e-4;
    if (a.w < eps && b.w < eps) {
        out.pos = vec4<f32>(0.0, 0.0, 2.0, 1.0); // behind the camera: outside the clip volume
        out.color = vec4<f32>(0.0);
        return out;
    }
    // Clip the segment to the near side of the eye.
    if (a.w < eps) {
        a = mix(a, b, (eps - a.w) / (b.w - a.w));
    }
    if (b.w < eps) {
        b = mix(b, a, (eps - b.w) / (a.w - b.w));
    }
    let half_vp = 0.5 * g.viewport;
    let sa = a.xy / a.w * half_vp;
    let sb = b.xy / b.w * half_vp;
    var dir = sb - sa;
    let len = length(dir);
    if (len < 1e-6) {
        dir = vec2<f32>(1.0, 0.0);
    } else {
        dir = dir / len;
    }
    let n = vec2<f32>(-dir.y, dir.x);
    let w = 0.5 * s.p0_width.w * g.pixel_ratio;
    var p = a;
    if (e > 0.5) {
        p = b;
    }
    // Half-width caps so that consecutive segments join without gaps.
    let off_px = n * side * w + dir * w * (2.0 * e - 1.0);
    out.pos = vec4<f32>(p.xy + off_px / half_vp * p.w, p.z, p.w);
    if (e > 0.5) {
        out.color = s.c1;
    } else {
        out.color = s.c0;
    }
    return out;
}

@fragment
fn fs_color(v: VOut) -> @location(0) vec4<f32> {
    return vec4<f32>(to_target(v.color.rgb), v.color.a);
}

struct MeshIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_mesh(m: MeshIn) -> VOut {
    var out: VOut;
    out.pos = g.view_proj * vec4<f32>(m.pos, 1.0);
    let l = abs(dot(normalize(m.normal), g.light_dir.xyz));
    out.color = vec4<f32>(m.color.rgb * (0.45 + 0.55 * l), m.color.a);
    return out;
}
