//! Cross-check against LAMMPS: export a state and the model as a LAMMPS input
//! ([`export`]), run `lmp` and read the trajectory back ([`run`]) and compare it
//! with our integrator ([`compare`]); errors in [`error`].
//!
//! The export implements MODEL.md exactly with stock LAMMPS styles (checked
//! against the `pair_granular.cpp` / `fix_wall_gran.cpp` sources of the Debian
//! package version, 29 Sep 2021):
//!
//! - particles: `atom_style sphere`, one atom type per distinct diameter (and mass),
//!   `set type T mass m` with our `m_i` written exactly (shortest round-trip
//!   decimal), so `m = d^2` holds bit for bit (`density/disc 4/pi` would give it
//!   only to round-off: `4/pi * pi / 4` is not exactly 1 in floating point);
//! - particle pairs: `pair_style granular`, `hooke k_n eta_n0` with
//!   `k_n = eps / d_ij^2`, `eta_n0 = b`, `damping velocity`. In LAMMPS `hooke` is
//!   `F_ne = k_n delta` and `damping velocity` is `F_damp = -eta_n0 (v_ij . n)`
//!   (no effective mass: that is `mass_velocity`), `v_ij = v_i - v_j`,
//!   `n = (x_i - x_j)/r`: exactly our `[eps/d_ij^2 delta - b (v_ij . n)] n`.
//!   `tangential linear_nohistory 0 0` (zero tangential damping, `mu = 0`) makes the
//!   discs frictionless, so no torque ever acts and rotation stays zero;
//! - box walls: `fix wall/gran granular hooke k 0 ... damping velocity` per
//!   particle type, `xplane`/`yplane` at `+-L/2`. LAMMPS's wall overlap is
//!   `d_i/2 - h`, half of our image overlap `d_i - 2h`, so `k = 2 eps_W / d_i^2`
//!   (`4 eps / d_i^2` at the default `eps_W = 2 eps`); undamped;
//! - the cruiser, *without its notch*: one more atom type of radius `R` and mass
//!   `m_C`; pair coefficient `k = eps / d_iC^2`, `d_iC = d_i/2 + R`, no damping,
//!   with every particle type. A notched cruiser is exported as a plain disc and
//!   [`Export::notch_dropped`] says so: the comparison is only meaningful while no
//!   particle is where the notch would act ([`notch_would_matter`]);
//! - `fix gravity g vector 0 -1 0` (left out when `g = 0`), `fix nve/sphere disc`,
//!   `fix enforce2d`; velocity Verlet as ours, with the damping evaluated from the
//!   half-step velocities as ours;
//! - neighbours: `neighbor 0.3 bin`, `neigh_modify delay 0 every 1 check yes` (a
//!   rebuild as soon as any atom has moved half the skin: no contact is missed);
//! - output: `dump custom ... id x y vx vy fx fy omegaz tqz`, `format float %.17g`,
//!   `sort id`: positions read back bit for bit;
//! - friction ([`crate::engine::friction`], when some `mu > 0`): `tangential linear_history
//!   k_t x_gammat mu` on every pair coefficient and box wall, `k_t = kt_ratio k_n`
//!   (LAMMPS wants it absolute, per type pair; at a wall on LAMMPS's overlap scale,
//!   `kt_ratio 2 eps_W / d_i^2`, so the tangential displacement is the same),
//!   `x_gammat = gt_ratio` (LAMMPS multiplies it by the normal damping prefactor,
//!   which under `damping velocity` is `eta_n0 = b`: `gamma_t = gt_ratio b`, 0 at
//!   walls and the cruiser body), `mu`; `linear_nohistory 0 0` where `mu = 0`.
//!   Initial spins go to the data file's `Velocities` (`wz`); `nve/sphere disc` has
//!   `I = m r^2 / 2 = m d^2 / 8` as ours; a cruiser that does not rotate is
//!   integrated by `fix nve` (its omega stays 0). Both codes cap at `mu` times the
//!   total normal force (spring plus dashpot, no `limit_damping`), both rotate the
//!   history into the tangent plane keeping its length and rescale it on sliding.
//!   LAMMPS's lever arms and first (`setup`) evaluation are not ours: our law
//!   adopts them with `convention = "lammps"`
//!   ([`crate::model::friction::Convention::Lammps`]); in our default convention the
//!   trajectories differ beyond round-off ([`Export::convention_differs`]).
//!
//! Convention differences that remain (none acts in a well-posed scene):
//! - a centre that crosses a box wall: LAMMPS's `wall/gran` takes `|h|` and pushes
//!   it further out; ours keeps pushing it back in (see [`crate::model::walls::SimBox`]).
//!   The LAMMPS box is made one diameter larger than the walls so such an atom is
//!   not lost at once, but the trajectories then differ;
//! - LAMMPS computes no potential energy for `granular` or `wall/gran`; energies
//!   of LAMMPS frames are evaluated here with our own laws;
//! - LAMMPS sums forces in a different order (pairs in neighbour order, then walls,
//!   then gravity) and divides by the mass where we multiply by a cached `1/m`, so
//!   the trajectories agree to round-off at first and then separate at the rate
//!   of the dynamics' chaos.

pub mod compare;
pub mod error;
pub mod export;
pub mod run;

pub use compare::*;
pub use error::*;
pub use export::*;
pub use run::*;
