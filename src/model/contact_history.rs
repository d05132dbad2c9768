//! Per-contact tangential history, kept across steps and across re-detection.
//!
//! A history slot belongs to a contact key (the two bodies' permanent ids, or a
//! particle id and a wall / cruiser part), not to a position in a candidate list:
//! when a detector rebuilds its lists, [`History::remap`] carries every slot over
//! to the contact's new position, and contacts that vanished are dropped. A slot is
//! zeroed when its contact opens (by the force loop), so a re-formed contact
//! starts fresh.

/// Key of one contact: `(a, b)` with `a` the first body's id and `b` the second
/// body's id, or a tag for a wall or cruiser part (see [`History::wall_key`]).
pub type ContactKey = (u64, u64);

/// History slots aligned with one candidate list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    /// Contact keys, aligned with the candidate list.
    pub keys: Vec<ContactKey>,
    /// Accumulated tangential displacement per contact.
    pub xi: Vec<[f64; 2]>,
    // Scratch for remapping (kept to avoid allocation per rebuild).
    order: Vec<u32>,
    old_xi: Vec<[f64; 2]>,
}

impl History {
    /// Key of a particle-wall contact (walls tagged above every particle id).
    pub fn wall_key(id: u64, wall: u8) -> ContactKey {
        (id, u64::MAX - wall as u64)
    }

    /// Key of a particle-cruiser part contact (part 0 = body, 1..=3 notch walls).
    pub fn cruiser_key(id: u64, part: u8) -> ContactKey {
        (id, u64::MAX - 16 - part as u64)
    }

    /// Replace the keys by `new_keys`, carrying each surviving contact's history
    /// to its new slot and starting new contacts at zero.
    pub fn remap(&mut self, new_keys: impl Iterator<Item = ContactKey>) {
        // Sort the old slots by key for binary search.
        self.order.clear();
        self.order.extend(0..self.keys.len() as u32);
        let keys = &self.keys;
        self.order.sort_unstable_by_key(|&k| keys[k as usize]);
        self.old_xi.clear();
        self.old_xi.extend_from_slice(&self.xi);
        let old_keys = std::mem::take(&mut self.keys);
        self.xi.clear();
        for k in new_keys {
            let found = self
                .order
                .binary_search_by_key(&k, |&o| old_keys[o as usize])
                .ok()
                .map(|p| self.old_xi[self.order[p] as usize]);
            self.keys.push(k);
            self.xi.push(found.unwrap_or([0.0; 2]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remap_carries_surviving_contacts_and_drops_others() {
        let mut h = History::default();
        h.remap([(1, 2), (3, 4), (5, 6)].into_iter());
        h.xi = vec![[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        h.remap([(5, 6), (7, 8), (1, 2)].into_iter());
        assert_eq!(h.keys, vec![(5, 6), (7, 8), (1, 2)]);
        assert_eq!(h.xi, vec![[3.0, 0.0], [0.0, 0.0], [1.0, 0.0]]);
    }

    #[test]
    fn wall_and_cruiser_keys_never_collide_with_particles_or_each_other() {
        let mut keys = vec![History::wall_key(3, 0), History::wall_key(3, 3)];
        for p in 0..4 {
            keys.push(History::cruiser_key(3, p));
        }
        keys.push((3, 4));
        let n = keys.len();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), n);
    }
}
