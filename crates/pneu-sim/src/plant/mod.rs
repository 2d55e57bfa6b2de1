//! Simulated plants: the physics the controllers act on, integrated by
//! [`crate::rk4::Rk4`] between control ticks.
//!
//! Each plant is two types:
//!
//! - a **model** that implements [`crate::rk4::System`] (the right-hand side
//!   and the post-substep projection) over a fixed-size `[f64; N]` state,
//!   built from a validated, serde-deserialisable config (one TOML `[plant]`
//!   section, `deny_unknown_fields`, errors naming the key and the allowed
//!   range);
//! - a **plant** that owns a model and its state and implements
//!   [`PlantModel`], the object-safe view the scenario run loop uses: named
//!   signals, named commands, the boundary conditions that faults change
//!   (loads, supply pressures), and one control period of integration.
//!
//! Plants now: [`cylinder`] (rodless double-acting cylinder with two
//! single-chamber valves (SYNC) or one 5/3 valve (VERT), horizontal
//! or vertical), [`pair`] (two such cylinders side by side, SYNC's
//! synchronised pair), [`reference`](mod@reference) (the reference-cylinder
//! benchmark model, docs/reference-cylinder.md) and [`soft_rotary`] (the soft rotary
//! actuator of SOFT: two PWM on/off valves, a chamber whose volume
//! follows the rotation, a forward-MPI hysteresis with the plant's true
//! parameters, a torque load). A new plant adds a module, a variant of
//! [`crate::scenario::PlantConfig`] and an implementation of [`PlantModel`].

pub mod cylinder;
pub mod pair;
pub mod reference;
pub mod soft_rotary;

use crate::error::SimConfigError;
use crate::metrics::MetricSpec;
use crate::rk4::{Diverged, Rk4};

/// A plant as the scenario run loop sees it (object safe: scenarios hold a
/// `Box<dyn PlantModel>`).
///
/// Names are fixed at construction; every slice argument has the length of
/// the matching name list (the run loop guarantees it; a plant may ignore
/// extra entries and treat missing ones as absent, but must not panic).
/// Signals are SI (Pa absolute, m, m/s, kg, rad).
pub trait PlantModel {
    /// Names of the true plant signals (logged on `/plant`, measurable by
    /// sensors, usable in metrics): valid log field names
    /// (`[A-Za-z_][A-Za-z0-9_]*`).
    fn signal_names(&self) -> &[&'static str];

    /// Writes the true signals at the present state into `out` (in
    /// [`signal_names`](Self::signal_names) order).
    fn read_signals(&self, out: &mut [f64]);

    /// Names of the commands the plant takes per tick (the valve fault
    /// targets), in the order of the `commands` of [`advance`](Self::advance).
    fn command_names(&self) -> &[&'static str];

    /// Names of the external loads (load-step fault targets).
    fn load_names(&self) -> &[&'static str];

    /// Nominal value of each load (N or N m), in [`load_names`](Self::load_names) order.
    fn nominal_loads(&self) -> Vec<f64>;

    /// Names of the supply pressures (supply-drop fault targets).
    fn supply_names(&self) -> &[&'static str];

    /// Nominal absolute pressure of each supply [Pa abs].
    fn nominal_supplies(&self) -> Vec<f64>;

    /// The atmosphere [Pa abs] a supply drops to when its gauge pressure
    /// goes to zero.
    fn atmosphere(&self) -> f64;

    /// Sets the loads and supply pressures for the next
    /// [`advance`](Self::advance) (the run loop passes the nominal values
    /// through the fault schedule every tick). Non-finite values are the
    /// plant's to handle (a NaN load makes the state NaN, which the
    /// integrator reports as divergence).
    fn set_boundary(&mut self, loads: &[f64], supplies: &[f64]);

    /// Names of the integrated state components (for the divergence
    /// message: which component became non-finite).
    fn state_names(&self) -> &[&'static str];

    /// The range `[min, max]` each command acts over (a command outside it
    /// saturates), in [`command_names`](Self::command_names) order: the
    /// bound a controller's output limits and a `stuck_valve` value are
    /// checked against.
    fn command_ranges(&self) -> Vec<[f64; 2]>;

    /// The range `[min, max]` each load may take (that of its nominal key),
    /// in [`load_names`](Self::load_names) order: the bound a `load_step`
    /// value is checked against.
    fn load_ranges(&self) -> Vec<[f64; 2]>;

    /// The width of each signal's physical range (signal unit), in
    /// [`signal_names`](Self::signal_names) order: a position the stroke, a
    /// pressure 0 to the supply, a rotation its angle range, a distance 0
    /// to its farthest value; `None` for a signal without a bound of its
    /// own (a velocity, an accumulated mass). The bound a `disturbance`
    /// amplitude on the signal's sensor is checked against (a spike wider
    /// than the whole range of the signal is not a disturbance of it).
    fn signal_spans(&self) -> Vec<Option<f64>>;

    /// The first state component outside its physical domain (an absolute
    /// pressure at or below 0 Pa), if any: the run loop ends the run as
    /// diverged, as for a non-finite state.
    fn outside_domain(&self) -> Option<OutsideDomain>;

    /// Checks that the RK4 step `h` (s) suits the plant (for example a lag
    /// time constant shorter than the step would make the explicit
    /// integration unstable); the error names the plant key (relative to
    /// `[plant]`). The default accepts any step.
    fn check_step(&self, h: f64) -> Result<(), SimConfigError> {
        let _ = h;
        Ok(())
    }

    /// Integrates one control period from time `t0` with `commands` held
    /// (see [`Rk4::advance`]). On [`Diverged`] the state stays at the last
    /// finite one.
    fn advance(&mut self, rk: &Rk4, t0: f64, commands: &[f64]) -> Result<(), Diverged>;

    /// Figures of merit the plant itself provides (for example the air mass
    /// drawn from the supply); the run loop adds them to the controller's.
    fn metrics(&self) -> Vec<MetricSpec> {
        Vec::new()
    }
}

/// A state component outside its physical domain
/// ([`PlantModel::outside_domain`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideDomain {
    /// Index in [`PlantModel::state_names`].
    pub component: usize,
    /// Its value.
    pub value: f64,
    /// The domain it left, for messages (`"an absolute pressure above 0 Pa"`).
    pub domain: &'static str,
}

/// The domain of an absolute pressure, for [`OutsideDomain::domain`].
pub const ABSOLUTE_PRESSURE: &str = "an absolute pressure above 0 Pa";

/// The first of `components` (indices into `state`) that is not above
/// 0 Pa: the check of [`PlantModel::outside_domain`] for absolute
/// pressures. NaN is not reported here (the integrator reports it).
pub(crate) fn non_positive_pressure(state: &[f64], components: &[usize]) -> Option<OutsideDomain> {
    components
        .iter()
        .find(|&&i| state.get(i).is_some_and(|&p| p <= 0.0))
        .map(|&i| OutsideDomain {
            component: i,
            value: state[i],
            domain: ABSOLUTE_PRESSURE,
        })
}

/// `commands[i]`, or NaN when the slice is too short (the plant then treats
/// the command as its NaN policy says).
#[inline]
pub(crate) fn command(commands: &[f64], i: usize) -> f64 {
    commands.get(i).copied().unwrap_or(f64::NAN)
}
