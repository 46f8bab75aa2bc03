use vibrobed::engine::Engine;
use vibrobed::scene::Scene;
use vibrobed::xcheck::exactness::{compare, compare_engines};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = Scene::load(None, &args).unwrap();
    let lab = if std::env::var("EQ").is_ok() {
        vibrobed::xcheck::exactness::equilibrated(&scene, 3).unwrap()
    } else {
        vibrobed::initial::initial_state(&scene).unwrap()
    };
    let dir = std::path::Path::new("/tmp/eng");
    let ll = compare_engines(
        Engine::Lammps,
        Engine::Liggghts,
        &scene,
        &lab,
        2500,
        100,
        dir,
    )
    .unwrap();
    let nl = compare(Engine::Lammps, &scene, &lab, 2500, 100, &dir.join("nl")).unwrap();
    let ng = compare(Engine::Liggghts, &scene, &lab, 2500, 100, &dir.join("ng")).unwrap();
    println!("step  lammps-liggghts  native-lammps  lammps-floor  native-liggghts  liggghts-floor");
    for i in 0..ll.len() {
        println!(
            "{:5} {:.3e} {:.3e} {:.3e} {:.3e} {:.3e}",
            ll[i].0,
            ll[i].1,
            nl.native_vs_engine[i],
            nl.floor[i],
            ng.native_vs_engine[i],
            ng.floor[i]
        );
    }
}
