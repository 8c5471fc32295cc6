//! The winches' servos (physics.md, "Tracking control"): per winch a position loop around a
//! velocity loop — the velocity follows its command with a first-order lag of the loop's
//! bandwidth, within speed and acceleration limits — fed back from a quantised encoder. Every
//! default is an assumption (FAST's winch data are not published), named in
//! [`SERVO_ASSUMPTIONS`].

use crate::error::{FieldPath, Result, SolverError};

/// Internal step of the servo's integration, s (explicit; 1/80 of the default lag).
pub const SERVO_STEP_S: f64 = 1e-3;

/// The servo model's assumptions, for answers.
pub const SERVO_ASSUMPTIONS: [&str; 2] = [
    "each winch a position loop (gain ω_b/4, with the commanded speed fed forward) around a \
     velocity loop with a first-order lag of bandwidth f_b, clamped to the speed and \
     acceleration limits; the winch's length read by a quantised encoder",
    "assumed winch defaults (FAST's are not published): bandwidth 2 Hz, speed 0.5 m/s, \
     acceleration 0.5 m/s², encoder resolution 0.1 mm; the winch is stiff (the cable's \
     tension does not slow it)",
];

/// One winch's servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Bandwidth of the velocity loop, Hz.
    pub bandwidth_hz: f64,
    /// Speed limit, m/s.
    pub max_speed_m_s: f64,
    /// Acceleration limit, m/s².
    pub max_acceleration_m_s2: f64,
    /// Encoder resolution, m (0: exact).
    pub encoder_resolution_m: f64,
}

impl Default for Servo {
    fn default() -> Self {
        Servo {
            bandwidth_hz: 2.0,
            max_speed_m_s: 0.5,
            max_acceleration_m_s2: 0.5,
            encoder_resolution_m: 1e-4,
        }
    }
}

/// A winch's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WinchState {
    /// Commanded unstretched length the winch has reached (its drum), m.
    pub length_m: f64,
    /// Its speed, m/s.
    pub speed_m_s: f64,
    /// Its acceleration over the last internal step, m/s².
    pub acceleration_m_s2: f64,
}

/// What an interval of servo motion saw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServoStats {
    /// Largest |speed|, m/s.
    pub peak_speed_m_s: f64,
    /// Largest |acceleration|, m/s².
    pub peak_acceleration_m_s2: f64,
    /// Time at the speed limit, s.
    pub at_speed_limit_s: f64,
    /// Time at the acceleration limit, s.
    pub at_acceleration_limit_s: f64,
}

impl Servo {
    /// Checks every number (errors name the field under `at`).
    pub fn validate(&self, at: &FieldPath) -> Result<()> {
        let check = |name: &'static str, x: f64, lo: f64, hi: f64| {
            if x.is_finite() && x > lo && x <= hi {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    at.clone().key(name),
                    format!("must be > {lo} and at most {hi}, got {x}"),
                ))
            }
        };
        check("bandwidth_hz", self.bandwidth_hz, 0.0, 50.0)?;
        check("max_speed_m_s", self.max_speed_m_s, 0.0, 100.0)?;
        check(
            "max_acceleration_m_s2",
            self.max_acceleration_m_s2,
            0.0,
            1000.0,
        )?;
        let r = self.encoder_resolution_m;
        if !(r.is_finite() && (0.0..=0.1).contains(&r)) {
            return Err(SolverError::invalid(
                at.clone().key("encoder_resolution_m"),
                format!("must be from 0 to 0.1 m, got {r}"),
            ));
        }
        Ok(())
    }

    /// The position loop's gain, 1/s: a quarter of the velocity loop's bandwidth (critically
    /// damped with the lag).
    pub fn position_gain_per_s(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.bandwidth_hz / 4.0
    }

    /// The encoder's reading of `length_m`.
    pub fn encoder(&self, length_m: f64) -> f64 {
        let r = self.encoder_resolution_m;
        if r > 0.0 {
            (length_m / r).round() * r
        } else {
            length_m
        }
    }

    /// Moves `state` for `dt` after a command: the target `target_m` at the interval's start,
    /// moving at `feedforward_m_s` (also the speed fed forward), in internal steps of at most
    /// [`SERVO_STEP_S`], into `stats`.
    pub fn advance(
        &self,
        state: &mut WinchState,
        target_m: f64,
        feedforward_m_s: f64,
        dt: f64,
        stats: &mut ServoStats,
    ) {
        let n = (dt / SERVO_STEP_S).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        let kp = self.position_gain_per_s();
        let wb = 2.0 * std::f64::consts::PI * self.bandwidth_hz;
        let (vmax, amax) = (self.max_speed_m_s, self.max_acceleration_m_s2);
        for k in 0..n {
            let target = target_m + feedforward_m_s * (k as f64 * h);
            let cmd = feedforward_m_s + kp * (target - self.encoder(state.length_m));
            // At the speed limit: the loop asks for more than it may.
            let v_limited = cmd.abs() >= vmax;
            let mut a = wb * (cmd.clamp(-vmax, vmax) - state.speed_m_s);
            let a_limited = a.abs() >= amax;
            a = a.clamp(-amax, amax);
            let v = (state.speed_m_s + a * h).clamp(-vmax, vmax);
            state.length_m += 0.5 * (state.speed_m_s + v) * h;
            state.acceleration_m_s2 = (v - state.speed_m_s) / h;
            state.speed_m_s = v;
            stats.peak_speed_m_s = stats.peak_speed_m_s.max(v.abs());
            stats.peak_acceleration_m_s2 = stats
                .peak_acceleration_m_s2
                .max(state.acceleration_m_s2.abs());
            if v_limited {
                stats.at_speed_limit_s += h;
            }
            if a_limited {
                stats.at_acceleration_limit_s += h;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_followed_within_the_limits_and_settles() {
        let s = Servo::default();
        let mut st = WinchState {
            length_m: 300.0,
            ..Default::default()
        };
        let mut stats = ServoStats::default();
        // 2 m away: the speed limit (0.5 m/s) binds; ~4 s of travel plus the lag.
        s.advance(&mut st, 302.0, 0.0, 10.0, &mut stats);
        assert!(
            (st.length_m - 302.0).abs() <= s.encoder_resolution_m,
            "{st:?}"
        );
        assert!(stats.peak_speed_m_s <= s.max_speed_m_s + 1e-12);
        assert!(stats.peak_acceleration_m_s2 <= s.max_acceleration_m_s2 + 1e-9);
        assert!(stats.at_speed_limit_s > 1.0, "{stats:?}");
    }

    #[test]
    fn a_ramp_is_followed_with_the_feedforward_speed() {
        // 20 mm/s (a track's speed): with the speed fed forward the lag leaves no error but
        // the encoder's.
        let s = Servo::default();
        let mut st = WinchState {
            length_m: 300.0,
            speed_m_s: 0.02,
            ..Default::default()
        };
        let mut stats = ServoStats::default();
        for k in 0..100 {
            let t = k as f64 * 0.1;
            s.advance(&mut st, 300.0 + 0.02 * t, 0.02, 0.1, &mut stats);
        }
        assert!((st.length_m - 300.2).abs() < 2e-4, "{st:?}");
        assert_eq!(stats.at_speed_limit_s, 0.0);
    }
}
