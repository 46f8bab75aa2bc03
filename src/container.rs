//! The container: a flat bottom and two side walls at x = 0 and x = width, open at
//! the top, vibrating together as y_b(t) = A sin(2 pi t) (one cycle = one time unit).
//!
//! The simulation can integrate in either frame:
//! - `Lab`: the paper's setting. The walls move; gravity is -g_s.
//! - `Container`: the walls stand still at y = 0; every particle feels gravity
//!   plus the pseudo-force -m y_b''(t). This is how LIGGGHTS is driven, since its
//!   moving walls do not run in 2D.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Angular frequency of the drive: one vibration cycle per time unit.
pub const OMEGA: f64 = TAU;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    #[default]
    Lab,
    Container,
}

/// Geometry and drive of the container.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Container {
    pub width: f64,
    /// A, in d.
    pub amplitude: f64,
    /// g_s, in d per cycle^2.
    pub g_s: f64,
}

/// Where the walls are and how fast they move at one instant, in the frame of
/// integration, with the uniform body acceleration that frame adds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallsAt {
    /// Height of the bottom.
    pub bottom: f64,
    /// Vertical velocity shared by all three walls.
    pub velocity: f64,
    /// Body acceleration on every particle (y component; gravity plus pseudo-force).
    pub body_accel: f64,
}

impl Container {
    /// y_b(t) = A sin(2 pi t), the lab-frame bottom height.
    pub fn y_b(&self, t: f64) -> f64 {
        self.amplitude * (OMEGA * t).sin()
    }
    /// v_b(t) = 2 pi A cos(2 pi t).
    pub fn v_b(&self, t: f64) -> f64 {
        OMEGA * self.amplitude * (OMEGA * t).cos()
    }
    /// a_b(t) = -(2 pi)^2 A sin(2 pi t).
    pub fn a_b(&self, t: f64) -> f64 {
        -OMEGA * OMEGA * self.amplitude * (OMEGA * t).sin()
    }
    /// Dimensionless peak acceleration Gamma = A (2 pi)^2 / g_s.
    pub fn accel(&self) -> f64 {
        self.amplitude * OMEGA * OMEGA / self.g_s
    }

    pub fn walls_at(&self, frame: Frame, t: f64) -> WallsAt {
        match frame {
            Frame::Lab => WallsAt { bottom: self.y_b(t), velocity: self.v_b(t), body_accel: -self.g_s },
            Frame::Container => WallsAt { bottom: 0.0, velocity: 0.0, body_accel: -self.g_s - self.a_b(t) },
        }
    }

    /// Shift (dy, dvy) that takes a state in `frame` at time t to the lab frame.
    pub fn to_lab(&self, frame: Frame, t: f64) -> (f64, f64) {
        match frame {
            Frame::Lab => (0.0, 0.0),
            Frame::Container => (self.y_b(t), self.v_b(t)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn drive_is_consistent() {
        let c = Container { width: 10.0, amplitude: 1.2, g_s: OMEGA * OMEGA };
        assert_relative_eq!(c.accel(), 1.2, max_relative = 1e-15);
        for i in 0..20 {
            let t = 0.137 * i as f64;
            let h = 1e-6;
            assert_relative_eq!(c.v_b(t), (c.y_b(t + h) - c.y_b(t - h)) / (2.0 * h), epsilon = 1e-6);
            assert_relative_eq!(c.a_b(t), (c.v_b(t + h) - c.v_b(t - h)) / (2.0 * h), epsilon = 1e-5);
            // Both frames agree on the relative quantities: the acceleration relative to
            // the bottom is the same.
            let lab = c.walls_at(Frame::Lab, t);
            let cf = c.walls_at(Frame::Container, t);
            assert_relative_eq!(lab.body_accel - c.a_b(t), cf.body_accel, epsilon = 1e-12);
        }
    }
}
