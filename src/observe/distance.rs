//! How far apart two snapshots of the same particles are.

use crate::physics::state::Snapshot;

/// Largest distance between the same atom's positions in two snapshots.
pub fn max_distance(a: &Snapshot, b: &Snapshot) -> anyhow::Result<f64> {
    if a.id != b.id {
        anyhow::bail!("frames at steps {} and {} hold different atoms", a.step, b.step);
    }
    Ok(a.x.iter().zip(&b.x).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max))
}
