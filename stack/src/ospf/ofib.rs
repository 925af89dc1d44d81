//! Ordered FIB installation for planned single-link changes (RFC 6976, oFIB): from its own
//! database each router finds which link changed and its rank, the order in which the routers
//! must install their new routes so that no packet loops meanwhile. Only the local FIB timing
//! changes: packets and LSAs stay standard OSPFv3.
//!
//! Bad news (a cost raised, e.g. the MaxLinkMetric raise before a predicted loss, or a link at
//! MaxLinkMetric removed): the routers whose old shortest path crossed the link update farthest
//! first, the link's near end last (RFC 6976 §5.1): rank = the height of the router in the reverse
//! shortest-path graph towards the link, on the old topology. Good news (a link added, a cost
//! lowered): the near end first, then outwards (RFC 6976 §5.2): rank = the depth in the same graph
//! on the new topology. Equal-cost alternatives are all followed (the height of a DAG, not of one
//! tree), so the order holds whichever tie each router picks.

use core::time::Duration;

use super::instance::MAX_LINK_METRIC;
use super::spf::{Graph, Tree, UNREACHABLE};
use super::RouterId;
use crate::time::Instant;

/// Which way a link changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum News {
    /// Cost raised or a MaxLinkMetric link removed: rank on the old topology, farthest first.
    Bad,
    /// Link added or cost lowered: rank on the new topology, nearest first.
    Good,
}

/// A planned change of one link, in one or both directions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkChange {
    /// Bad or good news.
    pub news: News,
    /// The directions (from, to) that changed.
    pub directions: Vec<(RouterId, RouterId)>,
}

/// The planned changes between two topologies (`Graph::edge_metrics`, ascending by link), one per
/// link, when each link's change is all bad news or all good news. The loss of a link still at its
/// normal cost is an unplanned failure: `None`, routes go in at once (RFC 6976 §4: oFIB is for
/// non-urgent changes). Several links may change in one SPF run when planned changes elsewhere fall
/// within one SPF back-off delay; another router may see them in separate runs, so each is ordered
/// on its own and each route waits for the changes its path crosses ([`destinations_across`];
/// RFC 6976 covers a single change; docs/ospf.md).
pub fn planned_changes(old: &[(Link, u32)], new: &[(Link, u32)]) -> Option<Vec<LinkChange>> {
    let mut changes: Vec<LinkChange> = Vec::new();
    let mut note = |(a, b): (RouterId, RouterId), news: News| {
        let same = |c: &&mut LinkChange| {
            c.directions
                .first()
                .is_some_and(|&d| d == (a, b) || d == (b, a))
        };
        match changes.iter_mut().find(same) {
            Some(c) if c.news != news => return false,
            Some(c) => c.directions.push((a, b)),
            None => changes.push(LinkChange {
                news,
                directions: vec![(a, b)],
            }),
        }
        true
    };
    let mut at = 0;
    for &(key, was) in old {
        let ok = match seek(new, &mut at, key) {
            None if was == u32::from(MAX_LINK_METRIC) => note(key, News::Bad),
            None => return None,
            Some(now) if now > was => note(key, News::Bad),
            Some(now) if now < was => note(key, News::Good),
            Some(_) => true,
        };
        if !ok {
            return None;
        }
    }
    let mut at = 0;
    for &(key, _) in new {
        if seek(old, &mut at, key).is_none() && !note(key, News::Good) {
            return None;
        }
    }
    Some(changes)
}

/// A directed link (from, to).
type Link = (RouterId, RouterId);

/// The metric of `key` in `list` (ascending by link), searching on from `at`; successive keys must
/// ascend, so that a whole list is walked once.
fn seek(list: &[(Link, u32)], at: &mut usize, key: Link) -> Option<u32> {
    while list.get(*at).is_some_and(|(k, _)| *k < key) {
        *at += 1;
    }
    list.get(*at).filter(|(k, _)| *k == key).map(|(_, m)| *m)
}

/// A router with distance `to_a` to `a` uses `a → b` (metric `ab`) when it has a shortest path
/// to `b` through it.
fn uses(to_a: u32, ab: u32, to_b: u32) -> bool {
    to_a != UNREACHABLE && to_a.saturating_add(ab) == to_b
}

/// The directions of `change` on `graph` that we use (our `tree` on it tells): positions of the
/// ends and the metric.
fn used_directions<'a>(
    graph: &'a Graph,
    tree: &'a Tree,
    change: &'a LinkChange,
) -> impl Iterator<Item = (RouterId, usize, RouterId, usize, u32)> + 'a {
    let from_me = |r| tree.distance(r).unwrap_or(UNREACHABLE);
    change.directions.iter().filter_map(move |&(a_id, b_id)| {
        let (a, b) = (graph.position(a_id)?, graph.position(b_id)?);
        let ab = graph
            .out_edges(a)
            .filter(|&(to, _)| to == b)
            .map(|(_, m)| m)
            .min()?;
        uses(from_me(a_id), ab, from_me(b_id)).then_some((a_id, a, b_id, b, ab))
    })
}

/// Our rank for `change` on `graph` (the old topology for bad news, the new for good news; `tree`
/// is our shortest-path tree on it), or `None` when none of our shortest paths crosses the changed
/// link (our routes do not change: no need to wait).
pub fn rank(graph: &Graph, tree: &Tree, change: &LinkChange, me: RouterId) -> Option<u32> {
    let me = graph.position(me)?;
    let (_, a, _, b, ab) = used_directions(graph, tree, change).next()?;
    let to_a = graph.distances_to(a);
    let to_b = graph.distances_to(b);
    let users: Vec<bool> = (0..to_a.len())
        .map(|r| uses(to_a[r], ab, to_b[r]))
        .collect();
    let mut order: Vec<usize> = (0..users.len()).filter(|&r| users[r]).collect();
    order.sort_by_key(|&r| to_a[r]);
    // The next hops of r towards a that are users too: r's parents in the reverse DAG.
    let (users, to_a) = (&users, &to_a);
    let parents = move |r: usize| {
        graph
            .out_edges(r)
            .filter(move |&(n, m)| users[n] && m.saturating_add(to_a[n]) == to_a[r])
            .map(|(n, _)| n)
    };
    let mut level = vec![0u32; users.len()];
    match change.news {
        News::Bad => {
            for &r in order.iter().rev().filter(|&&r| r != a) {
                for n in parents(r) {
                    level[n] = level[n].max(level[r] + 1);
                }
            }
        }
        News::Good => {
            for &r in order.iter().filter(|&&r| r != a) {
                level[r] = parents(r).map(|n| level[n] + 1).max().unwrap_or(0);
            }
        }
    }
    Some(level[me])
}

/// The routers some shortest path of ours to which crosses `change`'s link on `graph` (`tree`:
/// ours on it), ascending: the destinations whose routes the change moves. Each route waits for
/// the changes it crosses only, so two changes seen in one SPF run keep their own orders where
/// their users' destinations differ (RFC 6976 orders one change at a time; docs/ospf.md).
pub fn destinations_across(graph: &Graph, tree: &Tree, change: &LinkChange) -> Vec<RouterId> {
    let from_me = |r| tree.distance(r).unwrap_or(UNREACHABLE);
    let mut across: Vec<RouterId> = used_directions(graph, tree, change)
        .flat_map(|(a_id, _, b_id, _, ab)| {
            let via = from_me(a_id).saturating_add(ab);
            let from_b = graph.shortest_paths(b_id);
            from_b
                .distances()
                .filter(|&(x, d)| via.saturating_add(d) == from_me(x))
                .map(|(x, _)| x)
                .collect::<Vec<_>>()
        })
        .collect();
    across.sort_unstable();
    across.dedup();
    across
}

/// The order in which to install several planned changes seen in one SPF run (`learnt`: when
/// each one's last Router-LSA arrived): by arrival, as a router that saw them in separate runs
/// orders them; but a run of changes each arriving within `together` (INITIAL_SPF_DELAY) of the
/// one before may have arrived in another order elsewhere, and a router in QUIET saw them in
/// one SPF run: within such a run the lowest link goes first, an order every such router
/// agrees on.
pub fn sequence(
    changes: Vec<LinkChange>,
    learnt: &[Option<Instant>],
    together: Duration,
) -> Vec<LinkChange> {
    let mut keyed: Vec<(Option<Instant>, LinkChange)> =
        learnt.iter().copied().zip(changes).collect();
    keyed.sort_by_key(|(at, _)| *at);
    let (mut group, mut prev) = (0usize, None::<Instant>);
    let mut ordered = Vec::with_capacity(keyed.len());
    for (at, change) in keyed {
        let apart = prev
            .zip(at)
            .is_none_or(|(p, a)| a.saturating_duration_since(p) > together);
        if apart && !ordered.is_empty() {
            group += 1;
        }
        prev = at.or(prev);
        ordered.push((group, change.directions.iter().min().copied(), change));
    }
    ordered.sort_by_key(|(group, lowest, _)| (*group, *lowest));
    ordered.into_iter().map(|(_, _, c)| c).collect()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::ospf::packet::lsa::{
        Lsa, LsaBody, LsaHeader, LsaType, RouterFlags, RouterLink, RouterLinkType, RouterLsa,
    };
    use crate::ospf::packet::Options;

    /// Router-LSAs for `(a, b, cost a → b, cost b → a)` links.
    fn graph(links: &[(u32, u32, u16, u16)]) -> Graph {
        let mut bodies: BTreeMap<u32, Vec<RouterLink>> = BTreeMap::new();
        for (i, &(a, b, ab, ba)) in links.iter().enumerate() {
            for (from, to, metric) in [(a, b, ab), (b, a, ba)] {
                bodies.entry(from).or_default().push(RouterLink {
                    kind: RouterLinkType::POINT_TO_POINT,
                    metric,
                    interface_id: i as u32 + 1,
                    neighbor_interface_id: i as u32 + 1,
                    neighbor_router_id: RouterId(to),
                });
            }
        }
        let lsas: Vec<Lsa> = bodies
            .into_iter()
            .map(|(id, links)| Lsa {
                header: LsaHeader {
                    age: 0,
                    ls_type: LsaType::ROUTER,
                    id: 0,
                    adv_router: RouterId(id),
                    seq: 0,
                    checksum: 0,
                    length: 0,
                },
                body: LsaBody::Router(RouterLsa {
                    flags: RouterFlags::default(),
                    options: Options::router(),
                    links,
                }),
            })
            .collect();
        Graph::build(lsas.iter())
    }

    const MAX: u16 = MAX_LINK_METRIC;

    #[test]
    fn a_raised_link_is_bad_news_farthest_users_first() {
        let old = graph(&[
            (1, 2, 1, 1),
            (2, 3, 1, 1),
            (3, 4, 1, 1),
            (1, 5, 5, 5),
            (5, 4, 5, 5),
        ]);
        let new = graph(&[
            (1, 2, 1, 1),
            (2, 3, 1, 1),
            (3, 4, MAX, 1),
            (1, 5, 5, 5),
            (5, 4, 5, 5),
        ]);
        let [change] = &planned_changes(&old.edge_metrics(), &new.edge_metrics()).unwrap()[..]
        else {
            panic!("one link changed");
        };
        assert_eq!(change.news, News::Bad);
        assert_eq!(change.directions, vec![(RouterId(3), RouterId(4))]);
        // Users of 3 → 4: 3, 2, 1 (5 goes direct). 1 is farthest: first; 3 last.
        let ranks: Vec<_> = (1..=5)
            .map(|r| rank(&old, &old.shortest_paths(RouterId(r)), change, RouterId(r)))
            .collect();
        assert_eq!(ranks, vec![Some(0), Some(1), Some(2), None, None]);
        // Routes to 4 cross it, and 3's to 5 too (3-4-5 costs 6, 3-2-1-5 7); 5 does not use it.
        let across: Vec<_> = (1..=5)
            .map(|r| destinations_across(&old, &old.shortest_paths(RouterId(r)), change))
            .collect();
        let ids = |ids: &[u32]| ids.iter().map(|&r| RouterId(r)).collect::<Vec<_>>();
        assert_eq!(
            across,
            vec![ids(&[4]), ids(&[4]), ids(&[4, 5]), vec![], vec![]]
        );
    }

    #[test]
    fn a_new_link_is_good_news_nearest_first() {
        let old = graph(&[(1, 2, 1, 1), (2, 3, 1, 1), (1, 5, 5, 5), (5, 4, 5, 5)]);
        let new = graph(&[
            (1, 2, 1, 1),
            (2, 3, 1, 1),
            (3, 4, 1, 1),
            (1, 5, 5, 5),
            (5, 4, 5, 5),
        ]);
        let [change] = &planned_changes(&old.edge_metrics(), &new.edge_metrics()).unwrap()[..]
        else {
            panic!("one link changed");
        };
        assert_eq!(change.news, News::Good);
        assert_eq!(change.directions.len(), 2);
        let ranks: Vec<_> = (1..=5)
            .map(|r| rank(&new, &new.shortest_paths(RouterId(r)), change, RouterId(r)))
            .collect();
        // 3 → 4 is used by 3, 2, 1 (3 first); 4 → 3 by 4, then 5.
        assert_eq!(ranks, vec![Some(2), Some(1), Some(0), Some(0), Some(1)]);
    }

    #[test]
    fn changes_go_in_by_arrival_and_by_link_when_they_arrived_together() {
        let change = |a: u32, b: u32| LinkChange {
            news: News::Bad,
            directions: vec![(RouterId(b), RouterId(a)), (RouterId(a), RouterId(b))],
        };
        let at = |ms: u64| Some(Instant::from_millis(ms));
        let lowest = |order: Vec<LinkChange>| -> Vec<u32> {
            order.iter().map(|c| c.directions[1].0 .0).collect()
        };
        let changes = vec![change(7, 8), change(3, 4), change(5, 6), change(1, 2)];
        let gap = Duration::from_millis(50);
        // 3–4 and 7–8 within 50 ms of each other (the lower first), 1–2 later, 5–6 last.
        let order = sequence(changes, &[at(1_030), at(1_000), at(1_400), at(1_090)], gap);
        assert_eq!(lowest(order), vec![3, 7, 1, 5]);
    }

    #[test]
    fn failures_and_mixed_news_are_not_ordered_several_links_are_apart() {
        let old = graph(&[(1, 2, 1, 1), (2, 3, 1, 1), (3, 1, 4, 4)]);
        let lost = graph(&[(1, 2, 1, 1), (3, 1, 4, 4)]);
        assert_eq!(
            planned_changes(&old.edge_metrics(), &lost.edge_metrics()),
            None
        );
        let two = graph(&[(1, 2, 2, 1), (2, 3, 2, 1), (3, 1, 4, 4)]);
        let changes = planned_changes(&old.edge_metrics(), &two.edge_metrics()).unwrap();
        let directions: Vec<_> = changes
            .iter()
            .map(|c| (c.news, c.directions.clone()))
            .collect();
        assert_eq!(
            directions,
            vec![
                (News::Bad, vec![(RouterId(1), RouterId(2))]),
                (News::Bad, vec![(RouterId(2), RouterId(3))]),
            ]
        );
        let before = graph(&[(1, 2, 1, 3), (2, 3, 1, 1), (3, 1, 4, 4)]);
        let mixed = graph(&[(1, 2, 2, 1), (2, 3, 1, 1), (3, 1, 4, 4)]);
        assert_eq!(
            planned_changes(&before.edge_metrics(), &mixed.edge_metrics()),
            None
        );
        assert_eq!(
            planned_changes(&old.edge_metrics(), &old.edge_metrics()),
            Some(Vec::new())
        );
    }
}
