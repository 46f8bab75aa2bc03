use vibrobed::engine::{DeckSettings, Engine, run_engine};
use vibrobed::scene::Scene;
use vibrobed::xcheck::exactness::max_distance;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = Scene::load(None, &args).unwrap();
    let lab = vibrobed::initial::initial_state(&scene).unwrap();
    let mut all = lab.clone();
    for (i, p) in all.x.iter_mut().enumerate() {
        if i % 2 == 0 {
            p.x = p.x.next_up();
            p.y = p.y.next_down();
        } else {
            p.x = p.x.next_down();
            p.y = p.y.next_up();
        }
    }
    let dir = std::path::Path::new("/tmp/allulp");
    let st = DeckSettings {
        steps: 2500,
        skin: 0.3,
        dump_every: 500,
        thermo_every: 500,
    };
    let a = run_engine(Engine::Lammps, &scene, &lab, &st, &dir.join("a")).unwrap();
    let b = run_engine(Engine::Lammps, &scene, &all, &st, &dir.join("b")).unwrap();
    for (x, y) in a.frames.iter().zip(&b.frames) {
        println!(
            "{:5} all-atom ulp floor {:.3e}",
            x.step,
            max_distance(x, y).unwrap()
        );
    }
}
