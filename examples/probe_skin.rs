use vibrobed::engine::{DeckSettings, Engine, run_engine};
use vibrobed::scene::Scene;
use vibrobed::xcheck::exactness::max_distance;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = Scene::load(None, &args).unwrap();
    let lab = vibrobed::initial::initial_state(&scene).unwrap();
    let dir = std::path::Path::new("/tmp/skin");
    let a = run_engine(
        Engine::Lammps,
        &scene,
        &lab,
        &DeckSettings {
            steps: 2500,
            skin: 0.3,
            dump_every: 500,
            thermo_every: 500,
        },
        &dir.join("a"),
    )
    .unwrap();
    let b = run_engine(
        Engine::Lammps,
        &scene,
        &lab,
        &DeckSettings {
            steps: 2500,
            skin: 0.5,
            dump_every: 500,
            thermo_every: 500,
        },
        &dir.join("b"),
    )
    .unwrap();
    for (x, y) in a.frames.iter().zip(&b.frames) {
        println!(
            "{:5} skin floor {:.3e}",
            x.step,
            max_distance(x, y).unwrap()
        );
    }
}
