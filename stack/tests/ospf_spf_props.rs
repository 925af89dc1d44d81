//! Property tests for OSPF SPF: random Router-LSA and Intra-Area-Prefix-LSA sets (one-way and
//! parallel links, several Router-LSAs per router, unknown neighbours, self-loops, NU prefixes,
//! equal-cost prefixes) against a plain Bellman-Ford over the two-way links (RFC 2328 §16.1,
//! RFC 5340 §4.8.1, §4.8.3).

use std::collections::{BTreeMap, BTreeSet};

use proptest::prelude::*;
use stack::net::Prefix;
use stack::ospf::packet::lsa::{
    IntraAreaPrefixLsa, Lsa, LsaBody, LsaHeader, LsaPrefix, LsaType, RouterFlags, RouterLink,
    RouterLinkType, RouterLsa,
};
use stack::ospf::packet::{Options, PrefixOptions};
use stack::ospf::spf::{AdvertisedLink, Graph, Tree};
use stack::ospf::RouterId;

/// Router IDs drawn for links go past the routers that have LSAs: those are unknown neighbours.
const UNKNOWN: u32 = 2;

/// One Router-LSA: (Link State ID, links as (neighbour, metric, Interface ID)).
type RouterSpec = (u32, Vec<(u32, u16, u32)>);
/// One Intra-Area-Prefix-LSA: (referenced router, prefixes as (pool index, metric, NU)).
type PrefixSpec = (u32, Vec<(u8, u16, bool)>);

#[derive(Debug, Clone)]
struct Area {
    routers: u32,
    root: u32,
    /// By router (1-based): its Router-LSAs (none: the router is unknown) and prefix LSAs.
    lsas: Vec<(Vec<RouterSpec>, Vec<PrefixSpec>)>,
}

fn area() -> impl Strategy<Value = Area> {
    (2u32..=12).prop_flat_map(|n| {
        // Dense and with small metrics, so that two-way links, ties and long paths are common.
        let link = (1..=n + UNKNOWN, 0u16..=4, 0u32..3);
        let lsa_links = prop::collection::vec(link, 0..2 * n as usize);
        // Link State IDs distinct per router; none at all leaves the router unknown.
        let router_lsas = prop_oneof![
            1 => Just(Vec::new()),
            6 => prop::collection::btree_map(0u32..4, lsa_links, 1..3)
                .prop_map(|m| m.into_iter().collect::<Vec<_>>()),
        ];
        // Mostly the router's own Router-LSA (0); sometimes another router's, to be ignored.
        let referenced = prop_oneof![4 => Just(0), 1 => 1..=n];
        let prefix = (0u8..4, 0u16..3, prop::bool::weighted(0.2));
        let prefix_lsa = (referenced, prop::collection::vec(prefix, 0..4));
        let per_router = (router_lsas, prop::collection::vec(prefix_lsa, 0..3));
        (
            Just(n),
            1..=n + 1,
            prop::collection::vec(per_router, n as usize),
        )
            .prop_map(|(routers, root, lsas)| Area {
                routers,
                root,
                lsas,
            })
    })
}

fn prefix(i: u8) -> Prefix {
    format!("2001:db8:{i}::/48").parse().expect("a prefix")
}

fn header(ls_type: LsaType, router: u32, id: u32) -> LsaHeader {
    LsaHeader {
        age: 1,
        ls_type,
        id,
        adv_router: RouterId(router),
        seq: 0x8000_0001,
        checksum: 0,
        length: 0,
    }
}

fn lsas(area: &Area) -> Vec<Lsa> {
    let mut out = Vec::new();
    for (r, (routers, prefixes)) in (1..).zip(&area.lsas) {
        for (id, links) in routers {
            let links = links
                .iter()
                .map(|&(to, metric, interface_id)| RouterLink {
                    kind: RouterLinkType::POINT_TO_POINT,
                    metric,
                    interface_id,
                    neighbor_interface_id: 0,
                    neighbor_router_id: RouterId(to),
                })
                .collect();
            out.push(Lsa {
                header: header(LsaType::ROUTER, r, *id),
                body: LsaBody::Router(RouterLsa {
                    flags: RouterFlags::default(),
                    options: Options::router(),
                    links,
                }),
            });
        }
        for (id, (referenced, list)) in (0..).zip(prefixes) {
            let referenced = if *referenced == 0 { r } else { *referenced };
            let prefixes = list
                .iter()
                .map(|&(i, metric, nu)| LsaPrefix {
                    value: metric,
                    options: PrefixOptions(if nu { PrefixOptions::NU } else { 0 }),
                    ..LsaPrefix::new(prefix(i))
                })
                .collect();
            out.push(Lsa {
                header: header(LsaType::INTRA_AREA_PREFIX, r, id),
                body: LsaBody::IntraAreaPrefix(IntraAreaPrefixLsa {
                    referenced_type: LsaType::ROUTER,
                    referenced_id: 0,
                    referenced_router: RouterId(referenced),
                    prefixes,
                }),
            });
        }
    }
    // The database's order is not the graph's: Graph::build sorts.
    out.reverse();
    out
}

/// The reference: two-way links with their lowest metric, and Bellman-Ford over them.
struct Reference {
    edges: BTreeMap<(u32, u32), u32>,
}

impl Reference {
    fn new(area: &Area) -> Self {
        let known: BTreeSet<u32> = (1..)
            .zip(&area.lsas)
            .filter(|(_, (routers, _))| !routers.is_empty())
            .map(|(r, _)| r)
            .collect();
        let mut advertised: BTreeMap<(u32, u32), u32> = BTreeMap::new();
        for (r, (routers, _)) in (1..).zip(&area.lsas) {
            for &(to, metric, _) in routers.iter().flat_map(|(_, links)| links) {
                if known.contains(&to) {
                    let m = advertised.entry((r, to)).or_insert(u32::MAX);
                    *m = (*m).min(u32::from(metric));
                }
            }
        }
        // RFC 2328 §16.1 (2)(b): both ends must advertise the link; each direction its own metric.
        let edges = advertised
            .iter()
            .filter(|((a, b), _)| advertised.contains_key(&(*b, *a)))
            .map(|(k, m)| (*k, *m))
            .collect();
        Self { edges }
    }

    /// Bellman-Ford from `root`, a known router: the reached routers and their distances.
    fn distances(&self, root: u32, routers: u32) -> BTreeMap<u32, u32> {
        let mut dist = BTreeMap::from([(root, 0)]);
        for _ in 0..=routers + UNKNOWN {
            for (&(a, b), &m) in &self.edges {
                if let Some(&d) = dist.get(&a) {
                    let e = dist.entry(b).or_insert(u32::MAX);
                    *e = (*e).min(d + m);
                }
            }
        }
        dist
    }
}

fn check(area: &Area) -> Result<(), TestCaseError> {
    let lsas = lsas(area);
    let graph = Graph::build(&lsas);
    let reference = Reference::new(area);
    let known = |r: u32| {
        r >= 1 && (r as usize) <= area.lsas.len() && !area.lsas[r as usize - 1].0.is_empty()
    };

    // Links and their metrics.
    let edges: Vec<((RouterId, RouterId), u32)> = reference
        .edges
        .iter()
        .map(|(&(a, b), &m)| ((RouterId(a), RouterId(b)), m))
        .collect();
    prop_assert_eq!(graph.edge_metrics(), edges.clone());
    // from_links takes its links in any order (here by descending Router ID, as `lsas` are).
    let links = lsas.iter().flat_map(AdvertisedLink::of);
    prop_assert_eq!(Graph::from_links(links).edge_metrics(), edges);

    // Distances.
    let root = RouterId(area.root);
    let tree = graph.shortest_paths(root);
    let expected = if known(area.root) {
        reference.distances(area.root, area.routers)
    } else {
        BTreeMap::new()
    };
    for r in 1..=area.routers + UNKNOWN {
        prop_assert_eq!(
            tree.distance(RouterId(r)),
            expected.get(&r).copied(),
            "router {}",
            r
        );
    }

    // First hops: a link of the root's own, on a shortest path to the router.
    for r in 1..=area.routers + UNKNOWN {
        let hop = tree.first_hop(RouterId(r));
        match expected.get(&r) {
            Some(&d) if r != area.root => {
                let hop = hop.ok_or_else(|| TestCaseError::fail(format!("no hop to {r}")))?;
                let n = hop.neighbor.0;
                prop_assert!(reference.edges.contains_key(&(area.root, n)));
                let from_n = reference.distances(n, area.routers);
                let on_path = area.lsas[area.root as usize - 1]
                    .0
                    .iter()
                    .flat_map(|(_, links)| links)
                    .any(|&(to, m, ifid)| {
                        to == n
                            && ifid == hop.interface_id
                            && from_n.get(&r).is_some_and(|&rest| u32::from(m) + rest == d)
                    });
                prop_assert!(on_path, "hop {:?} to {} is off the shortest paths", hop, r);
            }
            _ => prop_assert_eq!(hop, None, "router {}", r),
        }
    }

    check_routes(area, &lsas, &tree, &expected)
}

/// Prefix routes: cost = distance + prefix metric, the lowest cost and then the lowest
/// advertising router winning, NU prefixes and prefixes of other routers' Router-LSAs skipped
/// (RFC 5340 §4.8.3, §A.4.1.1).
fn check_routes(
    area: &Area,
    lsas: &[Lsa],
    tree: &Tree,
    dist: &BTreeMap<u32, u32>,
) -> Result<(), TestCaseError> {
    let mut best: BTreeMap<Prefix, (u32, u32)> = BTreeMap::new();
    for (r, (_, prefix_lsas)) in (1..).zip(&area.lsas) {
        let Some(&d) = dist.get(&r) else { continue };
        for (referenced, list) in prefix_lsas {
            if *referenced != 0 && *referenced != r {
                continue;
            }
            for &(i, metric, nu) in list {
                if nu {
                    continue;
                }
                let cand = (d + u32::from(metric), r);
                let e = best.entry(prefix(i)).or_insert(cand);
                *e = (*e).min(cand);
            }
        }
    }
    let routes = tree.prefix_routes(lsas);
    let got: Vec<(Prefix, (u32, u32))> = routes
        .iter()
        .map(|r| (r.prefix, (r.metric, r.router.0)))
        .collect();
    prop_assert_eq!(got, best.into_iter().collect::<Vec<_>>());
    for r in &routes {
        prop_assert_eq!(r.first_hop, tree.first_hop(r.router));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn spf_matches_bellman_ford(area in area()) {
        check(&area)?;
    }
}
