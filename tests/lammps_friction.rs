//! scratch
use cruiser::friction::{Convention, FrictionModel};
use cruiser::lammps::{self, DumpSchedule};
use cruiser::params::ModelParams;
use cruiser::validation::lammps_check::lattice;
use rand::{Rng, SeedableRng};

#[test]
fn explore() {
    let nx: usize = std::env::var("NX").ok().and_then(|s| s.parse().ok()).unwrap_or(16);
    let a: f64 = std::env::var("A").ok().and_then(|s| s.parse().ok()).unwrap_or(1.6);
    let v: f64 = std::env::var("V").ok().and_then(|s| s.parse().ok()).unwrap_or(0.05);
    let w0: f64 = std::env::var("W").ok().and_then(|s| s.parse().ok()).unwrap_or(0.1);
    let steps: u64 = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let conv = if std::env::var("CONTACT").is_ok() { Convention::Contact } else { Convention::Lammps };
    let sys = lattice(nx, a, 0.05, v, 3);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let omega: Vec<f64> = (0..sys.particles.len()).map(|_| w0 * rng.random_range(-1.0..1.0)).collect();
    let mut model = ModelParams::default();
    model.friction = FrictionModel::uniform(0.5);
    model.friction.convention = conv;
    let t = std::time::Instant::now();
    let c = lammps::compare_state(&sys, Some(&omega), &model, &model, steps, DumpSchedule::Log).unwrap();
    println!("elapsed {:?}", t.elapsed());
    for r in &c.rows {
        println!("{:6} dx {:10.3e} dv {:10.3e} dw {:10.3e}", r.step, r.max_dx, r.max_dv, r.max_dw);
    }
    println!("{:?} steps_with_sliding {} initial {:?}", c.contact_steps, c.steps_with_sliding, c.initial_forces);
}
