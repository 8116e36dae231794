//! The pipeline spec: one serialisable description of everything between a policy's action
//! and the servo goals, the same in the simulation and on the robot. Every default lives in
//! the structs it gathers (`Default` of each), so the spec's defaults are written once.
//!
//! TOML layout (every table and field optional; a missing one takes its default; an unknown
//! one is refused):
//!
//! ```toml
//! use_imu = false
//! [cpg]         # crate::cpg::CpgParams: variant, alpha, mu_a, mu_c, integrator, ...
//! [trajectory]  # crate::trajectory::TrajectoryParams: max_step_height_m, stance_profile, ...
//! [limits]      # crate::controller::CommandLimits: max_step_size_m, frequency_range_hz
//! [estimator]   # crate::estimate::EstimatorParams: contact_height_m, contact_speed_m_s, max_femur_lift_load
//! [action]      # crate::action::ActionSpec: mode, step_size_range_m, ... gait_hysteresis
//! [servo]       # crate::servo::ServoParams: speed_scale, min_speed_units
//! [timings]     # crate::engine::StepTimings: control_dt_s, physics_dt_s, ticks_per_step, substeps
//! [task]        # crate::engine::TaskParams: reward weights and widths, fall test
//! ```
//!
//! [`PipelineSpec::validate`] checks each part and that the action table's ranges fit inside
//! the command limits. [`PipelineSpec::first_difference`] names the first field where two
//! specs disagree: the robot refuses a policy whose spec differs from its own config there.
//!
//! ```
//! use hexapod_core::spec::PipelineSpec;
//!
//! // Fields left out keep their defaults; unknown fields are refused.
//! let spec = PipelineSpec::from_toml("[timings]\nticks_per_step = 10\n")?;
//! spec.validate()?;
//! assert_eq!(spec.timings.ticks_per_step, 10); // the default: 5 ticks of 0.02 s
//! let diff = spec.first_difference(&PipelineSpec::default());
//! assert!(diff.is_some_and(|d| d.contains("ticks_per_step")));
//! assert!(PipelineSpec::from_toml("[timings]\nticks = 5\n").is_err());
//!
//! // The text round-trips.
//! let again = PipelineSpec::from_toml(&spec.to_toml()?)?;
//! assert_eq!(again, spec);
//! # Ok::<(), hexapod_core::Error>(())
//! ```

use crate::action::ActionSpec;
use crate::controller::{CommandLimits, Controller, ControllerParams};
use crate::cpg::CpgParams;
use crate::engine::{EngineParams, StepTimings, TaskParams};
use crate::error::{Error, Result};
use crate::estimate::EstimatorParams;
use crate::kinematics::RobotGeometry;
use crate::servo::{ServoMap, ServoParams};
use crate::trajectory::TrajectoryParams;
use serde::{Deserialize, Serialize};

/// Everything from the action to the servo goals (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineSpec {
    /// Whether the observation carries the IMU block.
    pub use_imu: bool,
    /// The CPG network.
    pub cpg: CpgParams,
    /// The foot-trajectory generator.
    pub trajectory: TrajectoryParams,
    /// The command limits.
    pub limits: CommandLimits,
    /// The proprioceptive state estimate (contact, leg odometry) of the observation.
    pub estimator: EstimatorParams,
    /// The action table.
    pub action: ActionSpec,
    /// The servo speed encoding.
    pub servo: ServoParams,
    /// Physics, control and policy periods.
    pub timings: StepTimings,
    /// The simulated task (reward, fall test); the robot ignores it.
    pub task: TaskParams,
}

impl PipelineSpec {
    /// The controller's parameters.
    pub fn controller_params(&self) -> ControllerParams {
        ControllerParams {
            cpg: self.cpg,
            trajectory: self.trajectory,
            limits: self.limits,
            estimator: self.estimator,
        }
    }

    /// The policy-step engine's parameters.
    pub fn engine_params(&self) -> EngineParams {
        EngineParams {
            action: self.action,
            timings: self.timings,
            task: self.task,
            use_imu: self.use_imu,
        }
    }

    /// A controller of `geometry` with this spec's parameters and servo encoding.
    pub fn controller(&self, geometry: &RobotGeometry) -> Result<Controller> {
        let mut servos = ServoMap::for_geometry(geometry);
        servos.params = self.servo;
        Controller::new(geometry.clone(), servos, self.controller_params())
    }

    /// Checks every part, and that the action table fits inside the command limits.
    pub fn validate(&self) -> Result<()> {
        let controller = self.controller(&RobotGeometry::paper())?;
        self.engine_params().validate(&controller)
    }

    /// Parses and validates a spec from TOML.
    pub fn from_toml(text: &str) -> Result<Self> {
        let spec: PipelineSpec = toml::from_str(text).map_err(|e| Error::Toml(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    /// The spec as TOML, every field written out.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Toml(e.to_string()))
    }

    /// The first field (dotted path) where `self` and `other` differ, with both values; `None`
    /// if they are equal.
    pub fn first_difference(&self, other: &PipelineSpec) -> Option<String> {
        let a = toml::Value::try_from(self).ok()?;
        let b = toml::Value::try_from(other).ok()?;
        difference("", &a, &b)
    }
}

fn difference(path: &str, a: &toml::Value, b: &toml::Value) -> Option<String> {
    match (a, b) {
        (toml::Value::Table(x), toml::Value::Table(y)) => {
            for (k, va) in x {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match y.get(k) {
                    Some(vb) => {
                        if let Some(d) = difference(&p, va, vb) {
                            return Some(d);
                        }
                    }
                    None => return Some(format!("{p}: {va} against nothing")),
                }
            }
            None
        }
        _ if a == b => None,
        _ => Some(format!("{path}: {a} against {b}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::ActionMode;

    #[test]
    fn round_trips_through_toml_and_defaults_are_the_parts_defaults() {
        let d = PipelineSpec::default();
        assert_eq!(d.engine_params(), EngineParams::default());
        assert_eq!(d.controller_params(), ControllerParams::default());
        let text = d.to_toml().unwrap();
        assert_eq!(PipelineSpec::from_toml(&text).unwrap(), d);
        assert_eq!(PipelineSpec::from_toml("").unwrap(), d);
        let s = PipelineSpec::from_toml("[action]\nmode = \"shared\"\n").unwrap();
        assert_eq!(s.action.mode, ActionMode::Shared);
        assert_eq!(s.action.step_size_range_m, d.action.step_size_range_m);
    }

    #[test]
    fn refuses_unknown_fields_and_ranges_outside_the_limits() {
        let e = PipelineSpec::from_toml("[action]\nstep_size_range = [0.0, 0.1]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("step_size_range"), "{e}");
        let e = PipelineSpec::from_toml("[action]\nstep_size_range_m = [0.0, 0.5]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("action.step_size_range[1]"), "{e}");
        let e = PipelineSpec::from_toml("[cpg]\nalpha = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("alpha"), "{e}");
        assert!(PipelineSpec::from_toml("[timings]\nsubsteps = 0\n").is_err());
    }

    #[test]
    fn names_the_first_difference() {
        let a = PipelineSpec::default();
        let mut b = a;
        assert_eq!(a.first_difference(&b), None);
        b.action.frequency_range_hz = (0.5, 1.5);
        let d = a.first_difference(&b).unwrap();
        assert!(d.starts_with("action.frequency_range_hz"), "{d}");
        b = a;
        b.cpg.alpha = 10.0;
        assert!(a.first_difference(&b).unwrap().starts_with("cpg.alpha"));
    }
}
