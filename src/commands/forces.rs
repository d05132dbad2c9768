//! `cruiser forces STATE`: every particle's force terms and energy, and the
//! cruiser's total force, as CSV.

use crate::engine::forces::{accumulate, Breakdown, LawContext};
use crate::io::scenario::Scenario;
use crate::model::system::System;
use anyhow::Result;
use std::fmt::Write as _;

/// The breakdown of every force term at the state `sys` under the model of `sc`.
pub fn forces_csv(sc: &Scenario, sys: &System) -> Result<String> {
    let mut det = crate::engine::detection::for_spec(sc.backend, &sc.detection, sys)
        .map_err(anyhow::Error::msg)?;
    let mut cand = Default::default();
    det.update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(&sc.model), &mut b);
    let p = &sys.particles;
    let mut s = String::from(
        "kind,id,fx,fy,pair_fx,pair_fy,wall_fx,wall_fy,body_fx,body_fy,notch_fx,notch_fy,gravity_fx,gravity_fy,energy\n",
    );
    for i in p.order_by_id() {
        let f = b.total(i);
        let _ = writeln!(
            s,
            "particle,{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.id[i],
            f[0],
            f[1],
            b.pair[i][0],
            b.pair[i][1],
            b.wall[i][0],
            b.wall[i][1],
            b.body[i][0],
            b.body[i][1],
            b.notch[i][0],
            b.notch[i][1],
            b.gravity[i][0],
            b.gravity[i][1],
            b.energy[i]
        );
    }
    if sys.cruiser.is_some() {
        let _ = writeln!(
            s,
            "cruiser,0,{},{},,,,,,,,,,,",
            b.cruiser_force[0], b.cruiser_force[1]
        );
    }
    let e = b.energies;
    let _ = writeln!(
        s,
        "# V_pair = {}, V_wall = {}, V_cruiser = {}, V_notch = {}, V_G = {}",
        e.pair, e.wall, e.cruiser, e.notch, e.gravity
    );
    Ok(s)
}
