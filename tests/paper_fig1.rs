//! The paper's Fig. 1 bed (the embedded default scene, 50 cycles) forms f/2
//! surface waves: 5.5 heaps in W = 150 in the paper, period two cycles.

use vibrobed::observe::statistics::{estimate, student_t_quantile};
use vibrobed::run::{RunOptions, run};
use vibrobed::scene::Scene;

/// The heap count of one seed is a random number, and the paper's 5.5 is one
/// realisation. So every seed must show the waves, and 5.5 must lie in the 99 %
/// prediction interval of one more seed, from the spread of these eight:
/// mean ± t(0.995, 7) s sqrt(1 + 1/8).
#[test]
fn default_scene_forms_f2_heaps_like_fig1() {
    let dir = tempfile::tempdir().unwrap();
    let mut heaps = Vec::new();
    let seeds = 8;
    for seed in 1..=seeds {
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
    let e = estimate(&heaps);
    let sd = e.se * (seeds as f64).sqrt();
    let half = student_t_quantile(0.995, (seeds - 1) as f64) * sd * (1.0 + 1.0 / seeds as f64).sqrt();
    println!("heaps over {seeds} seeds: {:.2} (SD {sd:.2}); 99 % prediction interval ± {half:.2}", e.mean);
    assert!(half.is_finite() && half > 0.0, "{heaps:?}");
    assert!(
        (e.mean - 5.5).abs() <= half,
        "the paper's 5.5 heaps is outside {:.2} ± {half:.2}: {heaps:?}",
        e.mean
    );
}
