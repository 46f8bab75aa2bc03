//! The paper's Fig. 1 bed (the embedded default scene, 50 cycles) forms f/2
//! surface waves: 5.5 heaps in W = 150 in the paper, period two cycles.

use vibrobed::run::{RunOptions, run};
use vibrobed::scene::Scene;

#[test]
fn default_scene_forms_f2_heaps_like_fig1() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::default_scene();
    let s = run(&scene, &RunOptions::new(dir.path().join("fig1"))).unwrap();
    let wave = s.waves.wave.expect("profiles were sampled");
    println!(
        "Fig. 1 bed: {:.2} heaps, lambda {:.2}, contrast {:.2}, correlations {:?} {:?}",
        wave.heaps, wave.wavelength, wave.contrast, s.waves.corr_lag1, s.waves.corr_lag2
    );
    assert!((5.0..=7.0).contains(&wave.heaps), "{wave:?}");
    assert!(wave.contrast > 0.3, "the heaps must stand out of the noise: {wave:?}");
    // Period two cycles: the surface is anti-correlated with itself one cycle on,
    // correlated two cycles on.
    assert!(s.waves.period_doubled);
    assert!(s.waves.corr_lag1.unwrap() < -0.3 && s.waves.corr_lag2.unwrap() > 0.3, "{s:?}");
    assert!(s.budget_error_rel < 1e-3, "{s:?}");
}
