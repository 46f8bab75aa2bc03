//! What a law tells a reference engine: its data style, whether the engine's
//! walls can move, and the values the engine's deck needs.

use crate::physics::M;
use crate::physics::dissipation::{Dissipation, LimitDamping};
use crate::physics::friction::Friction;

/// Atom style of an engine's data file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtomStyle {
    /// id type x y z: point particles with a per-type mass.
    Atomic,
    /// id type diameter density x y z: finite discs (LAMMPS sphere, LIGGGHTS granular).
    Sphere,
}

/// How a reference engine runs a contact law: its data style, its walls, and
/// the values the deck needs (which deck, `engine::deck` decides).
#[derive(Clone, Debug, PartialEq)]
pub struct EngineLaw {
    pub atom_style: AtomStyle,
    /// Whether the engine's walls can move as A sin(2 pi t); if not, the deck
    /// needs the container frame.
    pub moving_walls: bool,
    /// The engine's walls act as the paper's only while every centre stays
    /// farther than this from them (granular walls flip their normal past their
    /// plane, d/2 inside the paper's wall); None when they do everywhere.
    pub walls_hold_to: Option<f64>,
    pub values: Vec<(&'static str, String)>,
}

/// A friction coefficient far beyond any force ratio in a bed, so the engines'
/// Coulomb limit on the tangential damping force never binds.
pub const NEVER_BINDING_MU: f64 = 1e12;

/// How far inside the paper's wall the engines' granular wall planes stand: they
/// touch a disc of radius d/2 when its centre is within d/2 of the plane, as the
/// paper's wall does within d.
pub const GRANULAR_PLANE: f64 = 0.5 * crate::physics::D;

/// A number as the engines read it back bit for bit (shortest round-trip form).
pub fn engine_number(x: f64) -> String {
    format!("{x:e}")
}

impl EngineLaw {
    /// The LAMMPS law with `friction`: the tangential spring with history and
    /// Coulomb's limit in place of the velocity-only shear (the same rule as
    /// [`Friction::tangential`]), for pairs and walls; the deck integrates the spins.
    pub fn with_lammps_friction(mut self, friction: &Friction) -> EngineLaw {
        let n = engine_number;
        let x_t =
            self.values.iter().find(|v| v.0 == "x_t").map(|v| v.1.clone()).expect("a granular law's x_t");
        for (key, value) in &mut self.values {
            match *key {
                "mu" => *value = n(friction.mu),
                "tangential" => {
                    *value = format!("linear_history {} {x_t} {}", n(friction.kt), n(friction.mu))
                }
                "tangential_note" => {
                    *value = format!(
                        "linear_history: a tangential spring kt = {} with history, capped at mu |F_n| with mu = {} \
                         (Cundall-Strack, sliding spring truncated); the contact point moves with the spins, \
                         which fix nve/sphere integrates.",
                        n(friction.kt),
                        n(friction.mu)
                    )
                }
                _ => {}
            }
        }
        self
    }
}

/// LAMMPS pair granular with constant damping: eta_n = gamma_n m, eta_t = x_t eta_n.
pub(super) fn granular(
    normal: &str,
    kn_pair: f64,
    kn_wall: f64,
    note: String,
    d: &Dissipation,
) -> Result<EngineLaw, String> {
    if d.limit_damping == LimitDamping::Normal {
        return Err("LAMMPS's limit_damping cuts the whole contact (limit_damping = \"contact\"); it \
                    cannot keep the shear of a cut normal force (\"normal\")"
            .into());
    }
    let x_t = if d.gamma_n > 0.0 {
        d.gamma_s / d.gamma_n
    } else if d.gamma_s == 0.0 {
        0.0
    } else {
        return Err(
            "LAMMPS pair granular scales the tangential damping by the normal one (x_t = gamma_s/gamma_n): \
                    gamma_n = 0 with gamma_s > 0 cannot be written"
                .into(),
        );
    };
    let n = engine_number;
    Ok(EngineLaw {
        atom_style: AtomStyle::Sphere,
        moving_walls: false,
        walls_hold_to: Some(GRANULAR_PLANE),
        values: vec![
            ("normal", normal.to_string()),
            ("normal_note", note),
            ("kn_pair", n(kn_pair)),
            ("kn_wall", n(kn_wall)),
            ("gamma_n", n(d.gamma_n * M)),
            ("x_t", n(x_t)),
            ("mu", n(NEVER_BINDING_MU)),
            ("tangential", format!("linear_nohistory {} {}", n(x_t), n(NEVER_BINDING_MU))),
            (
                "tangential_note",
                "linear_nohistory: no spring and no rotation (fix nve), so the tangential velocity is the \
                 centres'; mu is far beyond any force ratio here, so the Coulomb limit never binds."
                    .into(),
            ),
            // After `damping velocity`: the normal force is cut at zero where it
            // would attract, and the Coulomb limit then cuts the shear.
            (
                "limit_damping",
                if d.limit_damping == LimitDamping::Contact {
                    " limit_damping".into()
                } else {
                    String::new()
                },
            ),
        ],
    })
}
