//! Decks: the template `lammps_inputs/<engine>/bed.in` with the law's fragment
//! and the frame's drive pasted in and every `{{value}}` taken from the scene, so
//! it reads as ordinary LAMMPS input that runs by hand (`lmp -in in.bed`).

use super::Engine;
use crate::io::{lammps_data, write_atomic};
use crate::physics::container::Frame;
use crate::physics::law::{AtomStyle, engine_number};
use crate::physics::state::State;
use crate::scene::Scene;
use crate::sim::integrator::SKIN;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The deck templates, embedded so that the binary writes decks anywhere.
const TEMPLATES: &[(&str, &str)] = &[
    ("lammps/bed.in", include_str!("../../lammps_inputs/lammps/bed.in")),
    ("lammps/drive_lab.in", include_str!("../../lammps_inputs/lammps/drive_lab.in")),
    ("lammps/drive_container.in", include_str!("../../lammps_inputs/lammps/drive_container.in")),
    ("lammps/law_wca.in", include_str!("../../lammps_inputs/lammps/law_wca.in")),
    ("lammps/law_granular.in", include_str!("../../lammps_inputs/lammps/law_granular.in")),
    ("liggghts/bed.in", include_str!("../../lammps_inputs/liggghts/bed.in")),
    ("yade/bed.py", include_str!("../../lammps_inputs/yade/bed.py")),
];

fn template(name: &str) -> &'static str {
    TEMPLATES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .expect("every fragment a law names is embedded")
}

/// What a deck runs and writes, beyond the scene itself.
#[derive(Clone, Debug)]
pub struct DeckSettings {
    pub steps: u64,
    /// Neighbour skin (changes only the order of the force sums).
    pub skin: f64,
    pub dump_every: u64,
    pub thermo_every: u64,
    /// LAMMPS's spatial sort of its atoms (its default). Off, LAMMPS sums its
    /// forces in the data file's order, another order than its own, as the
    /// native code's is (LAMMPS only).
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

/// Fill `{{key}}` placeholders; every placeholder must be known.
pub fn render(text: &str, values: &[(&str, String)]) -> Result<String, String> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut rest = text;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let end = rest[at..].find("}}").ok_or("unclosed {{ in a template")? + at;
        let key = &rest[at + 2..end];
        let v = values
            .iter()
            .find(|(k, _)| *k == key)
            .ok_or_else(|| format!("the template needs {{{{{key}}}}}, which nothing provides"))?;
        out.push_str(&v.1);
        rest = &rest[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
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
    ];
    values.extend(law.values.iter().cloned());
    let deck = match engine {
        Engine::Lammps => {
            let drive = match scene.frame {
                Frame::Lab => template("lammps/drive_lab.in"),
                Frame::Container => template("lammps/drive_container.in"),
            };
            values.push(("drive", render(drive, &values).map_err(anyhow::Error::msg)?));
            values.push(("law", render(template(law.fragment), &values).map_err(anyhow::Error::msg)?));
            render(template("lammps/bed.in"), &values)
        }
        Engine::Liggghts => render(template(law.fragment), &values),
        Engine::Yade => {
            let (python, module) = super::yade_python()?;
            values.push(("python", python));
            values.push(("yade_py", module));
            render(template(law.fragment), &values)
        }
    }
    .map_err(anyhow::Error::msg)?;
    let path = dir.join(engine.deck_file());
    write_atomic(&path, deck.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_fills_every_placeholder_or_says_which_is_missing() {
        assert_eq!(render("a {{x}} b {{y}}", &[("x", "1".into()), ("y", "2".into())]).unwrap(), "a 1 b 2");
        assert!(render("a {{z}}", &[("x", "1".into())]).unwrap_err().contains("{{z}}"));
    }

    #[test]
    fn every_fragment_a_law_names_is_embedded() {
        use crate::physics::dissipation::Dissipation;
        use crate::physics::law::{Model, ModelKind};
        let d = Dissipation::new(2.0, 2.0);
        for &kind in ModelKind::ALL {
            let law = Model::new(kind, 1.0);
            template(law.lammps(&d).unwrap().fragment);
            if let Ok(l) = law.liggghts(&d) {
                template(l.fragment);
            }
        }
        assert!(Model::new(ModelKind::Wca, 1.0).liggghts(&d).is_err());
    }
}
