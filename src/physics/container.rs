//! The container: a flat bottom and two side walls at x = 0 and x = width, open at
//! the top, vibrating together as y_b(t) = A sin(2 pi t) (one cycle = one time unit).
//!
//! The simulation can integrate in either frame:
//! - `Lab`: the paper's setting. The walls move; gravity is -g_s.
//! - `Container`: the walls stand still at y = 0; every particle feels gravity
//!   plus the pseudo-force -m y_b''(t). This is how LIGGGHTS is driven, since its
//!   moving walls do not run in 2D.

use super::real::{Real, V2};
use super::state::State;
use crate::Vec2;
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

/// One of the container's three walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wall {
    Bottom,
    Left,
    Right,
}

impl Wall {
    pub fn name(self) -> &'static str {
        match self {
            Wall::Bottom => "bottom",
            Wall::Left => "left wall",
            Wall::Right => "right wall",
        }
    }
}

/// Where the walls are and how fast they move at one instant, in the frame of
/// integration, with the uniform body acceleration that frame adds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallsAt {
    /// Height of the bottom.
    pub bottom: f64,
    /// The side walls stand at x = 0 and x = width.
    pub width: f64,
    /// Vertical velocity shared by all three walls.
    pub velocity: f64,
    /// Body acceleration on every particle (y component; gravity plus pseudo-force).
    pub body_accel: f64,
}

impl WallsAt {
    /// Each wall with the centre-to-wall distance of a particle at `x` (the r of
    /// the paper's wall law; <= 0 once the centre is on or past the wall) and the
    /// wall's inward normal.
    #[inline(always)]
    pub fn distances(&self, x: Vec2) -> [(Wall, f64, Vec2); 3] {
        let d = self.distances_of(V2::from(x));
        std::array::from_fn(|w| (WALLS[w].0, d[w], WALLS[w].1))
    }

    /// The centre-to-wall distances of [`WallsAt::distances`], for one particle
    /// or several in vector lanes, in the order of [`WALLS`].
    #[inline(always)]
    pub fn distances_of<T: Real>(&self, x: V2<T>) -> [T; 3] {
        [x.y - T::splat(self.bottom), x.x, T::splat(self.width) - x.x]
    }

    /// The closest wall to a particle at `x`, and its distance.
    pub fn closest(&self, x: Vec2) -> (Wall, f64) {
        let [a, b, c] = self.distances(x);
        [b, c].into_iter().fold((a.0, a.1), |best, w| if w.1 < best.1 { (w.0, w.1) } else { best })
    }
}

/// The walls in the order of [`WallsAt::distances`], with their inward normals.
pub const WALLS: [(Wall, Vec2); 3] = [
    (Wall::Bottom, Vec2::new(0.0, 1.0)),
    (Wall::Left, Vec2::new(1.0, 0.0)),
    (Wall::Right, Vec2::new(-1.0, 0.0)),
];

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
            Frame::Lab => WallsAt {
                bottom: self.y_b(t),
                width: self.width,
                velocity: self.v_b(t),
                body_accel: -self.g_s,
            },
            Frame::Container => {
                WallsAt { bottom: 0.0, width: self.width, velocity: 0.0, body_accel: -self.g_s - self.a_b(t) }
            }
        }
    }

    /// The offset (dy, dvy) that takes heights and vertical velocities seen from
    /// `from` at time t to those seen from `to`: y_to = y_from + dy.
    pub fn offset(&self, from: Frame, to: Frame, t: f64) -> (f64, f64) {
        match (from, to) {
            (Frame::Container, Frame::Lab) => (self.y_b(t), self.v_b(t)),
            (Frame::Lab, Frame::Container) => (-self.y_b(t), -self.v_b(t)),
            _ => (0.0, 0.0),
        }
    }

    /// A state seen from `from` at time t, seen from `to`: the one frame shift
    /// of the crate (simulation, runs, engine decks and the cross-check use it).
    pub fn shift(&self, state: &State, from: Frame, to: Frame, t: f64) -> State {
        if from == to {
            return state.clone();
        }
        let (dy, dvy) = self.offset(from, to, t);
        State {
            id: state.id.clone(),
            x: state.x.iter().map(|p| Vec2::new(p.x, p.y + dy)).collect(),
            v: state.v.iter().map(|v| Vec2::new(v.x, v.y + dvy)).collect(),
        }
    }
}

impl Frame {
    pub fn name(self) -> &'static str {
        match self {
            Frame::Lab => "lab",
            Frame::Container => "container",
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

    #[test]
    fn a_shift_there_and_back_is_the_identity_up_to_roundoff() {
        let c = Container { width: 10.0, amplitude: 1.2, g_s: OMEGA * OMEGA };
        let s = State {
            id: vec![1, 2],
            x: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.5)],
            v: vec![Vec2::new(0.5, -1.0); 2],
        };
        let t = 0.3;
        let there = c.shift(&s, Frame::Lab, Frame::Container, t);
        // Seen from the container, the bottom is at 0: heights drop by y_b(t).
        assert_relative_eq!(there.x[0].y, 2.0 - c.y_b(t), max_relative = 1e-15);
        assert_relative_eq!(there.v[1].y, -1.0 - c.v_b(t), max_relative = 1e-15);
        assert_eq!(there.x[0].x, 1.0);
        let back = c.shift(&there, Frame::Container, Frame::Lab, t);
        for (a, b) in back.x.iter().zip(&s.x) {
            assert_relative_eq!(a, b, max_relative = 1e-15);
        }
        assert_eq!(c.shift(&s, Frame::Lab, Frame::Lab, t), s);
        let walls = c.walls_at(Frame::Lab, t);
        let [bottom, left, right] = walls.distances(Vec2::new(9.5, walls.bottom + 0.7));
        assert_eq!((bottom.0, left.0, right.0), (Wall::Bottom, Wall::Left, Wall::Right));
        assert_relative_eq!(bottom.1, 0.7, max_relative = 1e-12);
        assert_eq!((left.1, right.1), (9.5, 0.5));
        assert_eq!(walls.closest(Vec2::new(9.5, walls.bottom + 0.7)), (Wall::Right, 0.5));
    }
}
