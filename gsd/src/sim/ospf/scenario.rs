//! The simulated mission: a Walker constellation, its ground stations and their antenna
//! schedule (`gsd::schedule`), the probe flows, and the contact plan they make.

use std::time::Duration;

use super::ephemeris::Ephemeris;
use super::network::Flow;
use super::plan::{ContactPlan, Geometry, GroundContact, IslRules};
use crate::mission::{reference_network, reference_stations, reference_walker};
use crate::orbit::walker::Walker;
use crate::orbit::{OrbitError, Propagator, Station, UtcTime};
use crate::schedule::{plan, Demands, Network, PlanOptions, ScheduleError};

/// Errors building a scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Orbits (elements, propagation, stations).
    #[error("orbit: {0}")]
    Orbit(#[from] OrbitError),
    /// The antenna schedule.
    #[error("schedule: {0}")]
    Schedule(#[from] ScheduleError),
}

/// Everything a run is made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The constellation.
    pub walker: Walker,
    /// Stations and antennas; `handover_overlap_s` is the make-before-break overlap.
    pub ground: Network,
    /// Length of the plan, seconds (warm-up included).
    pub duration_s: f64,
    /// The routers start this far into the plan, seconds (0 unless a window is replayed).
    pub start_s: f64,
    /// The run ends this far into the plan, seconds (its end unless a window of a longer plan is
    /// replayed).
    pub end_s: f64,
    /// The first seconds of the plan let the network form; nothing is measured in them.
    pub warmup_s: f64,
    /// Ephemeris and link sampling step, seconds.
    pub step_s: f64,
    /// Cross-plane ISL rules.
    pub rules: IslRules,
    /// Probe flows: pairs of (customer satellite, station index), each probed both ways.
    pub customers: Vec<(usize, usize)>,
    /// Gap between probes of one flow.
    pub probe_interval: Duration,
    /// How long before each change the routers are told (contact-plan mode).
    pub notice: Duration,
}

impl Scenario {
    /// The reference mission, 72°:189/9/8 at 542 km, over `hours` of measurement after a 5-minute
    /// warm-up, starting 2025-06-01T00:00Z.
    pub fn reference(hours: f64) -> Result<Self, ScenarioError> {
        let from = UtcTime::parse_rfc3339("2025-06-01T00:00:00Z")?;
        Ok(Self::new(
            reference_walker(from),
            reference_stations()?,
            300.0 + hours * 3600.0,
            vec![(0, 0), (70, 1), (140, 2)],
        ))
    }

    /// A scenario of `walker` over `stations` (`gsd::mission::reference_network`: two antennas
    /// each, 120 s turnaround and minimum pass, 10° mask; 30 s hand-over overlap), 5 minutes of
    /// warm-up, 10 s steps, 10 ms probes, 60 s notice.
    pub fn new(
        walker: Walker,
        stations: Vec<Station>,
        duration_s: f64,
        customers: Vec<(usize, usize)>,
    ) -> Self {
        // The overlap is longer than the routers' predicted_lead (15 s) plus an adjacency and
        // MinLSInterval (5 s), so that the next satellite is in the routes before the last one goes.
        let ground = reference_network(stations, 30.0);
        Self {
            walker,
            ground,
            duration_s,
            start_s: 0.0,
            end_s: duration_s,
            warmup_s: 300.0,
            step_s: 10.0,
            rules: IslRules::default(),
            customers,
            probe_interval: Duration::from_millis(10),
            notice: Duration::from_secs(60),
        }
    }

    /// The same mission, its routers started `start_s` seconds into the plan (the plan grows by
    /// as much: the measured part keeps its length), to replay one stretch of a long run.
    pub fn starting_at(mut self, start_s: f64) -> Self {
        self.duration_s += start_s - self.start_s;
        self.end_s += start_s - self.start_s;
        self.start_s = start_s;
        self
    }

    /// The same run in a plan (antenna schedule, contacts) of at least `duration_s`, so that a
    /// replayed window sees exactly the contacts a longer run did: the schedule depends on its
    /// horizon.
    pub fn planned_over(mut self, duration_s: f64) -> Self {
        self.duration_s = self.duration_s.max(duration_s);
        self
    }

    /// Node index of station `s`.
    pub fn station_node(&self, s: usize) -> usize {
        self.walker.total as usize + s
    }

    /// The probe flows: each customer satellite to its station and back.
    pub fn flows(&self) -> Vec<Flow> {
        self.customers
            .iter()
            .flat_map(|&(sat, s)| {
                let station = self.station_node(s);
                [
                    Flow {
                        src: sat,
                        dst: station,
                    },
                    Flow {
                        src: station,
                        dst: sat,
                    },
                ]
            })
            .collect()
    }

    /// Propagates the constellation, plans the antennas and derives the contact plan.
    pub fn contact_plan(&self) -> Result<ContactPlan, ScenarioError> {
        let from = self.walker.epoch;
        let to = from.add_seconds(self.duration_s);
        let props = self
            .walker
            .generate()?
            .iter()
            .map(Propagator::new)
            .collect::<Result<Vec<_>, _>>()?;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let passes = self
            .ground
            .find_passes(&props, from, to, threads, &|_, _| {})
            .passes;
        let schedule = plan(
            &self.ground,
            &Demands::default(),
            &passes,
            from,
            to,
            &PlanOptions::default(),
        )?;
        let contacts: Vec<GroundContact> = schedule
            .contacts
            .iter()
            .map(|c| GroundContact {
                station: c.antenna.station,
                satellite: c.satellite,
                start_s: c.start.seconds_since(from),
                end_s: c.end.seconds_since(from),
            })
            .collect();
        let geometry = Geometry {
            ephemeris: Ephemeris::new(&props, from, self.duration_s, self.step_s)?,
            stations: self
                .ground
                .stations
                .iter()
                .map(|g| g.station.itrf_km())
                .collect(),
            planes: self.walker.planes as usize,
            per_plane: (self.walker.total / self.walker.planes) as usize,
        };
        Ok(ContactPlan::new(
            geometry,
            &self.rules,
            &contacts,
            self.duration_s,
        ))
    }
}
