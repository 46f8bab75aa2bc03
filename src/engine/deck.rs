//! Decks: the template `templates/decks/<engine>/` (rendered by `io::template`,
//! as the reports are) with the law's fragment and the frame's drive pasted in
//! and every `{{value}}` taken from the scene, so it reads as ordinary input that
//! runs by hand (`lmp -in in.bed`).

use super::Engine;
use crate::io::{lammps_data, template, write_atomic};
use crate::physics::container::Frame;
use crate::physics::friction::Inertia;
use crate::physics::law::{AtomStyle, ModelKind, engine_number};
use crate::physics::state::State;
use crate::scene::Scene;
use crate::sim::integrator::SKIN;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// What a deck runs and writes, beyond the scene itself.
#[derive(Clone, Debug)]
pub struct DeckSettings {
    pub steps: u64,
    /// Neighbour skin (changes only the order of the force sums).
    pub skin: f64,
    pub dump_every: u64,
    pub thermo_every: u64,
    /// LAMMPS's and LIGGGHTS's spatial sort of their atoms (their default).
    /// Off, they sum their forces in the data file's order, another order than
    /// their own, as the native code's is (Yade has no such sort).
    pub sort_atoms: bool,
}

impl DeckSettings {
    pub fn for_scene(scene: &Scene) -> DeckSettings {
        // By default, every phase at which h(x) is sampled.
        let every_phase = scene.steps_per_cycle / scene.output.surface_phases;
        let dump_every = if scene.output.dump_every > 0 { scene.output.dump_every } else { every_phase };
        DeckSettings {
            steps: scene.steps,
            skin: SKIN,
            dump_every,
            thermo_every: 25.min(scene.steps_per_cycle),
            sort_atoms: true,
        }
    }
}

/// The deck template of `engine` for `model` (under `templates/decks/`): for
/// LAMMPS the law's fragment, pasted into `lammps/bed.in` with the frame's
/// drive; for LIGGGHTS and Yade (hooke only) the whole deck.
fn fragment(engine: Engine, model: ModelKind) -> &'static str {
    match (engine, model) {
        (Engine::Lammps, ModelKind::Wca) => "decks/lammps/law_wca.in",
        (Engine::Lammps, _) => "decks/lammps/law_granular.in",
        (Engine::Liggghts, _) => "decks/liggghts/bed.in",
        (Engine::Yade, _) => "decks/yade/bed.py",
    }
}

/// A deck template filled from `values` (`io::template`: a value nothing gives is an error).
fn render(name: &str, values: &[(&str, String)]) -> anyhow::Result<String> {
    let context: std::collections::BTreeMap<&str, &str> =
        values.iter().map(|(k, v)| (*k, v.as_str())).collect();
    template::render(name, context)
}

/// Remove the deck files of every engine from `dir` (for `deck --force`, so
/// that no other engine's deck is left beside the new one); other files stay.
pub fn clear_decks(dir: &Path) -> anyhow::Result<()> {
    for name in Engine::DECK_FILES {
        let path = dir.join(name);
        if path.is_file() {
            std::fs::remove_file(&path).with_context(|| format!("cannot remove {}", path.display()))?;
        }
    }
    Ok(())
}

/// Write `in.bed` and `bed.data` for the engine into `dir`; returns the deck's path.
pub fn write_deck(
    engine: Engine,
    scene: &Scene,
    lab: &State,
    settings: &DeckSettings,
    dir: &Path,
) -> anyhow::Result<PathBuf> {
    let law = engine.can_run(scene).map_err(anyhow::Error::msg)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let n = engine_number;
    let state = scene.container().shift(lab, Frame::Lab, scene.frame, 0.0);
    let (lo, hi) = state.y_range();
    let y_box = ((lo - scene.amplitude() - 2.0).min(-scene.amplitude() - 2.0), hi + 2.0);
    if engine == Engine::Yade {
        // Yade's script reads a plain table, every number in shortest round-trip form.
        let mut csv = String::from("id,x,y,vx,vy\n");
        for i in 0..state.x.len() {
            let (x, v) = (state.x[i], state.v[i]);
            csv.push_str(&format!("{},{:e},{:e},{:e},{:e}\n", state.id[i], x.x, x.y, v.x, v.y));
        }
        write_atomic(&dir.join(Engine::Yade.data_file()), csv.as_bytes())?;
    } else {
        let data = lammps_data::render_style(
            &state,
            (0.0, scene.width),
            y_box,
            &format!("vibrobed scene {} ({} frame)", scene.name, scene.frame.name()),
            law.atom_style,
        );
        write_atomic(&dir.join(Engine::Lammps.data_file()), data.as_bytes())?;
    }

    let mut values: Vec<(&str, String)> = vec![
        ("name", scene.name.clone()),
        ("model", scene.model.name().to_string()),
        ("frame", scene.frame.name().to_string()),
        ("atom_style", if law.atom_style == AtomStyle::Sphere { "sphere".into() } else { "atomic".into() }),
        ("data_file", Engine::Lammps.data_file().into()),
        (
            "mass",
            if law.atom_style == AtomStyle::Sphere {
                "set             type 1 mass 1.0".into()
            } else {
                "mass            1 1.0".into()
            },
        ),
        ("dt", n(scene.dt())),
        ("skin", n(settings.skin)),
        (
            "atom_sort",
            if settings.sort_atoms {
                "# atoms sorted in space (LAMMPS's default)".into()
            } else {
                "atom_modify     sort 0 0.0".into()
            },
        ),
        ("amplitude", n(scene.amplitude())),
        ("g_s", n(scene.g_s)),
        ("width", n(scene.width)),
        ("inner_right", n(scene.width - 0.5)),
        ("steps", settings.steps.to_string()),
        ("dump_every", settings.dump_every.to_string()),
        ("thermo_every", settings.thermo_every.to_string()),
        (
            "integrate",
            match scene.friction {
                None => "nve".into(),
                Some(f) if f.inertia == Inertia::Disc => "nve/sphere disc".into(),
                Some(_) => "nve/sphere".into(),
            },
        ),
        (
            "integrate_note",
            match scene.friction {
                None => ", no rotation".into(),
                Some(f) => format!(
                    " of the centres and the spins, I = {} m R^2 ({})",
                    f.inertia.factor(),
                    f.inertia.name()
                ),
            },
        ),
    ];
    values.extend(law.values.iter().cloned());
    let fragment = fragment(engine, scene.model);
    let deck = match engine {
        Engine::Lammps => {
            let drive = match scene.frame {
                Frame::Lab => "decks/lammps/drive_lab.in",
                Frame::Container => "decks/lammps/drive_container.in",
            };
            values.push(("drive", render(drive, &values)?));
            values.push(("law", render(fragment, &values)?));
            render("decks/lammps/bed.in", &values)?
        }
        Engine::Liggghts => render(fragment, &values)?,
        Engine::Yade => {
            let (python, module) = super::yade_python()?;
            values.push(("python", python));
            values.push(("yade_py", module));
            render(fragment, &values)?
        }
    };
    let path = dir.join(engine.deck_file());
    write_atomic(&path, deck.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deck_value_nothing_provides_is_an_error_naming_it() {
        let e = render("decks/lammps/drive_lab.in", &[]).unwrap_err();
        assert!(format!("{e:#}").contains("decks/lammps/drive_lab.in"), "{e:#}");
    }

    #[test]
    fn every_engine_and_law_has_its_deck_template() {
        for engine in Engine::ALL {
            for &kind in ModelKind::ALL {
                assert!(
                    template::render(fragment(engine, kind), serde_json::json!({})).is_err(),
                    "{engine:?} {kind:?}: a template that needs values"
                );
            }
        }
    }
}
