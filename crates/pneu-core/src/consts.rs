//! Physical constants of air and the ISO reference atmosphere (SI units).

/// Specific gas constant of air, R [J/(kg K)].
pub const R_AIR: f64 = 287.0;
/// Ratio of specific heats of air, k (gamma) [-].
pub const GAMMA_AIR: f64 = 1.4;
/// ISO 8778 reference temperature T0 \[K\].
pub const T_REF: f64 = 293.15;
/// ISO 8778 reference pressure [Pa abs].
pub const P_REF: f64 = 1.0e5;
/// ISO 8778 reference density rho0 at `T_REF`, `P_REF` [kg/m^3].
pub const RHO_REF: f64 = 1.185;
/// Standard atmosphere [Pa abs]; supply pressures in the papers are gauge
/// and are converted with this value at the edges.
pub const P_ATM: f64 = 101_325.0;
/// Gravitational acceleration [m/s^2].
pub const G: f64 = 9.806_65;
/// One l/(s bar), the catalogue unit of sonic conductance, in m^3/(s Pa).
pub const L_PER_S_BAR: f64 = 1.0e-3 / 1.0e5;
