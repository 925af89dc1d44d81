//! The shortest-path tree (RFC 5340 §4.8, RFC 2328 §16.1): Dijkstra over the area's routers, using
//! only links that both ends advertise, then the intra-area prefixes of every reachable router
//! (RFC 5340 §4.8.3) as routes for the `net` forwarding table.
//!
//! Only point-to-point links are graph edges: the instance runs no broadcast networks, so Network-LSAs
//! (transit vertices) are decoded but not used. Equal-cost paths are not kept: the first found wins
//! (vertices are ordered by Router ID, so the choice is deterministic).
//!
//! Routers are indexed by their place among the ascending Router IDs and links are kept in one flat
//! array (compressed adjacency), so a run allocates a handful of vectors whatever the area's size.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::packet::lsa::{Lsa, LsaBody, LsaType, RouterLinkType};
use super::packet::PrefixOptions;
use super::RouterId;
use crate::net::Prefix;

/// Distance of an unreachable vertex.
pub const UNREACHABLE: u32 = u32::MAX;

/// What a Router-LSA says for the graph: that its router exists (`link: None`) and each of its
/// point-to-point links (neighbour, metric, our Interface ID).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AdvertisedLink {
    /// The Advertising Router.
    pub router: RouterId,
    /// A link of it, or `None` for the router itself.
    pub link: Option<(RouterId, u16, u32)>,
}

impl AdvertisedLink {
    /// The router of a Router-LSA, then its point-to-point links (nothing for other LSAs).
    pub fn of(lsa: &Lsa) -> impl Iterator<Item = Self> + '_ {
        let router = lsa.header.adv_router;
        let links = match &lsa.body {
            LsaBody::Router(body) => Some(body.links.iter()),
            _ => None,
        };
        let own = links.is_some().then_some(Self { router, link: None });
        own.into_iter().chain(
            links
                .into_iter()
                .flatten()
                .filter(|l| l.kind == RouterLinkType::POINT_TO_POINT)
                .map(move |l| Self {
                    router,
                    link: Some((l.neighbor_router_id, l.metric, l.interface_id)),
                }),
        )
    }
}

/// A prefix as an Intra-Area-Prefix-LSA referencing its router's Router-LSA advertises it, NU
/// prefixes left out (RFC 5340 §4.8.3, §A.4.1.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AdvertisedPrefix {
    /// The Advertising Router.
    pub router: RouterId,
    /// The prefix.
    pub prefix: Prefix,
    /// Its metric.
    pub metric: u16,
}

impl AdvertisedPrefix {
    /// The prefixes of an Intra-Area-Prefix-LSA that references a Router-LSA (nothing for others).
    pub fn of(lsa: &Lsa) -> impl Iterator<Item = Self> + '_ {
        let router = lsa.header.adv_router;
        let prefixes = match &lsa.body {
            LsaBody::IntraAreaPrefix(body)
                if body.referenced_type == LsaType::ROUTER && body.referenced_router == router =>
            {
                Some(body.prefixes.iter())
            }
            _ => None,
        };
        prefixes
            .into_iter()
            .flatten()
            .filter(|p| !p.options.has(PrefixOptions::NU))
            .map(move |p| Self {
                router,
                prefix: p.prefix,
                metric: p.value,
            })
    }
}

/// Every directed two-way link as ((from, to), its lowest metric), ascending by (from, to).
pub type EdgeMetrics = Vec<((RouterId, RouterId), u32)>;

#[derive(Debug, Clone, Copy)]
struct Edge {
    to: usize,
    metric: u32,
    interface_id: u32,
}

/// The area graph: routers and the two-way point-to-point links between them.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    /// Router IDs, ascending: a router's index is its place here.
    ids: Vec<RouterId>,
    /// Router `u`'s links are `edges[start[u]..start[u + 1]]`.
    start: Vec<usize>,
    edges: Vec<Edge>,
}

impl Graph {
    /// The graph described by the Router-LSAs among `lsas` (other types and MaxAge instances are for
    /// the caller to leave out or not; non-Router-LSAs are skipped here).
    pub fn build<'a>(lsas: impl IntoIterator<Item = &'a Lsa>) -> Self {
        let mut routers: Vec<&Lsa> = lsas
            .into_iter()
            .filter(|l| matches!(l.body, LsaBody::Router(_)))
            .collect();
        routers.sort_by_key(|l| (l.header.adv_router, l.header.id));
        Self::from_links(routers.into_iter().flat_map(AdvertisedLink::of))
    }

    /// The graph of `links` (in any order; of one router's links, the earlier ones win ties, so
    /// give each router's Router-LSAs by ascending Link State ID as [`Graph::build`] does).
    pub fn from_links(links: impl IntoIterator<Item = AdvertisedLink>) -> Self {
        // RFC 5340 §4.4.3.2: a router may split its links over several Router-LSAs; they are merged.
        let mut links: Vec<AdvertisedLink> = links.into_iter().collect();
        // Stable, and linear on the already grouped input the database gives.
        links.sort_by_key(|l| l.router);
        let mut ids: Vec<RouterId> = links.iter().map(|l| l.router).collect();
        ids.dedup();
        let mut start = Vec::with_capacity(ids.len() + 1);
        let mut edges = Vec::new();
        for l in &links {
            let Some((neighbor, metric, interface_id)) = l.link else {
                continue;
            };
            let (Ok(from), Ok(to)) = (ids.binary_search(&l.router), ids.binary_search(&neighbor))
            else {
                continue;
            };
            while start.len() <= from {
                start.push(edges.len());
            }
            edges.push(Edge {
                to,
                metric: u32::from(metric),
                interface_id,
            });
        }
        start.resize(ids.len() + 1, edges.len());
        let mut graph = Graph { ids, start, edges };
        graph.keep_two_way();
        graph
    }

    /// `new` with the directed links `from_old` picks as they are in `old` (present or not, with
    /// `old`'s metric and interface): the topology between two SPF runs' graphs with only some of
    /// the changes applied.
    pub fn blend(
        old: &Graph,
        new: &Graph,
        from_old: impl Fn((RouterId, RouterId)) -> bool,
    ) -> Graph {
        let mut links = Vec::with_capacity(new.edges.len() + new.ids.len());
        for (g, old) in [(new, false), (old, true)] {
            for (u, &router) in g.ids.iter().enumerate() {
                links.push(AdvertisedLink { router, link: None });
                for e in g.links(u) {
                    let to = g.ids[e.to];
                    if from_old((router, to)) == old {
                        let metric = u16::try_from(e.metric).unwrap_or(u16::MAX);
                        links.push(AdvertisedLink {
                            router,
                            link: Some((to, metric, e.interface_id)),
                        });
                    }
                }
            }
        }
        Self::from_links(links)
    }

    /// The same routers with every link turned around (`to` is then the advertising router and
    /// the metric its side's); of the links into a router, those from lower indices come first.
    /// Linear in the links (counting sort).
    fn transposed(&self) -> Graph {
        let n = self.ids.len();
        let mut start = vec![0; n + 1];
        for e in &self.edges {
            start[e.to + 1] += 1;
        }
        for v in 0..n {
            start[v + 1] += start[v];
        }
        let mut next = start.clone();
        let mut edges = vec![
            Edge {
                to: 0,
                metric: 0,
                interface_id: 0,
            };
            self.edges.len()
        ];
        for u in 0..n {
            for e in self.links(u) {
                edges[next[e.to]] = Edge { to: u, ..*e };
                next[e.to] += 1;
            }
        }
        Graph {
            ids: self.ids.clone(),
            start,
            edges,
        }
    }

    /// RFC 2328 §16.1 (2)(b): a link counts only if the far end links back.
    fn keep_two_way(&mut self) {
        let into = self.transposed();
        // `linked_back[v] == u` while router u is visited: v has a link to u.
        let mut linked_back = vec![usize::MAX; self.ids.len()];
        let mut keep = Vec::with_capacity(self.edges.len());
        for u in 0..self.ids.len() {
            for e in into.links(u) {
                linked_back[e.to] = u;
            }
            keep.extend(self.links(u).iter().map(|e| linked_back[e.to] == u));
        }
        let mut kept = 0;
        for u in 0..self.ids.len() {
            let (from, to) = (self.start[u], self.start[u + 1]);
            self.start[u] = kept;
            kept += keep[from..to].iter().filter(|&&k| k).count();
        }
        if let Some(end) = self.start.last_mut() {
            *end = kept;
        }
        let mut keep = keep.into_iter();
        self.edges.retain(|_| keep.next().unwrap_or(false));
    }

    fn links(&self, u: usize) -> &[Edge] {
        self.start
            .get(u..u + 2)
            .and_then(|s| self.edges.get(s[0]..s[1]))
            .unwrap_or(&[])
    }

    /// Number of routers.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the graph has no router.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The index of router `id`.
    pub(crate) fn position(&self, id: RouterId) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// The links leaving router `u` (by index) with their metrics.
    pub(crate) fn out_edges(&self, u: usize) -> impl Iterator<Item = (usize, u32)> + '_ {
        self.links(u).iter().map(|e| (e.to, e.metric))
    }

    /// Every directed two-way link with its lowest metric.
    pub fn edge_metrics(&self) -> EdgeMetrics {
        let mut out = Vec::with_capacity(self.edges.len());
        for (u, &from) in self.ids.iter().enumerate() {
            let first = out.len();
            out.extend(
                self.links(u)
                    .iter()
                    .map(|e| ((from, self.ids[e.to]), e.metric)),
            );
            out[first..].sort_unstable();
        }
        // Sorted by (link, metric): the first of each link has its lowest metric.
        out.dedup_by_key(|(link, _)| *link);
        out
    }

    /// The distance from every router (by index) to `root`: Dijkstra over the reversed links
    /// (the reverse shortest-path tree of RFC 6976 §5.1).
    pub(crate) fn distances_to(&self, root: usize) -> Vec<u32> {
        let n = self.ids.len();
        if root >= n {
            return vec![UNREACHABLE; n];
        }
        self.transposed().dijkstra(root).0
    }

    /// Dijkstra from `root` (RFC 2328 §16.1).
    pub fn shortest_paths(&self, root: RouterId) -> Tree {
        let Some(start) = self.position(root) else {
            return Tree::default();
        };
        let (dist, hop) = self.dijkstra(start);
        Tree {
            ids: self.ids.clone(),
            dist,
            hop,
        }
    }

    /// The distance and first hop of every router (by index) from `start`, a valid index.
    fn dijkstra(&self, start: usize) -> (Vec<u32>, Vec<Option<FirstHop>>) {
        let n = self.ids.len();
        let mut dist = vec![UNREACHABLE; n];
        let mut hop: Vec<Option<FirstHop>> = vec![None; n];
        let mut done = vec![false; n];
        let mut heap = BinaryHeap::with_capacity(n);
        dist[start] = 0;
        heap.push(Reverse((0u32, start)));
        // Indices ascend with Router IDs, so ties pop by Router ID.
        while let Some(Reverse((d, u))) = heap.pop() {
            if done[u] {
                continue;
            }
            done[u] = true;
            for e in self.links(u) {
                let nd = d.saturating_add(e.metric);
                if nd < dist[e.to] {
                    dist[e.to] = nd;
                    hop[e.to] = if u == start {
                        Some(FirstHop {
                            interface_id: e.interface_id,
                            neighbor: self.ids[e.to],
                        })
                    } else {
                        hop[u]
                    };
                    heap.push(Reverse((nd, e.to)));
                }
            }
        }
        (dist, hop)
    }
}

/// Where the path to a router leaves the root: our interface and the neighbour on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FirstHop {
    /// Our Interface ID.
    pub interface_id: u32,
    /// The neighbour's Router ID.
    pub neighbor: RouterId,
}

/// The shortest-path tree.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tree {
    /// The graph's Router IDs, ascending.
    ids: Vec<RouterId>,
    /// By router index: the distance ([`UNREACHABLE`] if none) and the first hop.
    dist: Vec<u32>,
    hop: Vec<Option<FirstHop>>,
}

/// A prefix reachable through the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PrefixRoute {
    /// The prefix.
    pub prefix: Prefix,
    /// Total cost.
    pub metric: u32,
    /// The router advertising it.
    pub router: RouterId,
    /// First hop towards it (`None` for the root's own prefixes).
    pub first_hop: Option<FirstHop>,
}

impl Tree {
    fn reached(&self, router: RouterId) -> Option<usize> {
        let at = self.ids.binary_search(&router).ok()?;
        (self.dist[at] != UNREACHABLE).then_some(at)
    }

    /// The distance to `router` (0 for the root), `None` when it is unreachable.
    pub fn distance(&self, router: RouterId) -> Option<u32> {
        self.reached(router).map(|at| self.dist[at])
    }

    /// Every reachable router with its distance, ascending by Router ID.
    pub fn distances(&self) -> impl Iterator<Item = (RouterId, u32)> + '_ {
        self.ids
            .iter()
            .zip(&self.dist)
            .filter(|(_, &d)| d != UNREACHABLE)
            .map(|(&id, &d)| (id, d))
    }

    /// The first hop towards `router` (`None` for the root and unreachable routers).
    pub fn first_hop(&self, router: RouterId) -> Option<FirstHop> {
        self.reached(router).and_then(|at| self.hop[at])
    }

    /// The best route to each prefix advertised in the Intra-Area-Prefix-LSAs among `lsas` that
    /// reference a reachable router's Router-LSA (RFC 5340 §4.8.3); NU prefixes are skipped
    /// (§A.4.1.1). Ties go to the lower advertising Router ID. Ascending by prefix.
    pub fn prefix_routes<'a>(&self, lsas: impl IntoIterator<Item = &'a Lsa>) -> Vec<PrefixRoute> {
        self.routes(lsas.into_iter().flat_map(AdvertisedPrefix::of))
    }

    /// The best route to each of `prefixes` whose router is reachable, as
    /// [`Tree::prefix_routes`].
    pub fn routes(&self, prefixes: impl IntoIterator<Item = AdvertisedPrefix>) -> Vec<PrefixRoute> {
        let mut routes: Vec<PrefixRoute> = prefixes
            .into_iter()
            .filter_map(|p| {
                let at = self.reached(p.router)?;
                Some(PrefixRoute {
                    prefix: p.prefix,
                    metric: self.dist[at].saturating_add(u32::from(p.metric)),
                    router: p.router,
                    first_hop: self.hop[at],
                })
            })
            .collect();
        // Best first within each prefix; the sort is stable, so of equals (the same router, hence
        // the same route) the first seen stays.
        routes.sort_by_key(|r| (r.prefix, r.metric, r.router));
        routes.dedup_by_key(|r| r.prefix);
        routes
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        /// The reverse tree agrees with every router's own tree, on asymmetric, parallel and
        /// one-way links.
        #[test]
        fn distances_to_match_each_routers_own_tree(
            links in prop::collection::vec((1u32..=6, 1u32..=7, 0u16..8), 0..30),
        ) {
            let graph = Graph::from_links(links.iter().flat_map(|&(from, to, metric)| {
                [
                    AdvertisedLink { router: RouterId(from), link: None },
                    AdvertisedLink { router: RouterId(from), link: Some((RouterId(to), metric, 0)) },
                ]
            }));
            for root in 0..graph.len() {
                let to_root = graph.distances_to(root);
                for (u, &d) in to_root.iter().enumerate() {
                    let tree = graph.shortest_paths(graph.ids[u]);
                    prop_assert_eq!(tree.distance(graph.ids[root]).unwrap_or(UNREACHABLE), d);
                }
            }
            prop_assert!(graph.distances_to(graph.len()).iter().all(|&d| d == UNREACHABLE));
        }

        /// A blend takes each directed link from the graph the predicate says (all from `new`,
        /// all from `old`, or direction by direction) and keeps it when its reverse is there too.
        #[test]
        fn a_blend_takes_each_link_from_its_side(
            old in prop::collection::vec((1u32..=6, 1u32..=6, 0u16..8, 0u16..8), 0..20),
            new in prop::collection::vec((1u32..=6, 1u32..=6, 0u16..8, 0u16..8), 0..20),
            salt in 0u32..4,
        ) {
            let graph = |links: &[(u32, u32, u16, u16)]| {
                Graph::from_links(links.iter().flat_map(|&(a, b, ab, ba)| {
                    [(a, b, ab), (b, a, ba)].map(|(from, to, metric)| AdvertisedLink {
                        router: RouterId(from),
                        link: Some((RouterId(to), metric, 0)),
                    })
                }))
            };
            let (old, new) = (graph(&old), graph(&new));
            prop_assert_eq!(Graph::blend(&old, &new, |_| false).edge_metrics(), new.edge_metrics());
            prop_assert_eq!(Graph::blend(&old, &new, |_| true).edge_metrics(), old.edge_metrics());
            let pick = |(a, b): (RouterId, RouterId)| (a.0 * 3 + b.0 + salt) % 2 == 1;
            let mut taken: EdgeMetrics = old.edge_metrics().into_iter().filter(|e| pick(e.0)).collect();
            taken.extend(new.edge_metrics().into_iter().filter(|e| !pick(e.0)));
            let has = |d: (RouterId, RouterId)| taken.iter().any(|e| e.0 == d);
            let mut expected: EdgeMetrics =
                taken.iter().copied().filter(|&((a, b), _)| has((b, a))).collect();
            expected.sort_unstable();
            prop_assert_eq!(Graph::blend(&old, &new, pick).edge_metrics(), expected);
        }
    }
}
