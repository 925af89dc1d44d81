//! SPF on the reference constellation: 189 satellites in a 72°:189/9/8 Walker grid (9 planes of 21),
//! four ISLs each (in-plane ahead/behind, cross-plane left/right; at the seam between the last and
//! the first plane the slot shifts by the phasing factor 8), plus 3 ground stations on two
//! satellites each. Measured: building the area graph from the Router-LSAs and running Dijkstra
//! (`Graph::build` + `shortest_paths`), the same plus the prefix routes, and as a baseline a plain
//! BinaryHeap Dijkstra over a prebuilt adjacency list of the same graph. Then the ordered FIB's
//! extra work for one planned change a router's routes cross (a station's in-plane link raised
//! to MaxLinkMetric both ways): finding the change, the router's rank and the destinations whose
//! routes cross it (`ofib::planned_changes`, `rank`, `destinations_across`).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hint::black_box;

use core::net::Ipv6Addr;

use criterion::{criterion_group, criterion_main, Criterion};
use stack::net::Prefix;
use stack::ospf::ofib;
use stack::ospf::packet::lsa::{
    IntraAreaPrefixLsa, Lsa, LsaBody, LsaHeader, LsaPrefix, LsaType, RouterFlags, RouterLink,
    RouterLinkType, RouterLsa,
};
use stack::ospf::packet::Options;
use stack::ospf::spf::Graph;
use stack::ospf::RouterId;

const PLANES: usize = 9;
const PER_PLANE: usize = 21;
const PHASING: usize = 8;
const STATIONS: usize = 3;

fn edges() -> (usize, Vec<(usize, usize, u16)>) {
    let sat = |p: usize, s: usize| p * PER_PLANE + s;
    let mut edges = Vec::new();
    for p in 0..PLANES {
        for s in 0..PER_PLANE {
            edges.push((sat(p, s), sat(p, (s + 1) % PER_PLANE), 10));
            let (q, t) = if p + 1 < PLANES {
                (p + 1, s)
            } else {
                (0, (s + PHASING) % PER_PLANE)
            };
            edges.push((sat(p, s), sat(q, t), 15));
        }
    }
    let n = PLANES * PER_PLANE;
    for g in 0..STATIONS {
        edges.push((n + g, sat(g * 3, 0), 20));
        edges.push((n + g, sat(g * 3 + 1, 0), 20));
    }
    (n + STATIONS, edges)
}

fn header(ls_type: LsaType, router: usize) -> LsaHeader {
    LsaHeader {
        age: 1,
        ls_type,
        id: 0,
        adv_router: RouterId(router as u32 + 1),
        seq: 0x8000_0001,
        checksum: 0,
        length: 0,
    }
}

fn lsas(n: usize, edges: &[(usize, usize, u16)]) -> Vec<Lsa> {
    let mut links: Vec<Vec<RouterLink>> = vec![Vec::new(); n];
    for &(a, b, cost) in edges {
        for (x, y) in [(a, b), (b, a)] {
            let id = links[x].len() as u32 + 1;
            links[x].push(RouterLink {
                kind: RouterLinkType::POINT_TO_POINT,
                metric: cost,
                interface_id: id,
                neighbor_interface_id: 0,
                neighbor_router_id: RouterId(y as u32 + 1),
            });
        }
    }
    let mut out = Vec::new();
    for (i, links) in links.into_iter().enumerate() {
        out.push(Lsa {
            header: header(LsaType::ROUTER, i),
            body: LsaBody::Router(RouterLsa {
                flags: RouterFlags::default(),
                options: Options::router(),
                links,
            }),
        });
        let prefix = Prefix::new(
            Ipv6Addr::new(0xfd00, 0xa57e, 0xa000 | i as u16, 0, 0, 0, 0, 0),
            56,
        )
        .unwrap();
        out.push(Lsa {
            header: header(LsaType::INTRA_AREA_PREFIX, i),
            body: LsaBody::IntraAreaPrefix(IntraAreaPrefixLsa {
                referenced_type: LsaType::ROUTER,
                referenced_id: 0,
                referenced_router: RouterId(i as u32 + 1),
                prefixes: vec![LsaPrefix::new(prefix)],
            }),
        });
    }
    out
}

fn baseline(adj: &[Vec<(usize, u32)>], root: usize) -> Vec<u32> {
    let mut dist = vec![u32::MAX; adj.len()];
    let mut heap = BinaryHeap::new();
    dist[root] = 0;
    heap.push(Reverse((0u32, root)));
    while let Some(Reverse((d, u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        for &(v, w) in &adj[u] {
            if d + w < dist[v] {
                dist[v] = d + w;
                heap.push(Reverse((d + w, v)));
            }
        }
    }
    dist
}

fn spf(c: &mut Criterion) {
    let (n, edges) = edges();
    let lsas = lsas(n, &edges);
    let root = RouterId(n as u32); // a ground station
    let mut adj = vec![Vec::new(); n];
    for &(a, b, cost) in &edges {
        adj[a].push((b, u32::from(cost)));
        adj[b].push((a, u32::from(cost)));
    }
    // The two agree before anything is timed.
    let tree = Graph::build(&lsas).shortest_paths(root);
    let base = baseline(&adj, n - 1);
    for (i, d) in base.iter().enumerate() {
        assert_eq!(tree.distance(RouterId(i as u32 + 1)), Some(*d));
    }
    let mut group = c.benchmark_group("spf_192_routers");
    group.bench_function("graph_and_dijkstra", |b| {
        b.iter(|| Graph::build(black_box(&lsas)).shortest_paths(root))
    });
    group.bench_function("graph_dijkstra_and_prefix_routes", |b| {
        b.iter(|| {
            let tree = Graph::build(black_box(&lsas)).shortest_paths(root);
            tree.prefix_routes(&lsas)
        })
    });
    group.bench_function("baseline_binaryheap_dijkstra", |b| {
        b.iter(|| baseline(black_box(&adj), n - 1))
    });
    group.finish();
}

fn ofib_one_change(c: &mut Criterion) {
    let (n, edges) = edges();
    let lsas = lsas(n, &edges);
    let me = RouterId(n as u32); // station 2, on satellites (6, 0) and (7, 0)
    let ends = [6 * PER_PLANE, 6 * PER_PLANE + 1].map(|s| RouterId(s as u32 + 1));
    let mut raised = lsas.clone();
    for lsa in &mut raised {
        if let LsaBody::Router(body) = &mut lsa.body {
            for link in &mut body.links {
                let (from, to) = (lsa.header.adv_router, link.neighbor_router_id);
                if [from, to] == ends || [to, from] == ends {
                    link.metric = 0xFFFF;
                }
            }
        }
    }
    let (old, new) = (Graph::build(&lsas), Graph::build(&raised));
    let (old_edges, new_edges) = (old.edge_metrics(), new.edge_metrics());
    let tree = old.shortest_paths(me);
    let order = || {
        let changes = ofib::planned_changes(black_box(&old_edges), black_box(&new_edges))?;
        let change = changes.first()?;
        Some((
            ofib::rank(&old, &tree, change, me)?,
            ofib::destinations_across(&old, &tree, change),
        ))
    };
    let (_, across) = order().expect("the station uses the raised link");
    assert!(across.len() > 1, "{across:?}");
    let mut group = c.benchmark_group("ofib_192_routers");
    group.bench_function("change_rank_and_destinations", |b| b.iter(order));
    group.bench_function("graph_and_dijkstra", |b| {
        b.iter(|| Graph::build(black_box(&lsas)).shortest_paths(me))
    });
    group.finish();
}

criterion_group!(benches, spf, ofib_one_change);
criterion_main!(benches);
