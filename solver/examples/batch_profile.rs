//! Where a batch inverse's time goes, at the Python bench's 100 000 poses (the focal cap to
//! 30°, 250 zenith rows of 400 azimuths), on one thread, in CPU time (the machine may be shared):
//! the warm solve alone, with its cables (`solve_unjudged`), and with the verdicts' kinds
//! (`verdict::Judge::kinds`), each three times in turn; `exact` adds the exact judge.
//! `cargo run --release -p feedtrack-solver --example batch_profile [exact]`
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::body::AtPose;
use feedtrack_solver::mechanics::verdict::{Judge, judge};
use feedtrack_solver::{InverseSolver, Motion, Pose};
use nalgebra::Vector3;

/// This thread's CPU seconds (user + system, from /proc, in 10 ms ticks; 0 where there is none).
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // Fields 14 and 15 of stat(5); `after` starts at field 3 (a letter, skipped).
    f.get(10)
        .zip(f.get(11))
        .map_or(0.0, |(u, s)| (u + s) / 100.0)
}

fn main() -> Result<(), feedtrack_solver::SolverError> {
    let exact = std::env::args().nth(1).as_deref() == Some("exact");
    let sys = fast_like().system;
    let r = 161.67;
    let (nz, na) = (250, 400);
    let mut poses = Vec::new();
    for i in 0..nz {
        let zen = (0.5 + (30.0 - 0.5) * i as f64 / (nz - 1) as f64).to_radians();
        for j in 0..na {
            let az = (360.0 * j as f64 / na as f64).to_radians();
            poses.push(Pose::at(Vector3::new(
                r * zen.sin() * az.sin(),
                r * zen.sin() * az.cos(),
                -r * zen.cos(),
            )));
        }
    }
    let n = poses.len() as f64;
    // The batch's two pieces each start cold (the whole search).
    for start in [0, poses.len() / 2] {
        let mut solver = InverseSolver::new(sys.clone())?;
        let c = std::time::Instant::now();
        solver.solve_state(&poses[start], &Motion::default())?;
        println!(
            "cold solve at pose {start}: {:.1} ms wall",
            c.elapsed().as_secs_f64() * 1e3
        );
    }
    let m = Motion::default();
    let kinds = Judge::new(&sys);
    let ways = if exact { 4 } else { 3 };
    let (mut broken, mut violations, mut iterations) = (0, 0, 0);
    let mut cpu = [0.0; 4];
    for _ in 0..3 {
        for (way, cpu) in cpu.iter_mut().enumerate().take(ways) {
            let mut solver = InverseSolver::new(sys.clone())?;
            let c = cpu_s();
            for p in &poses {
                if way == 0 {
                    iterations += solver.solve_state(p, &m)?;
                    continue;
                }
                let u = solver.solve_unjudged(p, &m)?;
                let at = AtPose {
                    pose: p,
                    cables: &u.cables,
                };
                if way == 2 {
                    broken += kinds.kinds(&at).iter().filter(|x| **x).count();
                } else if way == 3 {
                    violations += judge(&sys, &at).violations.len();
                }
            }
            *cpu += (cpu_s() - c) / (3.0 * n) * 1e6;
        }
    }
    println!(
        "{:.2} Newton iterations a pose; CPU µs a pose: solve_state {:.2}, solve_unjudged {:.2}, + Judge::kinds {:.2} ({broken} \
         kinds broken), + judge {:.2} ({violations} violations; `exact` to run it)",
        iterations as f64 / (3.0 * n),
        cpu[0],
        cpu[1],
        cpu[2],
        cpu[3]
    );
    Ok(())
}
