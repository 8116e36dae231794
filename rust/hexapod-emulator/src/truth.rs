//! The emulator's ground-truth servo: a physical model of an AX-12A driving one leg joint,
//! independent of the simulation's servo model (it shares no code with
//! `ax12::Ax12Motion`, the simulated servos or the MuJoCo actuators), so that
//! comparing the simulation with the emulated robot is not comparing a model with itself.
//!
//! Each servo is two bodies: the motor side (the rotor's inertia reflected through the
//! 254:1 gear, with static, Coulomb and viscous friction) and the leg side (the inertia of
//! the links it carries and their gravity load, both from the pose of the whole leg and the
//! geometry), joined by a stiff gear train with backlash. The firmware is modelled as the
//! e-manual describes it: the goal is approached along a profile at the moving speed, the
//! drive is zero inside the compliance margin, starts at the punch and rises over the
//! compliance slope to the torque limit; the motor's torque falls with speed along its
//! back-EMF line, whose ends (stall torque, no-load speed) scale with the supply voltage.
//! The potentiometer reads the output shaft (the leg side) quantised to ticks with noise,
//! and the firmware closes its loop on that reading. Every servo has its own mounting
//! offset and sign (what `hexapod calibrate` must find).
//!
//! Optionally ([`TruthBus::set_thermal`], `hexapod emulate --thermal`), each servo's winding
//! heats by its copper loss and cools towards the ambient ([`ThermalParams`]), and its
//! Present Temperature reports it.
//!
//! The parameters come from a TOML file (`hexapod emulate --truth FILE`, [`TruthParams`]);
//! the defaults and their sources are listed on each field. Unknown keys are refused, and
//! every value is checked against its range, naming the field.

mod model;
mod params;
#[cfg(test)]
mod tests;
mod thermal;

pub use model::{Drive, Hand, Reading, TruthBus, MAX_ADVANCE_S, TRAVEL_SLACK_RAD, TRUTH_DT_S};
pub use params::{TruthError, TruthParams};
pub use thermal::{Thermal, ThermalParams, MIN_SCALED_TIME_CONSTANT_S};
