//! Spreads a contact plan's planned changes apart in time, so that the routers see each as a
//! single-link change and the ordered FIB can sequence it alone (RFC 6976 orders one change at a
//! time; two changes in flight at once can need opposite orders on the same routers).
//!
//! A planned change reaches the routing at its *effective* instant: a gain when the interface
//! comes up, a loss when its cost is raised (`predicted_lead` before the loss). The contact plan
//! knows every change, so it can announce a loss earlier than it happens (the link goes unused a
//! little longer) and a gain later (the link is used a little later) — never the other way. A
//! pass over these windows (earliest deadline first among the changes that fit at the current
//! instant, so not strictly EDF) keeps the effective instants `gap` apart, and
//! each router's Router-LSA originations (a gain's, a loss's raise and its removal)
//! `router_gap` apart: a router defers an origination that comes sooner than MinLSInterval after
//! its previous one (RFC 2328 §12.4 and App. B, which RFC 5340 keeps), which would move that change's
//! effective instant past the gap onto the next change.

use super::plan::{LinkKind, PlanLink};

/// Time a new adjacency takes to reach Full and originate after its interface comes up, seconds
/// (Hello, DD, LSR/LSU over a link of ≤ 20 ms: ~0.3 s seen; margin).
pub const ADJACENCY_S: f64 = 1.0;

/// How far a link's changes may move, seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// How much earlier a loss may be announced than it happens.
    pub early_s: f64,
    /// How much later a gain may be announced than it happens.
    pub late_s: f64,
}

/// How the changes may move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// The routers' `predicted_lead`, seconds (a loss takes effect this long before it is
    /// announced for).
    pub lead_s: f64,
    /// The least time between two effective instants, seconds.
    pub gap_s: f64,
    /// The least time between two Router-LSA originations of one router, seconds: its
    /// MinLSInterval plus [`ADJACENCY_S`].
    pub router_gap_s: f64,
    /// For inter-satellite links (an ISL's loss never parts the network: the rings stay).
    pub isl: Window,
    /// For ground links: a station's next contact must still be routed before its last one's
    /// loss takes effect (the make-before-break overlap less `lead_s` must exceed
    /// `early_s + late_s + gap_s`).
    pub ground: Window,
}

impl Spread {
    /// When, after its effective instant, a change makes its ends originate: a gain once, a loss
    /// at the raise and at the removal `lead_s` later.
    fn originations(&self, up: bool) -> impl Iterator<Item = f64> + Clone {
        [0.0, self.lead_s].into_iter().take(if up { 1 } else { 2 })
    }
}

/// A change to place: its window on the effective instant, its link and index.
#[derive(Debug, Clone, Copy)]
struct Pending {
    start: f64,
    end: f64,
    link: usize,
    change: usize,
}

/// Per link of a contact plan, per change, the instant to announce it for (seconds into the
/// plan), and how many changes could not be kept `gap_s` from the previous one and
/// `router_gap_s` from their ends' other originations within their window (those are announced
/// at once, or at their window's end).
pub fn announce_at(links: &[PlanLink], s: Spread) -> (Vec<Vec<f64>>, usize) {
    // A loss's window stays after the link's previous change, however late that was announced.
    let mut events: Vec<Pending> = Vec::new();
    for (l, link) in links.iter().enumerate() {
        let w = match link.kind {
            LinkKind::Ground => s.ground,
            LinkKind::InPlane | LinkKind::CrossPlane => s.isl,
        };
        for (i, c) in link.changes.iter().enumerate() {
            let (start, end) = if c.up {
                (c.at_s, c.at_s + w.late_s)
            } else {
                let after = i.checked_sub(1).map_or(f64::NEG_INFINITY, |p| {
                    link.changes[p].at_s + w.late_s + s.gap_s
                });
                let effective = c.at_s - s.lead_s;
                ((effective - w.early_s).max(after).min(effective), effective)
            };
            events.push(Pending {
                start,
                end,
                link: l,
                change: i,
            });
        }
    }
    events.sort_by(|a, b| a.start.total_cmp(&b.start));
    let nodes = links.iter().map(|l| l.a.max(l.b) + 1).max().unwrap_or(0);
    // Per node, the originations placed so far: (instant, owner).
    let mut originating: Vec<Vec<(f64, usize)>> = vec![Vec::new(); nodes];
    // (Time only moves on: what lies `router_gap_s` before `t` can no longer be in the way.)
    let reserve = |originating: &mut Vec<Vec<(f64, usize)>>, k: usize, x: f64, t: f64| {
        let e = events[k];
        let link = &links[e.link];
        for n in [link.a, link.b] {
            originating[n].retain(|&(r, _)| r > t - s.router_gap_s);
            for o in s.originations(link.changes[e.change].up) {
                originating[n].push((x + o, k));
            }
        }
    };
    // A change that cannot move (a ground loss) holds its instants from the start, so that
    // movable ones keep clear of them.
    for (k, e) in events.iter().enumerate() {
        if e.start == e.end {
            reserve(&mut originating, k, e.end, f64::NEG_INFINITY);
        }
    }
    let mut at: Vec<Vec<f64>> = links
        .iter()
        .map(|l| l.changes.iter().map(|c| c.at_s).collect())
        .collect();
    let mut missed = 0;
    let mut ready: Vec<usize> = Vec::new();
    let mut next = 0;
    let mut t = f64::NEG_INFINITY;
    while next < events.len() || !ready.is_empty() {
        if ready.is_empty() {
            t = t.max(events[next].start);
        }
        while next < events.len() && events[next].start <= t {
            ready.push(next);
            next += 1;
        }
        ready.sort_by(|&a, &b| events[a].end.total_cmp(&events[b].end));
        // Earliest deadline first among the changes that fit now; one whose window is over goes
        // at once; else time moves on to the first instant one fits (or a new window opens).
        let fits: Vec<Option<f64>> = ready
            .iter()
            .map(|&k| earliest(links, &events, &originating, s, k, t))
            .collect();
        let now = fits.iter().position(|&x| x == Some(t));
        let over = fits.iter().position(|x| x.is_none());
        let Some(r) = now.or(over) else {
            let first = fits.iter().flatten().fold(f64::INFINITY, |a, &b| a.min(b));
            t = events.get(next).map_or(first, |e| first.min(e.start));
            continue;
        };
        let k = ready.remove(r);
        let e = events[k];
        missed += usize::from(now.is_none());
        let x = t.min(e.end);
        if e.start != e.end {
            reserve(&mut originating, k, x, t);
        }
        let change = &links[e.link].changes[e.change];
        at[e.link][e.change] = x + if change.up { 0.0 } else { s.lead_s };
        t += s.gap_s;
    }
    (at, missed)
}

/// The first effective instant from `t` within change `k`'s window at which its ends'
/// originations keep `router_gap_s` from their others, if any.
fn earliest(
    links: &[PlanLink],
    events: &[Pending],
    originating: &[Vec<(f64, usize)>],
    s: Spread,
    k: usize,
    t: f64,
) -> Option<f64> {
    let e = events[k];
    let link = &links[e.link];
    let offsets = s.originations(link.changes[e.change].up);
    let others = || {
        [link.a, link.b]
            .into_iter()
            .flat_map(|n| originating[n].iter())
            .filter(move |&&(_, owner)| owner != k)
            .map(|&(o, _)| o)
    };
    let clear = |x: f64| {
        offsets
            .clone()
            .all(|o| others().all(|r| (x + o - r).abs() >= s.router_gap_s - 1e-9))
    };
    // The earliest clear instant is `t` or where an origination leaves another's neighbourhood.
    let mut candidates: Vec<f64> = others()
        .flat_map(|r| offsets.clone().map(move |o| r + s.router_gap_s - o))
        .filter(|&x| x > t)
        .collect();
    candidates.push(t);
    candidates.sort_by(f64::total_cmp);
    candidates
        .into_iter()
        .filter(|&x| x <= e.end)
        .find(|&x| clear(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ospf::plan::Change;

    fn link(a: usize, b: usize, kind: LinkKind, changes: &[(f64, bool)]) -> PlanLink {
        PlanLink {
            a,
            b,
            kind,
            up_at_start: !changes[0].1,
            changes: changes
                .iter()
                .map(|&(at_s, up)| Change { at_s, up })
                .collect(),
        }
    }

    const S: Spread = Spread {
        lead_s: 15.0,
        gap_s: 3.0,
        router_gap_s: 6.0,
        isl: Window {
            early_s: 30.0,
            late_s: 10.0,
        },
        ground: Window {
            early_s: 0.0,
            late_s: 5.0,
        },
    };

    /// Every change within its window, the effective instants `gap_s` apart and each router's
    /// originations `router_gap_s` apart.
    fn check(links: &[PlanLink], at: &[Vec<f64>]) {
        let mut effective: Vec<f64> = Vec::new();
        let mut originating: Vec<Vec<f64>> = vec![Vec::new(); 16];
        for (link, at) in links.iter().zip(at) {
            let w = match link.kind {
                LinkKind::Ground => S.ground,
                _ => S.isl,
            };
            for (c, &a) in link.changes.iter().zip(at) {
                let e = if c.up {
                    assert!(
                        a >= c.at_s && a <= c.at_s + w.late_s,
                        "gain {a} for {}",
                        c.at_s
                    );
                    a
                } else {
                    assert!(
                        a <= c.at_s && a >= c.at_s - w.early_s,
                        "loss {a} for {}",
                        c.at_s
                    );
                    a - S.lead_s
                };
                effective.push(e);
                for o in S.originations(c.up) {
                    originating[link.a].push(e + o);
                    originating[link.b].push(e + o);
                }
            }
        }
        effective.sort_by(f64::total_cmp);
        assert!(
            effective.windows(2).all(|w| w[1] - w[0] >= S.gap_s - 1e-9),
            "{effective:?}"
        );
        for (n, o) in originating.iter_mut().enumerate() {
            o.sort_by(f64::total_cmp);
            assert!(
                o.windows(2).all(|w| w[1] - w[0] >= S.router_gap_s - 1e-9),
                "router {n}: {o:?}"
            );
        }
    }

    #[test]
    fn a_re_pairing_and_crowded_changes_take_effect_apart() {
        // A cross-plane re-pairing (node 0 leaves 1 for 2 at the same instant, the loss's raise
        // 15 s before), a raise falling on that gain, and a second loss at the same instant.
        let isl = LinkKind::CrossPlane;
        let links = [
            link(0, 1, isl, &[(100.0, false)]),
            link(0, 2, isl, &[(100.0, true), (400.0, false)]),
            link(3, 4, isl, &[(115.0, false)]),
            link(5, 6, isl, &[(115.0, false)]),
        ];
        let (at, crowded) = announce_at(&links, S);
        assert_eq!(crowded, 0);
        check(&links, &at);
    }

    #[test]
    fn a_gain_soon_after_a_removal_at_its_station_waits_for_min_ls_interval() {
        // The 2-hour run's event at 4,004 s: station 10 drops satellite 0 (fixed: a ground loss
        // never moves), 3.2 s later gains satellite 1, and a cross-plane link 2–3 comes up at
        // the same instant. Gained at once, the station's origination was deferred by
        // MinLSInterval onto the cross-plane gain's turn.
        let links = [
            link(0, 10, LinkKind::Ground, &[(100.0, false)]),
            link(1, 10, LinkKind::Ground, &[(103.2, true)]),
            link(2, 3, LinkKind::CrossPlane, &[(103.2, true)]),
        ];
        let (at, crowded) = announce_at(&links, S);
        assert_eq!(crowded, 0);
        assert_eq!(at[0], [100.0]);
        assert!(at[1][0] >= 100.0 + S.router_gap_s, "{at:?}");
        check(&links, &at);
    }

    #[test]
    fn more_changes_than_the_windows_hold_are_counted() {
        let links: Vec<PlanLink> = (0..20)
            .map(|i| link(2 * i, 2 * i + 1, LinkKind::CrossPlane, &[(100.0, true)]))
            .collect();
        let (at, crowded) = announce_at(&links, S);
        // A 10 s window holds 4 gains 3 s apart; the rest go in at its end.
        assert_eq!(crowded, 16);
        assert!(at.iter().all(|a| a[0] >= 100.0 && a[0] <= 110.0));
    }
}
