use vibrobed::engine::Engine;
use vibrobed::scene::Scene;
use vibrobed::xcheck::exactness::{compare, equilibrated};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let engine = if args[0] == "liggghts" {
        Engine::Liggghts
    } else {
        Engine::Lammps
    };
    let scene = Scene::load(None, &args[1..].to_vec()).unwrap();
    let lab = equilibrated(&scene, 3).unwrap();
    let r = compare(
        engine,
        &scene,
        &lab,
        2500,
        100,
        std::path::Path::new("/tmp/exact"),
    )
    .unwrap();
    for i in 0..r.steps.len() {
        println!(
            "{:5} {:.3e} {:.3e}",
            r.steps[i], r.native_vs_engine[i], r.floor[i]
        );
    }
}
