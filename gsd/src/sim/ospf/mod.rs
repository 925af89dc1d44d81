//! OSPFv3 over the constellation in virtual time (issue 7): the topology of a Walker constellation
//! and its ground stations over time as a contact plan ([`plan`]), a network of
//! `stack::ospf::Instance`s exchanging encoded packets over those links with their delays
//! ([`network`]), and the measurements: reroute time after unplanned failures, probe losses across
//! predicted hand-overs, LSAs flooded per day, contact-plan aware against plain OSPF ([`measure`]).
//!
//! - [`ephemeris`]: sampled Earth-fixed satellite states, interpolated.
//! - [`plan`]: link rules and the contact plan.
//! - [`scenario`]: the mission (constellation, stations, schedule, probe flows).
//! - [`spread`]: planned changes spread apart so each is a single-link change.
//! - [`network`]: the routers, links and probes in virtual time.
//! - [`measure`]: the three measurements.

pub mod ephemeris;
pub mod measure;
pub mod network;
pub mod plan;
pub mod scenario;
pub mod spread;

pub use measure::{reroute_times, run, Reroute, RunReport};
pub use network::{FloodStats, Flow, FlowStats, LossBurst, Losses, Mode, Network, NetworkConfig};
pub use plan::{ContactPlan, IslRules, LinkKind};
pub use scenario::{Scenario, ScenarioError};
