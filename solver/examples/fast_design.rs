//! Design study for the fast-like preset: min/max tension over the working grid.
use feedtrack_solver::presets::{FastLikeGeometry, fast_like_with};
use feedtrack_solver::{InverseSolver, Motion};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let geo = FastLikeGeometry {
        anchor_height_m: args[0],
        attachment_radius_m: 6.5,
        attachment_height_m: args[1],
        attachment_offset_deg: args[2],
    };
    let pre = fast_like_with(geo);
    let refl = pre.system.reflector.clone().unwrap();
    let mut s = InverseSolver::new(pre.system.clone()).unwrap();
    for tiltmode in 0..2 {
        let (mut tmin, mut tmax) = (f64::INFINITY, 0.0f64);
        let mut fails = 0;
        let mut worst = String::new();
        for az in (0..360).step_by(10) {
            for zen in (0..=40).step_by(5) {
                let mut r = refl.clone();
                if tiltmode == 0 {
                    r.max_tilt_deg = 0.0;
                }
                let pose = r.focal_pose((az as f64).to_radians(), (zen as f64).to_radians());
                s.reset();
                match s.solve(&pose, &Motion::default()) {
                    Ok(sol) => {
                        for c in &sol.cables {
                            let lo = c.cable.tension_body_n().min(c.cable.tension_anchor_n());
                            if lo < tmin {
                                tmin = lo;
                                worst = format!(
                                    "az {az} zen {zen} tilt {tiltmode} cable {}",
                                    c.index + 1
                                );
                            }
                            tmax = tmax.max(c.cable.tension_max_n());
                        }
                    }
                    Err(e) => {
                        fails += 1;
                        if fails < 2 {
                            println!("az {az} zen {zen} tilt{tiltmode}: {e}");
                        }
                    }
                }
            }
        }
        println!("tilt mode {tiltmode} ");
        println!(
            "{geo:?}: fails {fails}, tmin {:.0} N ({worst}), tmax {:.0} N",
            tmin, tmax
        );
    }
}
