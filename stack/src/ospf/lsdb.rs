//! The link-state database (RFC 2328 §12, §14): every LSA of the area (and of AS scope) plus the
//! link-scope LSAs of each interface, with the octets as received for flooding unchanged, the ages
//! derived from `now`, and which instances are being flushed. The links and prefixes SPF reads are
//! also kept decoded in compact arrays, so that a run does not walk the database.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Bound::{Excluded, Included, Unbounded};

use super::packet::lsa::{FloodScope, Lsa, LsaHeader, LsaKey, LsaType, MAX_AGE};
use super::spf::{AdvertisedLink, AdvertisedPrefix};
use super::RouterId;
use crate::net::IfaceId;
use crate::time::Instant;

/// One stored LSA.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The decoded LSA; its header's age is the age at `installed`.
    pub lsa: Lsa,
    /// The LSA as received or originated (the age octets are rewritten on transmission).
    pub octets: Vec<u8>,
    /// When it was installed (MinLSArrival, RFC 2328 §13 (5a); aging).
    pub installed: Instant,
}

impl Entry {
    /// Its LS age at `now`, capped at MaxAge (RFC 2328 §14: ages increase by one every second).
    pub fn age(&self, now: Instant) -> u16 {
        let aged = now.saturating_duration_since(self.installed).as_secs();
        let age = u64::from(self.lsa.header.age).saturating_add(aged);
        age.min(u64::from(MAX_AGE)) as u16
    }

    /// The instant its age reaches MaxAge (the first `now` with `age(now) == MAX_AGE`), or `None`
    /// when it was installed at MaxAge.
    pub fn max_age_at(&self) -> Option<Instant> {
        let left = MAX_AGE
            .checked_sub(self.lsa.header.age)
            .filter(|&s| s > 0)?;
        Some(self.installed + core::time::Duration::from_secs(u64::from(left)))
    }

    /// Its header with the age at `now`.
    pub fn header_at(&self, now: Instant) -> LsaHeader {
        LsaHeader {
            age: self.age(now),
            ..self.lsa.header
        }
    }

    /// The octets with the age at `now` plus `delay` seconds (RFC 2328 §13.3 (5): InfTransDelay).
    pub fn octets_at(&self, now: Instant, delay: u16) -> Vec<u8> {
        let mut out = self.octets.clone();
        let age = self.age(now).saturating_add(delay).min(MAX_AGE);
        out[..2].copy_from_slice(&age.to_be_bytes());
        out
    }
}

/// Where an LSA lives: link-scope LSAs are per interface (RFC 5340 §4.5.2), the rest area-wide
/// (the instance has one area, so AS scope shares it).
pub type DbKey = (Option<IfaceId>, LsaKey);

/// The scope key of an LSA of `key` received on (or originated for) `iface`. Unknown types without
/// the U bit are link-scoped (RFC 5340 §4.5.1), so they are never flooded past the link.
pub fn db_key(iface: IfaceId, key: &LsaKey, known: bool) -> DbKey {
    let link = key.ls_type.scope() == FloodScope::Link || (!known && !key.ls_type.u_bit());
    (link.then_some(iface), *key)
}

/// Records of the area's LSAs of one type, each with its LSA's key and the instant that LSA
/// reaches MaxAge (`None`: installed at MaxAge), by Advertising Router and Link State ID.
type Records<T> = Vec<(LsaKey, Option<Instant>, T)>;

/// Replaces the records of `key` in `list` with `new`.
fn replace<T>(
    list: &mut Records<T>,
    key: &LsaKey,
    new: impl Iterator<Item = T>,
    until: Option<Instant>,
) {
    // One LS type per list: the records of `key` are together where its (router, id) falls.
    let at = list.partition_point(|(k, _, _)| (k.adv_router, k.id) < (key.adv_router, key.id));
    let end = at + list[at..].iter().take_while(|(k, _, _)| k == key).count();
    list.splice(at..end, new.map(|r| (*key, until, r)));
}

/// The records live at `now` (age below MaxAge, as [`Entry::age`] counts).
fn live<T: Copy>(list: &Records<T>, now: Instant) -> impl Iterator<Item = T> + '_ {
    list.iter()
        .filter(move |(_, until, _)| until.is_some_and(|t| now < t))
        .map(|(_, _, r)| *r)
}

/// The database.
#[derive(Debug, Clone, Default)]
pub struct Lsdb {
    entries: BTreeMap<DbKey, Entry>,
    /// The entries by the instant they reach MaxAge, so that timers need not walk the database.
    by_max_age: BTreeMap<Instant, BTreeSet<DbKey>>,
    /// The entries installed at MaxAge (being flushed).
    installed_max_age: BTreeSet<DbKey>,
    /// The entries by Advertising Router, so that a router's own LSAs are found without a walk.
    by_router: BTreeMap<RouterId, BTreeSet<DbKey>>,
    /// The Router-LSAs' links and the Intra-Area-Prefix-LSAs' prefixes.
    links: Records<AdvertisedLink>,
    prefixes: Records<AdvertisedPrefix>,
}

impl Lsdb {
    /// The LSA of `key` as seen from interface `iface` (link scope there, else area scope).
    pub fn get(&self, iface: IfaceId, key: &LsaKey) -> Option<&Entry> {
        self.entries
            .get(&(Some(iface), *key))
            .or_else(|| self.entries.get(&(None, *key)))
    }

    /// The LSA at `key` exactly.
    pub fn get_exact(&self, key: &DbKey) -> Option<&Entry> {
        self.entries.get(key)
    }

    /// Installs an instance, replacing the old one; returns whether the content changed in a way
    /// SPF cares about (RFC 2328 §13.2: anything but the header's age, sequence and checksum, or
    /// the MaxAge state).
    pub fn install(&mut self, key: DbKey, entry: Entry, now: Instant) -> bool {
        let changed = match self.entries.get(&key) {
            None => true,
            Some(old) => {
                old.lsa.body != entry.lsa.body
                    || (old.age(now) == MAX_AGE) != (entry.lsa.header.age == MAX_AGE)
            }
        };
        self.unindex(&key);
        match entry.max_age_at() {
            Some(at) => {
                self.by_max_age.entry(at).or_default().insert(key);
            }
            None => {
                self.installed_max_age.insert(key);
            }
        }
        self.by_router
            .entry(key.1.adv_router)
            .or_default()
            .insert(key);
        self.index_area(&key, Some(&entry));
        self.entries.insert(key, entry);
        changed
    }

    /// Removes an entry.
    pub fn remove(&mut self, key: &DbKey) -> Option<Entry> {
        self.unindex(key);
        if let Some(keys) = self.by_router.get_mut(&key.1.adv_router) {
            keys.remove(key);
            if keys.is_empty() {
                self.by_router.remove(&key.1.adv_router);
            }
        }
        self.index_area(key, None);
        self.entries.remove(key)
    }

    /// Files the links or prefixes of the area LSA at `key` (none when it is removed).
    fn index_area(&mut self, key: &DbKey, entry: Option<&Entry>) {
        let (None, k) = key else {
            return;
        };
        let until = entry.and_then(Entry::max_age_at);
        let lsa = entry.map(|e| &e.lsa);
        if k.ls_type == LsaType::ROUTER {
            let new = lsa.into_iter().flat_map(AdvertisedLink::of);
            replace(&mut self.links, k, new, until);
        } else if k.ls_type == LsaType::INTRA_AREA_PREFIX {
            let new = lsa.into_iter().flat_map(AdvertisedPrefix::of);
            replace(&mut self.prefixes, k, new, until);
        }
    }

    /// The links of the Router-LSAs live at `now`, as [`super::spf::Graph::from_links`] takes them.
    pub fn live_links(&self, now: Instant) -> impl Iterator<Item = AdvertisedLink> + '_ {
        live(&self.links, now)
    }

    /// The prefixes of the Intra-Area-Prefix-LSAs live at `now`.
    pub fn live_prefixes(&self, now: Instant) -> impl Iterator<Item = AdvertisedPrefix> + '_ {
        live(&self.prefixes, now)
    }

    fn unindex(&mut self, key: &DbKey) {
        self.installed_max_age.remove(key);
        let Some(at) = self.entries.get(key).and_then(Entry::max_age_at) else {
            return;
        };
        if let Some(keys) = self.by_max_age.get_mut(&at) {
            keys.remove(key);
            if keys.is_empty() {
                self.by_max_age.remove(&at);
            }
        }
    }

    /// The entries at MaxAge at `now`.
    pub fn at_max_age(&self, now: Instant) -> Vec<DbKey> {
        let mut keys: Vec<DbKey> = self.installed_max_age.iter().copied().collect();
        keys.extend(
            self.by_max_age
                .range(..=now)
                .flat_map(|(_, keys)| keys.iter().copied()),
        );
        keys
    }

    /// The entries whose age reaches MaxAge after `after` and at or before `until`.
    pub fn reaching_max_age(&self, after: Instant, until: Instant) -> Vec<DbKey> {
        if until <= after {
            return Vec::new();
        }
        self.by_max_age
            .range((Excluded(after), Included(until)))
            .flat_map(|(_, keys)| keys.iter().copied())
            .collect()
    }

    /// Every entry.
    pub fn iter(&self) -> impl Iterator<Item = (&DbKey, &Entry)> {
        self.entries.iter()
    }

    /// The entries advertised by `router`, in database order.
    pub fn of_router(&self, router: RouterId) -> impl Iterator<Item = (&DbKey, &Entry)> + '_ {
        self.by_router
            .get(&router)
            .into_iter()
            .flatten()
            .filter_map(|k| Some((k, self.entries.get(k)?)))
    }

    /// Number of LSAs.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the database is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The headers a DD exchange on `iface` describes: area scope plus that link's LSAs (RFC 2328
    /// §10.3 NegotiationDone).
    pub fn summary(&self, now: Instant, iface: IfaceId) -> impl Iterator<Item = LsaHeader> + '_ {
        self.entries
            .iter()
            .filter(move |((scope, _), _)| scope.is_none_or(|s| s == iface))
            .map(move |(_, e)| e.header_at(now))
    }

    /// The earliest instant an LSA reaches MaxAge, or `None`.
    pub fn next_max_age(&self, now: Instant) -> Option<Instant> {
        self.by_max_age
            .range((Excluded(now), Unbounded))
            .next()
            .map(|(at, _)| *at)
    }

    /// A fingerprint of the area-scope contents (keys, sequence numbers, checksums), equal on two
    /// routers exactly when their databases hold the same instances.
    pub fn fingerprint(&self) -> Vec<(LsaKey, u32, u16)> {
        self.entries
            .iter()
            .filter(|((scope, _), _)| scope.is_none())
            .map(|((_, k), e)| (*k, e.lsa.header.seq, e.lsa.header.checksum))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use core::time::Duration;

    use super::*;
    use crate::net::Prefix;
    use crate::ospf::packet::lsa::{
        IntraAreaPrefixLsa, LsaBody, LsaPrefix, RouterFlags, RouterLink, RouterLinkType, RouterLsa,
    };
    use crate::ospf::packet::Options;

    fn entry(ls_type: LsaType, router: u32, id: u32, age: u16, body: LsaBody) -> (DbKey, Entry) {
        let lsa = Lsa {
            header: LsaHeader {
                age,
                ls_type,
                id,
                adv_router: RouterId(router),
                seq: 0,
                checksum: 0,
                length: 0,
            },
            body,
        };
        let key = (None, lsa.header.key());
        let installed = Instant::from_secs(10);
        let octets = Vec::new();
        (
            key,
            Entry {
                lsa,
                octets,
                installed,
            },
        )
    }

    /// Router-LSA `id` of router `router`.
    fn router_lsa(router: u32, id: u32, age: u16, neighbors: &[u32]) -> (DbKey, Entry) {
        let links = neighbors
            .iter()
            .map(|&n| RouterLink {
                kind: RouterLinkType::POINT_TO_POINT,
                metric: 10,
                interface_id: n,
                neighbor_interface_id: router,
                neighbor_router_id: RouterId(n),
            })
            .collect();
        let body = LsaBody::Router(RouterLsa {
            flags: RouterFlags::default(),
            options: Options::router(),
            links,
        });
        entry(LsaType::ROUTER, router, id, age, body)
    }

    fn router(router: u32, age: u16, neighbors: &[u32]) -> (DbKey, Entry) {
        router_lsa(router, 0, age, neighbors)
    }

    /// Intra-Area-Prefix-LSA `id` of router `router`, referencing its Router-LSA.
    fn prefix_lsa(router: u32, id: u32, age: u16, prefix: &str) -> (DbKey, Entry) {
        let prefix: Prefix = prefix.parse().expect("a prefix");
        let body = LsaBody::IntraAreaPrefix(IntraAreaPrefixLsa {
            referenced_type: LsaType::ROUTER,
            referenced_id: 0,
            referenced_router: RouterId(router),
            prefixes: vec![LsaPrefix::new(prefix)],
        });
        entry(LsaType::INTRA_AREA_PREFIX, router, id, age, body)
    }

    fn prefixes(router: u32) -> (DbKey, Entry) {
        prefix_lsa(router, 0, 0, "2001:db8::/48")
    }

    /// The records SPF reads agree with the entries live at `now`, walked the slow way: by
    /// Advertising Router, then Link State ID.
    fn agrees(db: &Lsdb, now: Instant) -> bool {
        let mut lsas: Vec<&Lsa> = db
            .iter()
            .filter(|((scope, _), e)| scope.is_none() && e.age(now) < MAX_AGE)
            .map(|(_, e)| &e.lsa)
            .collect();
        lsas.sort_by_key(|l| (l.header.adv_router, l.header.id));
        let prefixes: Vec<AdvertisedPrefix> =
            lsas.iter().flat_map(|l| AdvertisedPrefix::of(l)).collect();
        let links: Vec<AdvertisedLink> = lsas.into_iter().flat_map(AdvertisedLink::of).collect();
        db.live_links(now).collect::<Vec<_>>() == links
            && db.live_prefixes(now).collect::<Vec<_>>() == prefixes
    }
    #[test]
    fn spf_records_follow_installs_removals_and_aging() {
        let now = Instant::from_secs(10);
        let mut db = Lsdb::default();
        for (key, e) in [router(3, 0, &[1, 2]), router(1, 0, &[3]), prefixes(3)] {
            db.install(key, e, now);
        }
        // Router 2's Router-LSA reaches MaxAge 5 s after installation.
        let (key, e) = router(2, MAX_AGE - 5, &[3]);
        db.install(key, e, now);
        assert_eq!(db.live_links(now).count(), 7);
        assert!(agrees(&db, now));
        let later = now + Duration::from_secs(5);
        assert_eq!(db.live_links(later).count(), 5);
        assert!(agrees(&db, later));
        let (key, e) = router(3, 0, &[1]);
        db.install(key, e, now);
        assert!(agrees(&db, now));
        db.remove(&key);
        db.remove(&prefixes(3).0);
        assert_eq!(db.live_prefixes(now).count(), 0);
        assert!(agrees(&db, now));
        assert_eq!(db.live_links(now).count(), 4);
    }

    #[test]
    fn spf_records_order_several_lsas_per_router_and_skip_max_age_installs() {
        let now = Instant::from_secs(10);
        let mut db = Lsdb::default();
        // Router 1's Router-LSAs arrive out of Link State ID order; router 3 has two prefix LSAs.
        for (key, e) in [
            router_lsa(1, 7, 0, &[3]),
            router(3, 0, &[1, 2]),
            router_lsa(1, 2, 0, &[2]),
            prefix_lsa(3, 5, 0, "2001:db8:5::/48"),
            prefix_lsa(1, 0, 0, "2001:db8:1::/48"),
            prefix_lsa(3, 1, 0, "2001:db8:3::/48"),
        ] {
            db.install(key, e, now);
        }
        assert!(agrees(&db, now));
        let neighbors: Vec<Option<RouterId>> = db
            .live_links(now)
            .filter(|l| l.router == RouterId(1))
            .map(|l| l.link.map(|(n, _, _)| n))
            .collect();
        // LSID 2 (router, neighbour 2) before LSID 7 (router, neighbour 3).
        assert_eq!(
            neighbors,
            [None, Some(RouterId(2)), None, Some(RouterId(3))]
        );
        let ours: Vec<Prefix> = db.live_prefixes(now).map(|p| p.prefix).collect();
        let expected: Vec<Prefix> = ["2001:db8:1::/48", "2001:db8:3::/48", "2001:db8:5::/48"]
            .iter()
            .map(|p| p.parse().expect("a prefix"))
            .collect();
        assert_eq!(ours, expected);

        // Instances installed at MaxAge (being flushed) never count, whatever `now`.
        let (key, e) = router_lsa(1, 7, MAX_AGE, &[3]);
        assert_eq!(e.max_age_at(), None);
        db.install(key, e, now);
        let (key, e) = prefix_lsa(3, 5, MAX_AGE, "2001:db8:5::/48");
        db.install(key, e, now);
        for at in [Instant::from_secs(0), now, now + Duration::from_secs(1)] {
            assert!(agrees(&db, at));
        }
        assert_eq!(
            db.live_links(now)
                .filter(|l| l.router == RouterId(1))
                .count(),
            2
        );
        assert_eq!(db.live_prefixes(now).count(), 2);
    }
}
