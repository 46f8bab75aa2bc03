//! How far apart two snapshots of the same particles are.

use crate::Vec2;
use crate::physics::state::Snapshot;

/// Largest distance between the same atom's positions in two snapshots; NaN
/// when any position is not a finite number, so that no bound passes it
/// (`f64::max` would drop a NaN, and a frame of NaN would be distance 0).
pub fn max_distance(a: &Snapshot, b: &Snapshot) -> anyhow::Result<f64> {
    largest_difference(a, b, |s| &s.x)
}

/// The same for the atoms' velocities.
pub fn max_velocity_difference(a: &Snapshot, b: &Snapshot) -> anyhow::Result<f64> {
    largest_difference(a, b, |s| &s.v)
}

fn largest_difference(a: &Snapshot, b: &Snapshot, of: impl Fn(&Snapshot) -> &[Vec2]) -> anyhow::Result<f64> {
    if a.id != b.id {
        anyhow::bail!("frames at steps {} and {} hold different atoms", a.step, b.step);
    }
    let finite = |s: &Snapshot| of(s).iter().all(|p| p.x.is_finite() && p.y.is_finite());
    if !finite(a) || !finite(b) {
        return Ok(f64::NAN);
    }
    Ok(of(a).iter().zip(of(b)).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(x: Vec<Vec2>) -> Snapshot {
        let n = x.len();
        Snapshot { step: 0, time: None, id: (1..=n as u64).collect(), x, v: vec![Vec2::zeros(); n] }
    }

    /// A NaN or an infinity anywhere, or a whole frame of NaN, is a NaN distance,
    /// never a small one; finite frames give their largest distance.
    #[test]
    fn a_position_that_is_not_a_number_is_a_nan_distance() {
        let good = frame(vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)]);
        let near = frame(vec![Vec2::new(1.0, 2.5), Vec2::new(3.0, 4.0)]);
        assert_eq!(max_distance(&good, &near).unwrap(), 0.5);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let doctored = frame(vec![Vec2::new(1.0, 2.0), Vec2::new(bad, 4.0)]);
            assert!(max_distance(&good, &doctored).unwrap().is_nan(), "{bad}");
            assert!(max_distance(&doctored, &good).unwrap().is_nan(), "{bad}");
        }
        let all_nan = frame(vec![Vec2::new(f64::NAN, f64::NAN); 2]);
        assert!(max_distance(&all_nan, &all_nan).unwrap().is_nan());
        // Velocities alike, apart from the positions.
        let mut fast = good.clone();
        fast.v[1] = Vec2::new(0.0, -0.25);
        assert_eq!(
            (max_distance(&good, &fast).unwrap(), max_velocity_difference(&good, &fast).unwrap()),
            (0.0, 0.25)
        );
        fast.v[0].x = f64::NAN;
        assert!(max_velocity_difference(&good, &fast).unwrap().is_nan());
    }
}
