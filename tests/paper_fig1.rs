//! The paper's Fig. 1 bed (the embedded default scene, 50 cycles) forms f/2
//! surface waves: 5.5 heaps in W = 150 in the paper, period two cycles.

use vibrobed::run::{RunOptions, run};
use vibrobed::scene::Scene;

/// The heap count of one seed is a random number: over the eight seeds of
/// `reference/paper/fig1-native` it is 5.63 with a spread (SD) of 0.4, and one
/// seed in eight falls below 5. So every seed must show the waves, and the mean
/// of three seeds (SD ~0.23) must lie between 5 and 7.
#[test]
fn default_scene_forms_f2_heaps_like_fig1() {
    let dir = tempfile::tempdir().unwrap();
    let mut heaps = Vec::new();
    for seed in 1..=3 {
        let mut scene = Scene::default_scene();
        scene.seed = seed;
        let s = run(&scene, &RunOptions::new(dir.path().join(format!("fig1-{seed}")))).unwrap();
        let wave = s.waves.wave.expect("profiles were sampled");
        println!(
            "Fig. 1 bed, seed {seed}: {:.2} heaps, lambda {:.2}, contrast {:.2}, correlations {:?} {:?}",
            wave.heaps, wave.wavelength, wave.contrast, s.waves.corr_lag1, s.waves.corr_lag2
        );
        assert!(wave.contrast > 0.3, "seed {seed}: the heaps must stand out of the noise: {wave:?}");
        // Period two cycles: the surface is anti-correlated with itself one cycle on,
        // correlated two cycles on.
        assert!(s.waves.period_doubled, "seed {seed}");
        assert!(s.waves.corr_lag1.unwrap() < -0.3 && s.waves.corr_lag2.unwrap() > 0.3, "seed {seed}: {s:?}");
        assert!(s.budget_error_rel.is_some_and(|b| b < 1e-3), "seed {seed}: {s:?}");
        heaps.push(wave.heaps);
    }
    let mean = heaps.iter().sum::<f64>() / heaps.len() as f64;
    assert!((5.0..=7.0).contains(&mean), "mean heap count {mean:.2} over seeds 1-3: {heaps:?}");
}
