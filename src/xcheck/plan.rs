//! What a cross-check compares: a suite file (`suites/quick.toml`,
//! `suites/full.toml`, or a user's own) or one scene, resolved into cases of
//! scenes and the engines that can run them.

use crate::engine::Engine;
use crate::scene::{Layer, Scene, SceneError};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The suites kept in the repository, embedded so the binary runs them anywhere.
const BUILTIN: &[(&str, &str)] =
    &[("quick", include_str!("../../suites/quick.toml")), ("full", include_str!("../../suites/full.toml"))];

/// The built-in suite whose report is committed, and where.
const COMMITTED: (&str, &str) = ("full", "reference/xcheck-full");

/// Which engines cross-check a scene: one, or every engine that can run it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engines {
    All,
    Only(Engine),
}

impl std::str::FromStr for Engines {
    type Err = String;
    fn from_str(s: &str) -> Result<Engines, String> {
        if s == "all" {
            return Ok(Engines::All);
        }
        Engine::from_slug(s).map(Engines::Only).ok_or_else(|| {
            let slugs: Vec<&str> = Engine::ALL.iter().map(|e| e.slug()).collect();
            format!("expected {} or all (got {s:?})", slugs.join(", "))
        })
    }
}

/// The ensemble metrics a case can compare.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// rho(y, phase), bin by bin.
    Density,
    /// Kinetic energy per disc in each phase bin.
    KineticEnergy,
    /// Granular temperature in each phase bin: the kinetic energy per disc about
    /// the bed's centre-of-mass velocity. The drive sets the bed's collective
    /// motion, which dominates the kinetic energy; the fluctuations about it are
    /// what the dissipation balances, so they follow gamma_n more closely.
    Temperature,
    /// W_in - dE per cycle.
    Dissipation,
    /// Energy lost in one cycle with the drive off.
    FreeCooling,
    /// W / lambda from h(x).
    Heaps,
}

impl Metric {
    /// What a case compares unless it names its metrics: all but the heap
    /// count, which has power only on a bed wide enough for heaps and driven
    /// above its onset (the full suite's Fig. 1 bed asks for it), and would
    /// otherwise take a share of the false-alarm budget for nothing.
    pub const DEFAULT: [Metric; 5] = [
        Metric::Density,
        Metric::KineticEnergy,
        Metric::Temperature,
        Metric::Dissipation,
        Metric::FreeCooling,
    ];
}

/// A suite file as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSuite {
    /// One line on what the suite is for.
    about: String,
    /// The false-alarm rate shared by all of the suite's statistical comparisons.
    alpha: f64,
    /// Seeds per ensemble, unless a case says otherwise.
    seeds: u64,
    /// Scene keys every case starts from.
    #[serde(default)]
    set: Option<toml::Table>,
    /// LAMMPS against LIGGGHTS on this scene: how far apart two engines of one law drift.
    #[serde(default)]
    engines_control: Option<RawControl>,
    #[serde(rename = "case")]
    cases: Vec<RawCase>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawControl {
    set: toml::Table,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    label: String,
    /// A scene file, relative to the suite file.
    #[serde(default)]
    scene: Option<PathBuf>,
    #[serde(default)]
    set: Option<toml::Table>,
    /// Default: every engine that can run the scene.
    #[serde(default)]
    engines: Option<Vec<String>>,
    #[serde(default = "yes")]
    exactness: bool,
    /// An absolute bound on the distance after the exactness horizon.
    #[serde(default)]
    bound: Option<f64>,
    /// Default: [`Metric::DEFAULT`].
    #[serde(default)]
    statistics: Option<Vec<Metric>>,
    #[serde(default)]
    seeds: Option<u64>,
}

fn yes() -> bool {
    true
}

/// One scene, cross-checked in `engines`.
#[derive(Clone, Debug)]
pub struct Case {
    pub label: String,
    pub scene: Scene,
    /// The scene the engines are given: `scene`, except where a test proves
    /// that a verdict sees a wrong parameter.
    pub engine_scene: Scene,
    pub engines: Vec<Engine>,
    /// Engines left out, with the reason.
    pub cannot: Vec<(Engine, String)>,
    pub exactness: bool,
    pub bound: Option<f64>,
    pub metrics: Vec<Metric>,
    pub seeds: u64,
}

/// A whole cross-check: its cases and how it is judged.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Shown in the report's title.
    pub name: String,
    /// Where its report goes when no folder is named: the committed report's
    /// folder for the suite whose report is committed, else none.
    pub home: Option<PathBuf>,
    /// The command that reruns it.
    pub command: String,
    pub about: String,
    pub alpha: f64,
    pub control: Option<Scene>,
    pub cases: Vec<Case>,
}

/// The most seeds a case may run (each is several runs per engine).
pub const MAX_SEEDS: u64 = 256;

impl Plan {
    /// A built-in suite by name, or a suite file.
    pub fn suite(name_or_file: &str) -> Result<Plan, SceneError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_file) {
            let file = format!("suites/{name}.toml (built in)");
            let plan = Plan::parse(&file, Path::new("."), text, format!("--suite {name}"))?;
            let home = (*name == COMMITTED.0).then(|| PathBuf::from(COMMITTED.1));
            return Ok(Plan { home, ..plan });
        }
        let path = Path::new(name_or_file);
        let file = path.display().to_string();
        let text = crate::io::read_bounded(path, crate::io::MAX_TEXT_FILE).map_err(|e| {
            let known: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            SceneError::new(
                &file,
                "-",
                format!("not a built-in suite ({}) and cannot be read: {e}", known.join(", ")),
            )
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Plan::parse(&file, &base, &text, format!("--suite {file}"))
    }

    fn parse(file: &str, base: &Path, text: &str, command: String) -> Result<Plan, SceneError> {
        let raw: RawSuite =
            toml::from_str(text).map_err(|e| SceneError::new(file, "-", e.to_string().trim().to_string()))?;
        if !(raw.alpha > 0.0 && raw.alpha < 1.0) {
            return Err(SceneError::new(file, "alpha", format!("must be in (0, 1) (got {})", raw.alpha)));
        }
        let seeds = |key: &str, n: u64| {
            if (2..=MAX_SEEDS).contains(&n) {
                Ok(n)
            } else {
                // One seed has no spread to compare with.
                Err(SceneError::new(file, key, format!("must be 2 to {MAX_SEEDS} (got {n})")))
            }
        };
        seeds("seeds", raw.seeds)?;
        if raw.cases.is_empty() {
            return Err(SceneError::new(file, "case", "a suite needs at least one [[case]]"));
        }
        let mut shared = vec![Layer::default_scene()];
        if let Some(set) = raw.set {
            shared.push(Layer::from_table(&format!("{file} [set]"), base, set)?);
        }
        let control = match raw.engines_control {
            Some(c) => {
                let mut layers = shared.clone();
                layers.push(Layer::from_table(&format!("{file} [engines_control.set]"), base, c.set)?);
                Some(Scene::resolve(&layers)?)
            }
            None => None,
        };
        let mut cases = Vec::new();
        for (i, c) in raw.cases.into_iter().enumerate() {
            let at = format!("case[{}]", i + 1);
            let mut layers = shared.clone();
            if let Some(scene) = &c.scene {
                layers.push(Layer::from_file(&base.join(scene))?);
            }
            if let Some(set) = c.set {
                layers.push(Layer::from_table(&format!("{file} {at}.set"), base, set)?);
            }
            let scene = Scene::resolve(&layers)?;
            let asked = match &c.engines {
                None => None,
                Some(names) => Some(
                    names
                        .iter()
                        .map(|n| {
                            engine_named(n).map_err(|m| SceneError::new(file, &format!("{at}.engines"), m))
                        })
                        .collect::<Result<Vec<_>, _>>()?,
                ),
            };
            let (engines, cannot) = choose_engines(&scene, asked.as_deref())
                .map_err(|m| SceneError::new(file, &format!("{at}.engines"), m))?;
            let metrics = c.statistics.unwrap_or_else(|| Metric::DEFAULT.to_vec());
            if !c.exactness && metrics.is_empty() {
                return Err(SceneError::new(file, &at, "compares nothing: set exactness or statistics"));
            }
            let seeds = seeds(&format!("{at}.seeds"), c.seeds.unwrap_or(raw.seeds))?;
            cases.push(Case {
                label: c.label,
                engine_scene: scene.clone(),
                scene,
                engines,
                cannot,
                exactness: c.exactness,
                bound: c.bound,
                metrics,
                seeds,
            });
        }
        let name = Path::new(file).file_stem().map_or(file.to_string(), |s| s.to_string_lossy().to_string());
        Ok(Plan { name, home: None, command, about: raw.about, alpha: raw.alpha, control, cases })
    }

    /// One scene, in the engines asked for (None: every engine that can run it),
    /// over `seeds` seeds at the quick suite's false-alarm rate.
    pub fn scene(scene: Scene, command: String, engines: Engines, seeds: u64) -> anyhow::Result<Plan> {
        let asked = match engines {
            Engines::All => None,
            Engines::Only(e) => Some(vec![e]),
        };
        let (engines, cannot) = choose_engines(&scene, asked.as_deref()).map_err(anyhow::Error::msg)?;
        if engines.is_empty() {
            let why: Vec<String> = cannot.iter().map(|(_, why)| why.clone()).collect();
            anyhow::bail!("no engine can run this scene: {}", why.join("; "));
        }
        if !(2..=MAX_SEEDS).contains(&seeds) {
            anyhow::bail!("--seeds: must be 2 to {MAX_SEEDS} (got {seeds})");
        }
        let quick = Plan::suite("quick")?;
        Ok(Plan {
            name: scene.name.clone(),
            home: None,
            command,
            about: format!("the scene {}, in every engine that can run it", scene.name),
            alpha: quick.alpha,
            control: None,
            cases: vec![Case {
                label: scene.name.clone(),
                engine_scene: scene.clone(),
                scene,
                engines,
                cannot,
                exactness: true,
                bound: None,
                metrics: Metric::DEFAULT.to_vec(),
                seeds,
            }],
        })
    }

    /// Statistical comparisons the plan makes: one per metric, engine and case.
    pub fn statistical_comparisons(&self) -> usize {
        self.cases.iter().map(|c| c.metrics.len() * c.engines.len()).sum()
    }

    /// The false-alarm rate of each statistical comparison (Bonferroni).
    pub fn alpha_per_comparison(&self) -> f64 {
        self.alpha / self.statistical_comparisons().max(1) as f64
    }

    /// The engines the plan runs.
    pub fn engines(&self) -> Vec<Engine> {
        let mut all: Vec<Engine> = self.cases.iter().flat_map(|c| c.engines.clone()).collect();
        if self.control.is_some() {
            all.extend([Engine::Lammps, Engine::Liggghts]);
        }
        Engine::ALL.into_iter().filter(|e| all.contains(e)).collect()
    }
}

fn engine_named(name: &str) -> Result<Engine, String> {
    Engine::ALL
        .into_iter()
        .find(|e| e.name().eq_ignore_ascii_case(name))
        .ok_or_else(|| format!("must name engines among lammps, liggghts, yade (got {name:?})"))
}

/// The engines that run a scene, and those that cannot with why.
type Chosen = (Vec<Engine>, Vec<(Engine, String)>);

/// The engines asked for (None: all) that can run `scene`, and those that
/// cannot, with why; an engine asked for by name that cannot is an error.
fn choose_engines(scene: &Scene, asked: Option<&[Engine]>) -> Result<Chosen, String> {
    let (mut can, mut cannot) = (Vec::new(), Vec::new());
    for engine in asked.map_or(Engine::ALL.to_vec(), <[Engine]>::to_vec) {
        match engine.can_run(scene) {
            Ok(_) => can.push(engine),
            Err(why) if asked.is_some() => return Err(why),
            Err(why) => cannot.push((engine, why)),
        }
    }
    Ok((can, cannot))
}

impl Plan {
    /// Where the report goes when no --out is given: the committed report's
    /// folder for the suite that has one, else a new folder under runs/.
    pub fn default_out(&self) -> PathBuf {
        self.home.clone().unwrap_or_else(|| {
            PathBuf::from(format!(
                "runs/xcheck-{}-{}",
                self.name,
                chrono::Local::now().format("%Y%m%d-%H%M%S")
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_suites_read_and_every_case_runs_in_an_engine() {
        for (name, _) in BUILTIN {
            let plan = Plan::suite(name).unwrap();
            assert!(plan.cases.iter().all(|c| !c.engines.is_empty()), "{name}");
            assert!(plan.statistical_comparisons() > 0, "{name}");
        }
    }

    #[test]
    fn an_engine_that_cannot_run_a_scene_is_named_and_asking_for_it_is_an_error() {
        let sc = Scene::load(None, &["model=wca".into()]).unwrap();
        let (can, cannot) = choose_engines(&sc, None).unwrap();
        assert_eq!(can, [Engine::Lammps]);
        assert!(cannot[0].1.contains("LIGGGHTS runs only the hooke law"), "{cannot:?}");
        let asked = choose_engines(&sc, Some(&[Engine::Liggghts])).unwrap_err();
        assert!(asked.contains("hooke"), "{asked}");
        let lab = Scene::load(None, &["model=hooke".into(), "frame=lab".into()]).unwrap();
        let (_, cannot) = choose_engines(&lab, None).unwrap();
        assert!(cannot.iter().any(|(_, why)| why.contains("frame=container")), "{cannot:?}");
    }

    #[test]
    fn a_bad_suite_file_names_its_key() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("about = \"x\"\nalpha = 2\nseeds = 4\n[[case]]\nlabel = \"a\"\n", "`alpha`"),
            ("about = \"x\"\nalpha = 0.01\nseeds = 1\n[[case]]\nlabel = \"a\"\n", "`seeds`"),
            ("about = \"x\"\nalpha = 0.01\nseeds = 4\ncase = []\n", "`case`"),
            (
                "about = \"x\"\nalpha = 0.01\nseeds = 4\n[[case]]\nlabel = \"a\"\nengines = [\"gromacs\"]\n",
                "engines",
            ),
            (
                "about = \"x\"\nalpha = 0.01\nseeds = 4\n[[case]]\nlabel = \"a\"\nengines = [\"liggghts\"]\n",
                "LIGGGHTS runs only",
            ),
            ("about = \"x\"\nalpha = 0.01\nseeds = 4\n[[case]]\nlabel = \"a\"\n[case.set]\nk = -1\n", "`k`"),
            ("about = \"x\"\nalpha = 0.01\nseeds = 4\nfoo = 1\n", "unknown field `foo`"),
        ];
        for (text, says) in cases {
            let path = dir.path().join("s.toml");
            std::fs::write(&path, text).unwrap();
            let e = Plan::suite(path.to_str().unwrap()).unwrap_err().to_string();
            assert!(e.contains("s.toml") && e.contains(says), "{text}: {e}");
        }
        let e = Plan::suite("nosuch").unwrap_err().to_string();
        assert!(e.contains("not a built-in suite (quick, full)"), "{e}");
    }
}
