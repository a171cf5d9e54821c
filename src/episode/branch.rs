//! Re-flying from a step: who takes the flight over there. Until that step they watch: they
//! see every frame and state the flight's own agent and pilot see, so their memory (frame
//! stacks, the previous frame, reaction delays, noise) is what it would be had they flown
//! from the start. The same controller as the original's therefore flies on exactly as the
//! original did.

use crate::pilot::Pilot;
use crate::policy::Controller;

/// Who flies the branch.
pub enum Successor<'a> {
    /// A controller replaces the agent (the flight's pilot, if any, keeps watching it).
    Agent(Box<dyn Controller + 'a>),
    /// A pilot flies alone from there (the agent leaves the flight).
    Pilot(Box<Pilot>),
    /// A person at the stick takes the watching pilot's place (the live app); the agent
    /// flies on until they steer.
    Person,
}

/// A branch of a flight: `successor` flies from step `at_step` on.
pub struct Branch<'a> {
    /// The first step the successor flies.
    pub at_step: u64,
    /// Who flies from there.
    pub successor: Successor<'a>,
}
