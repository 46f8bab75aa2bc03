//! The paper's Fig. 1 bed (the embedded default scene, 50 cycles) forms f/2
//! surface waves: 5.5 heaps in W = 150 in the paper, period two cycles.

use vibrobed::observe::statistics::{estimate, student_t_quantile};
use vibrobed::run::{RunOptions, run};
use vibrobed::scene::Scene;

/// The heap count of one seed is a random number, and the paper's 5.5 is one
/// realisation. So every seed must show the waves, and the mean over the seeds
/// must not be told from 5.5 by a test that could tell it from a count one heap
/// off. (A 99 % prediction interval of one more seed, the check before, passed
/// any mean from about 3.5 to 7.5.)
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
    // The paper's 5.5 against the mean over seeds: a two-sided t-test at 1 %
    // (Student's t, seeds - 1 degrees of freedom), which must also have had
    // 80 % power against a count one heap off, the smallest change in whole
    // heaps (normal approximation), or its "agrees" would say nothing.
    let e = estimate(&heaps);
    let crit = student_t_quantile(0.995, (seeds - 1) as f64);
    let t = (e.mean - 5.5) / e.se;
    let normal = statrs::distribution::Normal::new(0.0, 1.0).unwrap();
    use statrs::distribution::ContinuousCDF;
    let power = normal.cdf(1.0 / e.se - crit) + normal.cdf(-1.0 / e.se - crit);
    println!(
        "heaps over {seeds} seeds: {:.2} ± {:.2}; t = {t:.2} (bound {crit:.2}), power {power:.3}",
        e.mean, e.se
    );
    assert!(
        t.abs() <= crit,
        "the paper's 5.5 heaps is rejected: {:.2} ± {:.2}, t = {t:.2}: {heaps:?}",
        e.mean,
        e.se
    );
    assert!(power >= 0.8, "too few seeds to tell 5.5 from one heap off (power {power:.2}): {heaps:?}");
}
