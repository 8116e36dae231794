//! # hexapod-core
//!
//! The locomotion core of a six-legged robot, after K. Helal, A. Albadin, C. Albitar,
//! M. Alsaba, "Workspace trajectory generation with smooth gait transition using CPG-based
//! locomotion control for hexapod robot", Heliyon 10 (2024) e31847.
//!
//! A high-level [`controller::Command`] (gait, per-leg step size and step height,
//! direction of travel, turn, frequency) goes through
//! [`cpg`] (eq. 15–19) → [`trajectory`] (eq. 20–25) → [`kinematics`] (eq. 5–11 and the leg
//! Jacobian) → [`servo`] (AX-12A goal position and moving speed), one allocation-free
//! [`controller::Controller::tick`] at a time.
//!
//! ## Conventions (one frame for the whole project)
//! - SI units everywhere: metres, radians, seconds; frequencies in Hz.
//! - Body frame: origin at the body centre at hip height, **x forward, y left, z up**
//!   (right-handed, as ROS REP 103). The paper's eq. (25) moves a foot along
//!   `(sin δ, cos δ)`, so its `δ = 0` walks along its +y. Here a direction of travel `δ`
//!   is measured from +x towards +y and a foot moves along `(cos δ, sin δ)`: `δ = 0` walks
//!   forward, `δ = π/2` walks left. `δ_paper = π/2 − δ` with the paper's y as our x.
//! - Legs, numbered 1..6 in the paper and indexed 0..5 here, go around the body:
//!   1 left-front, 2 left-middle, 3 left-rear, 4 right-rear, 5 right-middle, 6 right-front
//!   ([`LEG_NAMES`]), so {1,3,5} and {2,4,6} are the tripods and the Rice gait pairs
//!   (1,4), (2,5), (3,6) (docs/paper.md, "Legs and gaits (Table 2)").
//! - Joints per leg: coxa (θ1, about the vertical), femur (θ2) and tibia (θ3), as Table 1;
//!   `θ2 > 0` raises the femur and `θ3 ≤ 0` puts the knee above the hip–foot line.
//!
//! ## Determinism
//! Transcendental functions come from the `libm` crate (a pure-Rust port of musl's libm),
//! not the platform's C library, and no operation is fused or reordered by the compiler, so
//! the same command script yields the same bits on every platform (the golden test).
//!
//! ## Where this code departs from the printed paper
//! Each departure is documented where it is made; in short: eq. (19) is second order
//! (typo), eq. (9)–(10) use the horizontal reach instead of dividing by `cos(θ0 + θ1)`,
//! eq. (12)–(14) are replaced by the analytic Jacobian of eq. (5), the sign of `Δr` in
//! eq. (23) is taken from the phase (`sign cos θ`) so amplitude and offset changes cannot
//! flip it, eq. (23)'s stance profile is printed cubic or linear by option, and below 5 mm of
//! amplitude eq. (21)'s step-height ratio blends towards the commanded one, so a stop lowers
//! the feet instead of dropping them; the ψ ramp lasts one period of the frequency in force;
//! Table 1's twist π/2 belongs to joint 2, not 3. `docs/paper.md` lists them all.

pub mod action;
pub mod analysis;
pub mod angle;
pub mod controller;
pub mod cpg;
pub mod engine;
pub mod error;
pub mod estimate;
pub mod files;
pub mod gait;
pub mod kinematics;
pub mod observation;
pub mod policy;
pub mod script;
pub mod servo;
pub mod spec;
pub mod trajectory;

pub use error::{Error, Result};

/// Number of legs.
pub const NUM_LEGS: usize = 6;
/// Joints per leg (coxa, femur, tibia).
pub const JOINTS_PER_LEG: usize = 3;
/// Number of joints (and servos).
pub const NUM_JOINTS: usize = NUM_LEGS * JOINTS_PER_LEG;

/// Leg names in index order (see the crate's conventions).
pub const LEG_NAMES: [&str; NUM_LEGS] = ["LF", "LM", "LR", "RR", "RM", "RF"];
/// Joint names within a leg.
pub const JOINT_NAMES: [&str; JOINTS_PER_LEG] = ["coxa", "femur", "tibia"];
