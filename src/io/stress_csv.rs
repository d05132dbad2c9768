//! Stress tables (CSV, floats in Rust's shortest round-trip form; pandas reads
//! them with `comment='#'`): per particle, per contact, fields on a grid, mean
//! fields, and the cruiser's surface load. Column meanings are in the README's
//! stress section and in `validation/stress/README.md`.

use crate::analysis::stress::average::MeanField;
use crate::analysis::stress::contacts::Contact;
use crate::analysis::stress::field::StressField;
use crate::analysis::stress::particle::ParticleStress;
use crate::analysis::stress::surface_load::LoadBin;
use crate::model::system::System;
use std::fmt::Write as _;

/// Header of [`particles_csv`].
pub const PARTICLES_HEADER: &str =
    "id,x,y,diameter,contacts,area,area_is_cell,sxx,sxy,syx,syy,pressure,shear";

/// Per-particle stress (lab frame), in id order.
pub fn particles_csv(sys: &System, stress: &[ParticleStress]) -> String {
    let p = &sys.particles;
    let mut s = String::with_capacity(160 * p.len() + 128);
    s.push_str(PARTICLES_HEADER);
    s.push('\n');
    for i in p.order_by_id() {
        let t = &stress[i];
        let g = &t.sigma;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.id[i],
            p.x[i],
            p.y[i],
            p.d[i],
            t.contacts,
            t.area,
            u8::from(t.from_cell),
            g.xx,
            g.xy,
            g.yx,
            g.yy,
            g.pressure(),
            g.shear()
        );
    }
    s
}

/// Header of [`contacts_csv`].
pub const CONTACTS_HEADER: &str =
    "kind,id,partner_id,segment,x,y,other_x,other_y,contact_x,contact_y,fx,fy,magnitude,overlap";

/// Every contact (the force-chain data), lab frame; `partner_id` and `segment`
/// are empty where they do not apply.
pub fn contacts_csv(sys: &System, contacts: &[Contact]) -> String {
    let id = &sys.particles.id;
    let mut s = String::with_capacity(200 * contacts.len() + 128);
    s.push_str(CONTACTS_HEADER);
    s.push('\n');
    for c in contacts {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            c.kind.name(),
            id[c.i],
            c.j.map_or(String::new(), |j| id[j].to_string()),
            c.segment.map_or(String::new(), |k| k.to_string()),
            c.xi[0],
            c.xi[1],
            c.xo[0],
            c.xo[1],
            c.xc[0],
            c.xc[1],
            c.f[0],
            c.f[1],
            c.magnitude(),
            c.overlap
        );
    }
    s
}

/// Header of [`field_csv`]: frame coordinates, world coordinates, whether the
/// node is in the box, the frame components and the invariants.
pub const FIELD_HEADER: &str = "xi,eta,x,y,inside,sxx,sxy,syx,syy,pressure,shear";

/// A field, one row per node (row-major from the lowest `eta`).
pub fn field_csv(f: &StressField) -> String {
    let g = &f.grid;
    let mut s = String::with_capacity(120 * g.len() + 256);
    let _ = writeln!(
        s,
        "# frame origin ({}, {}), axes ({}, {}) ({}, {}); Lucy cutoff {}; spacing {}",
        f.frame.origin[0],
        f.frame.origin[1],
        f.frame.ex[0],
        f.frame.ex[1],
        f.frame.ey[0],
        f.frame.ey[1],
        f.kernel.cutoff,
        g.h
    );
    s.push_str(FIELD_HEADER);
    s.push('\n');
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let k = iy * g.nx + ix;
            let q = g.node(ix, iy);
            let w = f.frame.world(q);
            let t = &f.sigma[k];
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{}",
                q[0],
                q[1],
                w[0],
                w[1],
                u8::from(f.inside[k]),
                t.xx,
                t.xy,
                t.yx,
                t.yy,
                t.pressure(),
                t.shear()
            );
        }
    }
    s
}

/// Header of [`mean_field_csv`].
pub const MEAN_FIELD_HEADER: &str = "xi,eta,count,sxx,sxy,syx,syy,pressure,shear,pressure_se";

/// A mean cruiser-frame field; `pressure_se` is empty below two snapshots.
pub fn mean_field_csv(m: &MeanField, comment: &str) -> String {
    let g = &m.grid;
    let mut s = String::with_capacity(110 * g.len() + 256);
    let _ = writeln!(s, "# {comment}");
    s.push_str(MEAN_FIELD_HEADER);
    s.push('\n');
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let k = iy * g.nx + ix;
            let q = g.node(ix, iy);
            let t = &m.sigma[k];
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{}",
                q[0],
                q[1],
                m.count[k],
                t.xx,
                t.xy,
                t.yx,
                t.yy,
                t.pressure(),
                t.shear(),
                m.pressure_se[k].map_or(String::new(), |v| v.to_string())
            );
        }
    }
    s
}

/// Header of [`load_csv`].
pub const LOAD_HEADER: &str =
    "boundary,part,lo,hi,length,contacts,force_u,force_w,load_normal,load_tangential";

/// Surface loads, one block of bins per labelled row set (e.g. per boundary).
pub fn load_csv(rows: &[(&str, &[LoadBin])]) -> String {
    let mut s = String::from(LOAD_HEADER);
    s.push('\n');
    for (label, bins) in rows {
        for b in bins.iter() {
            let _ = writeln!(
                s,
                "{label},{},{},{},{},{},{},{},{},{}",
                b.part.name(),
                b.lo,
                b.hi,
                b.length,
                b.contacts,
                b.force[0],
                b.force[1],
                b.normal,
                b.tangential
            );
        }
    }
    s
}
