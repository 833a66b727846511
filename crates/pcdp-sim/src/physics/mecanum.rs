//! Mecanum wheel kinematics (X configuration): four wheel speeds <-> the body twist.
//!
//! Wheels front-left, front-right, rear-left, rear-right; `lx`, `ly` half the wheelbase and half
//! the track; `r` the wheel radius. With `k = lx + ly`:
//!
//! ```text
//! w_fl = (vx - vy - k wz) / r     vx = r/4 ( w_fl + w_fr + w_rl + w_rr)
//! w_fr = (vx + vy + k wz) / r     vy = r/4 (-w_fl + w_fr + w_rl - w_rr)
//! w_rl = (vx + vy - k wz) / r     wz = r/(4k) (-w_fl + w_fr - w_rl + w_rr)
//! w_rr = (vx - vy + k wz) / r
//! ```

use nalgebra::{Matrix3x4, Matrix4x3, Vector3, Vector4};

/// A body twist: `[vx, vy]` in m/s (body frame) and `wz` in rad/s.
pub type Twist = Vector3<f64>;
/// Wheel speeds `[fl, fr, rl, rr]` in rad/s.
pub type WheelSpeeds = Vector4<f64>;

/// A mecanum base: geometry and wheel limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mecanum {
    /// Wheel radius (m).
    pub wheel_radius_m: f64,
    /// Half the distance between front and rear axles (m).
    pub half_wheelbase_m: f64,
    /// Half the distance between left and right wheels (m).
    pub half_track_m: f64,
    /// Largest wheel speed (rad/s).
    pub max_wheel_speed: f64,
    /// Largest change of a wheel speed per second (rad/s²).
    pub max_wheel_accel: f64,
}

impl Default for Mecanum {
    /// A 0.5 m x 0.4 m base with 5 cm wheels: 1.5 m/s straight, 2 m/s² per wheel.
    fn default() -> Self {
        Self {
            wheel_radius_m: 0.05,
            half_wheelbase_m: 0.2,
            half_track_m: 0.15,
            max_wheel_speed: 30.0,
            max_wheel_accel: 40.0,
        }
    }
}

impl Mecanum {
    fn k(&self) -> f64 {
        self.half_wheelbase_m + self.half_track_m
    }

    /// The inverse kinematics matrix (twist -> wheel speeds).
    pub fn inverse(&self) -> Matrix4x3<f64> {
        let (k, r) = (self.k(), self.wheel_radius_m);
        Matrix4x3::new(
            1.0, -1.0, -k, //
            1.0, 1.0, k, //
            1.0, 1.0, -k, //
            1.0, -1.0, k,
        ) / r
    }

    /// The forward kinematics matrix (wheel speeds -> twist).
    pub fn forward(&self) -> Matrix3x4<f64> {
        let (k, r) = (self.k(), self.wheel_radius_m);
        Matrix3x4::new(
            1.0,
            1.0,
            1.0,
            1.0,
            -1.0,
            1.0,
            1.0,
            -1.0,
            -1.0 / k,
            1.0 / k,
            -1.0 / k,
            1.0 / k,
        ) * (r / 4.0)
    }

    /// Wheel speeds that realise `twist`.
    pub fn wheel_speeds(&self, twist: &Twist) -> WheelSpeeds {
        self.inverse() * twist
    }

    /// The twist the wheels `speeds` produce.
    pub fn twist(&self, speeds: &WheelSpeeds) -> Twist {
        self.forward() * speeds
    }

    /// `wanted` wheel speeds within the limits, starting from `current` over `dt` seconds: the
    /// change is scaled down (all wheels alike, so the direction of motion is kept) to at most
    /// `max_wheel_accel * dt` per wheel, then the speeds to at most `max_wheel_speed`.
    pub fn limit(&self, wanted: &WheelSpeeds, current: &WheelSpeeds, dt: f64) -> WheelSpeeds {
        let delta = wanted - current;
        let step = self.max_wheel_accel * dt;
        let worst = delta.amax();
        let mut out = if worst > step {
            current + delta * (step / worst)
        } else {
            *wanted
        };
        let fastest = out.amax();
        if fastest > self.max_wheel_speed {
            out *= self.max_wheel_speed / fastest;
        }
        out
    }

    /// The fastest straight-line speed (m/s).
    pub fn max_speed_m_s(&self) -> f64 {
        self.max_wheel_speed * self.wheel_radius_m
    }

    /// The largest straight-line acceleration (m/s²).
    pub fn max_accel_m_s2(&self) -> f64 {
        self.max_wheel_accel * self.wheel_radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_inverts_inverse() {
        let m = Mecanum::default();
        for t in [
            Twist::new(1.0, 0.0, 0.0),
            Twist::new(0.3, -0.7, 0.4),
            Twist::new(0.0, 0.0, -1.2),
        ] {
            let back = m.twist(&m.wheel_speeds(&t));
            assert!((back - t).amax() < 1e-12, "{t:?} -> {back:?}");
        }
    }

    #[test]
    fn sideways_motion_spins_the_diagonals_against_each_other() {
        let m = Mecanum::default();
        let w = m.wheel_speeds(&Twist::new(0.0, 1.0, 0.0));
        assert!(w[0] < 0.0 && w[3] < 0.0 && w[1] > 0.0 && w[2] > 0.0);
        assert!((w[0] + w[1]).abs() < 1e-12);
    }

    #[test]
    fn limits_bound_speed_and_acceleration_and_keep_direction() {
        let m = Mecanum::default();
        let wanted = m.wheel_speeds(&Twist::new(10.0, 5.0, 0.0));
        let mut w = WheelSpeeds::zeros();
        for _ in 0..500 {
            let next = m.limit(&wanted, &w, 0.02);
            assert!((next - w).amax() <= m.max_wheel_accel * 0.02 + 1e-9);
            assert!(next.amax() <= m.max_wheel_speed + 1e-9);
            w = next;
        }
        let t = m.twist(&w);
        assert!((t[1] / t[0] - 0.5).abs() < 1e-9, "direction kept: {t:?}");
        assert!((w.amax() - m.max_wheel_speed).abs() < 1e-9);
    }
}
