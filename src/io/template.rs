//! Reports rendered from Markdown templates (`templates/`, in minijinja's
//! Jinja syntax), embedded so that the binary writes reports anywhere: the
//! prose lives in those files, the numbers come from the code.
//!
//! A template that names a value nothing provides is an error, not a blank.

use minijinja::syntax::SyntaxConfig;
use minijinja::value::Serde;
use minijinja::{Environment, UndefinedBehavior};
use serde::Serialize;
use std::sync::OnceLock;

/// Every template, by its path under `templates/`.
const TEMPLATES: &[(&str, &str)] = &[
    ("paper/report.md", include_str!("../../templates/paper/report.md")),
    ("paper/fig1.md", include_str!("../../templates/paper/fig1.md")),
    ("paper/fig2.md", include_str!("../../templates/paper/fig2.md")),
    ("paper/fixed_gamma.md", include_str!("../../templates/paper/fixed_gamma.md")),
    ("paper/fig2_lammps.md", include_str!("../../templates/paper/fig2_lammps.md")),
    ("paper/eq9.md", include_str!("../../templates/paper/eq9.md")),
    ("paper/fig3.md", include_str!("../../templates/paper/fig3.md")),
    ("paper/nowave.md", include_str!("../../templates/paper/nowave.md")),
    ("paper/sublift.md", include_str!("../../templates/paper/sublift.md")),
    ("paper/coarsening.md", include_str!("../../templates/paper/coarsening.md")),
    ("paper/onset.md", include_str!("../../templates/paper/onset.md")),
    ("paper/near_onset.md", include_str!("../../templates/paper/near_onset.md")),
    ("paper/cut_onsets.md", include_str!("../../templates/paper/cut_onsets.md")),
    ("paper/onset_others.md", include_str!("../../templates/paper/onset_others.md")),
    ("paper/fig3_near_onset.md", include_str!("../../templates/paper/fig3_near_onset.md")),
    ("paper/detector.md", include_str!("../../templates/paper/detector.md")),
    ("paper/depth.md", include_str!("../../templates/paper/depth.md")),
    ("paper/macros.md", include_str!("../../templates/paper/macros.md")),
    ("xcheck/header.md", include_str!("../../templates/xcheck/header.md")),
    ("xcheck/exactness.md", include_str!("../../templates/xcheck/exactness.md")),
    ("xcheck/statistics.md", include_str!("../../templates/xcheck/statistics.md")),
    ("xcheck/engines_verdict.md", include_str!("../../templates/xcheck/engines_verdict.md")),
    ("xcheck/engines_why.md", include_str!("../../templates/xcheck/engines_why.md")),
    ("xcheck/floor_factor.md", include_str!("../../templates/xcheck/floor_factor.md")),
    ("xcheck/verdict.md", include_str!("../../templates/xcheck/verdict.md")),
    ("xcheck/summary.md", include_str!("../../templates/xcheck/summary.md")),
    ("convergence/report.md", include_str!("../../templates/convergence/report.md")),
    ("slurm/sweep.sh", include_str!("../../templates/slurm/sweep.sh")),
    ("decks/lammps/bed.in", include_str!("../../templates/decks/lammps/bed.in")),
    ("decks/lammps/drive_lab.in", include_str!("../../templates/decks/lammps/drive_lab.in")),
    ("decks/lammps/drive_container.in", include_str!("../../templates/decks/lammps/drive_container.in")),
    ("decks/lammps/law_wca.in", include_str!("../../templates/decks/lammps/law_wca.in")),
    ("decks/lammps/law_granular.in", include_str!("../../templates/decks/lammps/law_granular.in")),
    ("decks/liggghts/bed.in", include_str!("../../templates/decks/liggghts/bed.in")),
    ("decks/yade/bed.py", include_str!("../../templates/decks/yade/bed.py")),
];

fn environment() -> &'static Environment<'static> {
    static ENV: OnceLock<Environment<'static>> = OnceLock::new();
    ENV.get_or_init(|| {
        let mut env = Environment::new();
        env.set_undefined_behavior(UndefinedBehavior::Strict);
        // Block tags on their own lines leave no blank lines behind.
        let syntax =
            SyntaxConfig::builder().trim_blocks(true).lstrip_blocks(true).keep_trailing_newline(true).build();
        env.set_syntax(syntax.expect("the default delimiters"));
        for (name, text) in TEMPLATES {
            env.add_template(name, text).unwrap_or_else(|e| panic!("template {name} does not parse: {e:#}"));
        }
        env
    })
}

/// The template `name` rendered with the values of `context`.
pub fn render(name: &str, context: impl Serialize) -> anyhow::Result<String> {
    let t = environment().get_template(name).map_err(|e| anyhow::anyhow!("template {name}: {e:#}"))?;
    t.render(Serde(context)).map_err(|e| anyhow::anyhow!("template {name}: {e:#}"))
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_template_parses() {
        for (name, _) in super::TEMPLATES {
            super::environment().get_template(name).unwrap();
        }
    }

    #[test]
    fn a_value_nothing_provides_is_an_error() {
        let e = super::render("paper/depth.md", serde_json::json!({ "found": true })).unwrap_err();
        assert!(e.to_string().contains("paper/depth.md"), "{e}");
    }
}
