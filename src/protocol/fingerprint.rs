//! The settings that must match for results in one output directory to belong
//! together: everything except the run counts (which a resumed campaign may
//! extend), the names and the output settings.

use crate::io::scenario::Scenario;

/// The scenario with the counts, names and outputs neutralised, as TOML.
pub fn fingerprint(sc: &Scenario) -> String {
    let mut s = sc.clone();
    s.name.clear();
    s.description.clear();
    s.protocol.configurations = 1;
    s.protocol.deltas = vec![0.0];
    s.protocol.ejections = 1;
    s.output = Default::default();
    toml::to_string(&s).unwrap_or_default()
}

/// A 64-bit FNV-1a hash of [`fingerprint`], short enough to stamp into a file.
pub fn fingerprint_hash(sc: &Scenario) -> u64 {
    fnv1a(fingerprint(sc).as_bytes())
}

/// 64-bit FNV-1a (stable across builds and platforms, unlike `DefaultHasher`).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        // The published FNV-1a 64 test vectors.
        assert_eq!(fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn counts_and_outputs_do_not_change_the_fingerprint_but_physics_does() {
        let a = Scenario::default();
        let mut b = a.clone();
        b.protocol.configurations = 7;
        b.protocol.ejections = 3;
        b.name = "other".into();
        b.output.checkpoint_stride = 0;
        b.output.series_stride = 7;
        assert_eq!(fingerprint_hash(&a), fingerprint_hash(&b));
        let mut c = a.clone();
        c.model.damping = 0.25;
        assert_ne!(fingerprint_hash(&a), fingerprint_hash(&c));
        let mut d = a.clone();
        d.seed = 2;
        assert_ne!(fingerprint_hash(&a), fingerprint_hash(&d));
    }
}
