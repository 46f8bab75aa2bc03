//! Everything a simulation's step depends on besides the state: one value,
//! made once from a scene (`Scene::setup`) and taken by the simulation, the
//! stability bound, the engine decks and the cross-check.

use super::container::{Container, Frame, WallsAt};
use super::dissipation::Dissipation;
use super::friction::Friction;
use super::law::Model;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    /// The contact law of pairs and walls (Eqs. 2, 10, or the linear spring).
    pub law: Model,
    /// Eqs. (3), (4).
    pub dissipation: Dissipation,
    /// Geometry and drive.
    pub container: Container,
    /// The frame of integration.
    pub frame: Frame,
    /// The time step, in cycles.
    pub dt: f64,
    /// Coulomb friction with a tangential spring, and disc rotation; None for
    /// the paper's laws, which have neither.
    pub friction: Option<Friction>,
}

impl Setup {
    /// The walls at time t, in the frame of integration.
    pub fn walls_at(&self, t: f64) -> WallsAt {
        self.container.walls_at(self.frame, t)
    }
}
