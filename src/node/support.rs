//! What standing needs between JointStates, sized at start-up: the support polygon's
//! buffers, the feet as contacts, the standing torques' message, and what the engine hands
//! [`standing`](super::standing) for one sample. Everything in the frame `com` is
//! published in.

use super::settings::Feet;
pub use super::stance::SoleShape;
use crate::msgs::*;
use biped_model::contact_inverse_dynamics::Contact;
use biped_model::data::Force;
use biped_model::thesis::footprint::Footprint;
use biped_model::support_polygon::SupportPolygon;
use biped_model::{LinkIndex, Robot};
use nalgebra::Vector3 as V3;

/// The per-message state of this module, sized at start-up.
#[derive(Clone, Debug, Default)]
pub struct Balance {
    pub(super) polygon: SupportPolygon,
    /// The floor's height (published frame) of the polygon.
    pub(super) floor: f64,
    /// The soles' corners on the floor (published frame, x–y).
    pub(super) points: [[f64; 2]; biped_model::support_polygon::SUPPORT_CAPACITY],
    /// The feet as flat contacts at their links' frames (as `contacts: [LINK]` in
    /// JointTorques).
    pub(super) contacts: [Option<Contact>; 2],
    /// For each published effort, its degree of freedom.
    pub(super) dofs: Vec<usize>,
}

impl Balance {
    pub fn new(robot: &Robot, feet: Option<&Feet>) -> Balance {
        let frame = |l: LinkIndex| Some(Contact::flat(l));
        let contacts = feet.map_or([None, None], |f| f.links.map(frame));
        Balance { contacts, dofs: (0..robot.nv()).collect(), ..Default::default() }
    }
}

/// The outputs [`Core::support`] fills: what engine.rs's Outputs holds for this module.
pub fn standing_torques_message(robot: &Robot) -> OutJointState {
    OutJointState {
        header: OutHeader::default(),
        name: SharedSeq::new(robot.dof_names().map(str::to_string).collect()),
        position: SharedSeq::new(Vec::new()),
        velocity: SharedSeq::new(Vec::new()),
        effort: SharedSeq::new(vec![0.0; robot.nv()]),
    }
}

/// What the engine knows of one accepted sample, as published.
pub(super) struct Standing<'a> {
    pub stamp: Time,
    pub ground: Option<&'a Footprint>,
    /// The contact points of both feet, root frame.
    pub contacts_root: [V3<f64>; 2],
    pub com: V3<f64>,
    pub capture_point: Option<V3<f64>>,
    /// ṗ and ḣ_G, published frame; None while q̈ is unknown.
    pub rate: Option<Force>,
}

