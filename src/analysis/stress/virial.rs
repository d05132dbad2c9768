//! Virials: of one contact, of the whole state, and of each particle.
//!
//! Sign convention: **compressive positive** (the granular-mechanics
//! convention), so a pile's `sigma_yy` is the weight above, not minus it. A
//! contact with force `f` on particle `i` and branch vector `b = x_i - x_o`
//! ([`super::contacts`]) has the virial `W_c = b (x) f`; a repulsive force is
//! parallel to `b`, so `W_c` is positive semi-definite.
//!
//! Each particle takes the share `W_i = sum_c (x_i - x_c) (x) f_c` over its
//! contacts (`f_c` the force on `i`, `x_c` the contact point). For a pair both
//! shares add up to `(x_i - x_j) (x) f = W_c`, whatever the contact point; a
//! boundary contact (wall, cruiser) has its whole virial on the particle. So
//! `sum_i W_i = sum_c W_c` (tested in `tests/stress_virial.rs`).

use super::contacts::{Contact, ContactKind};
use super::tensor::Tensor2;

/// The virial `b (x) f` of one contact.
#[inline]
pub fn contact_virial(c: &Contact) -> Tensor2 {
    Tensor2::outer(c.branch(), c.f)
}

/// The total virial `sum_c b_c (x) f_c` (the area integral of the contact stress).
pub fn total_virial(contacts: &[Contact]) -> Tensor2 {
    let mut w = Tensor2::ZERO;
    for c in contacts {
        w.add_scaled(&contact_virial(c), 1.0);
    }
    w
}

/// The total virial of the contacts of one kind.
pub fn kind_virial(contacts: &[Contact], kind: ContactKind) -> Tensor2 {
    let mut w = Tensor2::ZERO;
    for c in contacts.iter().filter(|c| c.kind == kind) {
        w.add_scaled(&contact_virial(c), 1.0);
    }
    w
}

/// Each particle's virial share `W_i` (`n` particles, storage order) and its
/// number of contacts.
pub fn particle_virials(n: usize, contacts: &[Contact]) -> (Vec<Tensor2>, Vec<u32>) {
    let mut w = vec![Tensor2::ZERO; n];
    let mut z = vec![0u32; n];
    for c in contacts {
        let li = [c.xi[0] - c.xc[0], c.xi[1] - c.xc[1]];
        w[c.i].add_scaled(&Tensor2::outer(li, c.f), 1.0);
        z[c.i] += 1;
        if let Some(j) = c.j {
            let lj = [c.xo[0] - c.xc[0], c.xo[1] - c.xc[1]];
            w[j].add_scaled(&Tensor2::outer(lj, [-c.f[0], -c.f[1]]), 1.0);
            z[j] += 1;
        }
    }
    (w, z)
}
