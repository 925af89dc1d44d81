//! The OSPFv3 constellation simulator on a small Walker (3 planes × 10, one station, same code
//! path as the reference mission): plain OSPF loses probes across predicted hand-overs and the
//! contact plan (make-before-break, ordered FIB) loses none; the routers converge to one database and forward
//! without loops whenever the topology has been quiet for a while; a reroute is timed from the
//! failure's detection on.

use gsd::orbit::frames::TemeToItrf;
use gsd::orbit::walker::Walker;
use gsd::orbit::{EarthOrientation, Propagator, Station, UtcTime};
use std::time::Duration;

use gsd::sim::ospf::{reroute_times, run, LinkKind, Mode, Network, Scenario};

/// Convergence allowance after the last link change: MinLSInterval (5 s), LONG_SPF_DELAY and the
/// oFIB ranks (< 4 s) and flooding, with margin.
const QUIET_S: f64 = 30.0;

fn scenario() -> Scenario {
    let from = UtcTime::parse_rfc3339("2025-06-01T00:00:00Z").unwrap();
    let mut walker = Walker::new(72.0, 30, 3, 1, 542.0, from);
    // (The window ends before the first LSRefreshTime, 30 min, whose floods are not link changes.)
    // Three planes 40° apart, as adjacent planes of the reference constellation are.
    walker.raan_spread_deg = 120.0;
    // The station lies under satellite 0's track 5 minutes in, so that consecutive satellites of
    // plane 0 pass over it in the window (hand-overs between them).
    let t = from.add_seconds(300.0);
    let sat = Propagator::new(&walker.generate().unwrap()[0]).unwrap();
    let p = TemeToItrf::at(t, &EarthOrientation::default())
        .apply(&sat.state_at(t).unwrap())
        .position_km;
    let (lat, lon) = (
        (p[2] / p.iter().map(|x| x * x).sum::<f64>().sqrt())
            .asin()
            .to_degrees(),
        p[1].atan2(p[0]).to_degrees(),
    );
    let station = Station::parse(&format!("below:{lat}:{lon}:0")).unwrap();
    let mut s = Scenario::new(walker, vec![station], 120.0 + 1500.0, vec![(0, 0), (15, 0)]);
    s.warmup_s = 120.0;
    s
}

#[test]
fn contact_plan_loses_nothing_plain_ospf_does_and_routing_converges() {
    let scenario = scenario();
    let plan = scenario.contact_plan().unwrap();
    assert!(plan.changes() > 0, "the window holds link changes");
    let ground = plan.links.iter().filter(|l| l.kind == LinkKind::Ground);
    assert!(
        ground.map(|l| l.changes.len()).sum::<usize>() >= 2,
        "no ground hand-over"
    );
    let mut quiet_checks = 0;
    let aware = run(
        &plan,
        &scenario,
        Mode::ContactPlan,
        10.0,
        |net: &Network| {
            let quiet = plan
                .last_change_before(net.now_s())
                .is_none_or(|t| net.now_s() - t >= QUIET_S);
            if quiet {
                quiet_checks += 1;
                assert!(net.same_lsdb(), "databases differ at {} s", net.now_s());
                assert_eq!(
                    net.broken_pairs(),
                    0,
                    "forwarding broken at {} s",
                    net.now_s()
                );
            }
        },
    );
    assert!(quiet_checks > 0, "no quiet instant to check convergence at");
    assert_eq!(aware.stalls, 0);
    let plain = run(&plan, &scenario, Mode::LinkLayer, 60.0, |_| {});
    eprintln!(
        "changes {}, aware lost {} (outage {}) of {} ({:?}), plain lost {} ({:?})",
        plan.changes(),
        aware.lost(),
        aware.outage(),
        aware.sent(),
        aware.flows,
        plain.lost(),
        plain.flows
    );
    // Issue 7: no probe lost across a predicted hand-over (outages are counted apart).
    assert_eq!(aware.lost(), 0, "hand-over losses with the contact plan");
    assert!(
        plain.lost() > 0,
        "plain OSPF lost nothing: the scenario tests nothing"
    );
    // The bursts account for every hand-over loss, loops included, in time order.
    assert!(aware.bursts.is_empty());
    let in_bursts: u64 = plain.bursts.iter().map(|b| b.probes).sum();
    let loops: u64 = plain.bursts.iter().map(|b| b.loops).sum();
    assert_eq!(in_bursts, plain.lost());
    assert_eq!(
        loops,
        plain.flows.iter().map(|f| f.lost.hop_limit).sum::<u64>()
    );
    assert!(plain.bursts.windows(2).all(|w| w[0].to_s < w[1].from_s));
}

#[test]
fn a_reroute_counts_from_the_failures_detection() {
    let scenario = scenario();
    let plan = scenario.contact_plan().unwrap();
    let t = stack::ospf::Timers::default();
    let dead_after = t.dead_interval - t.hello_interval..=t.dead_interval;
    for (mode, detected, rerouted) in [
        // The link layer reports the cut at once; SPF back-off and flooding take well under 1 s.
        (
            Mode::LinkLayer,
            Duration::ZERO..=Duration::ZERO,
            Duration::ZERO..=Duration::from_secs(1),
        ),
        // RouterDeadInterval after the last Hello heard: 30–40 s after the cut, and the reroute
        // within a second of that.
        (
            Mode::HelloOnly,
            dead_after.clone(),
            *dead_after.start()..=*dead_after.end() + Duration::from_secs(1),
        ),
    ] {
        let reroutes = reroute_times(&plan, &scenario, mode, 2);
        assert!(!reroutes.is_empty(), "{mode:?}: no failure placed");
        for r in reroutes {
            let (Some(at), Some(time)) = (r.detected, r.time()) else {
                panic!("{mode:?}: not detected or not rerouted: {r:?}");
            };
            assert!(detected.contains(&at), "{mode:?}: {r:?}");
            assert!(rerouted.contains(&time), "{mode:?}: {r:?}");
            assert!(r.clear_at_end, "{mode:?}: {r:?}");
        }
    }
}
