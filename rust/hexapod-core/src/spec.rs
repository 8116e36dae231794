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
//! Overrides are laid over a spec as a table of the same layout ([`PipelineSpec::overlay`]), or
//! as flat keywords ([`PipelineSpec::with_keywords`]): each keyword is the name of a value
//! field of `[action]`, `[timings]` or `[task]`, or `use_imu` (the one exception: `action.mode`
//! is `action_mode`), listed by [`keywords`]. When an overlay sets `timings.physics_dt_s` or
//! `timings.control_dt_s` but not `timings.substeps`, `substeps` follows their ratio.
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
//! assert_eq!(spec.timings.ticks_per_step, 10); // 10 servo commands a policy step (default 5)
//! let diff = spec.first_difference(&PipelineSpec::default());
//! assert!(diff.is_some_and(|d| d.contains("ticks_per_step")));
//! assert!(PipelineSpec::from_toml("[timings]\nticks = 5\n").is_err());
//!
//! // The text round-trips.
//! let again = PipelineSpec::from_toml(&spec.to_toml()?)?;
//! assert_eq!(again, spec);
//!
//! // Keywords are the field names; each default stays in its struct.
//! let fast = PipelineSpec::default().with_keywords([
//!     ("physics_dt_s", toml::Value::Float(0.004)),
//!     ("step_size_range_m", toml::Value::Array(vec![0.0.into(), 0.05.into()])),
//! ])?;
//! assert_eq!(fast.timings.substeps, 5); // 0.02 s / 0.004 s
//! assert_eq!(fast.action.step_size_range_m, (0.0, 0.05));
//! assert!(PipelineSpec::default().with_keywords([("step_size_range", 0.1.into())]).is_err());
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

/// The sections whose value fields are keywords, and `use_imu` at the top.
const KEYWORD_SECTIONS: [&str; 3] = ["action", "timings", "task"];

/// A keyword of [`PipelineSpec::with_keywords`] and the field it sets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecKeyword {
    /// The keyword (the field's name; `action_mode` for `action.mode`).
    pub name: String,
    /// The section of the field (`""` for `use_imu`).
    pub section: &'static str,
    /// The field's name in its section.
    pub field: String,
}

impl SpecKeyword {
    /// The field's dotted path (`action.step_size_range_m`).
    pub fn path(&self) -> String {
        if self.section.is_empty() {
            self.field.clone()
        } else {
            format!("{}.{}", self.section, self.field)
        }
    }
}

/// Every keyword: `use_imu`, then the fields of `[action]`, `[timings]` and `[task]`
/// ([`section_keywords`]). Read from the default spec's serialised fields, so that the list
/// cannot drift from the structs.
pub fn keywords() -> Vec<SpecKeyword> {
    let mut out = vec![SpecKeyword {
        name: "use_imu".into(),
        section: "",
        field: "use_imu".into(),
    }];
    out.extend(section_keywords(&KEYWORD_SECTIONS));
    out
}

/// The value fields of `sections` as keywords, each section's in alphabetical order; a
/// keyword is its field's name (`action_mode` for `action.mode`). `["cpg", "trajectory"]`
/// gives the controller's keywords of the bindings.
pub fn section_keywords(sections: &[&'static str]) -> Vec<SpecKeyword> {
    let mut out = Vec::new();
    let Ok(toml::Value::Table(spec)) = toml::Value::try_from(PipelineSpec::default()) else {
        return out;
    };
    for &section in sections {
        let Some(toml::Value::Table(fields)) = spec.get(section) else {
            continue;
        };
        for (field, value) in fields {
            if value.is_table() {
                continue;
            }
            let name = if section == "action" && field == "mode" {
                "action_mode".to_owned()
            } else {
                field.clone()
            };
            out.push(SpecKeyword {
                name,
                section,
                field: field.clone(),
            });
        }
    }
    out
}

impl PipelineSpec {
    /// This spec with `overrides` (a table of the spec's layout, any subset of its fields)
    /// laid over it, then validated. An unknown field or a value of the wrong type is refused
    /// with its dotted path, and `self` is unchanged. `timings.substeps` follows
    /// `control_dt_s / physics_dt_s` when either is overridden and it is not.
    pub fn overlay(&self, overrides: &toml::Table) -> Result<Self> {
        let spec = self.merged(overrides)?;
        spec.validate()?;
        Ok(spec)
    }

    /// [`Self::overlay`] without the final [`Self::validate`]: for a caller that checks only
    /// the part it uses (a controller checks its own parameters).
    pub fn merged(&self, overrides: &toml::Table) -> Result<Self> {
        let toml::Value::Table(mut base) =
            toml::Value::try_from(self).map_err(|e| Error::Toml(e.to_string()))?
        else {
            return Err(Error::Toml("the spec did not serialise to a table".into()));
        };
        let original = base.clone();
        merge(&mut base, overrides, "")?;
        let mut spec = match parse(base) {
            Ok(spec) => spec,
            Err(e) => return Err(name_the_field(&original, overrides).unwrap_or(e)),
        };
        let timings = overrides.get("timings").and_then(toml::Value::as_table);
        if let Some(t) = timings {
            let periods = t.contains_key("physics_dt_s") || t.contains_key("control_dt_s");
            if periods && !t.contains_key("substeps") {
                // The two periods' ratio only (a policy period of one tick): ticks_per_step
                // stays the spec's, which validate() checks under its own name.
                let s = spec.timings;
                let t = StepTimings::from_periods(s.physics_dt_s, s.control_dt_s, s.control_dt_s)?;
                spec.timings.substeps = t.substeps;
            }
        }
        Ok(spec)
    }

    /// This spec with flat keywords ([`keywords`]) laid over it ([`Self::overlay`]). An
    /// unknown keyword is refused with the list of the known ones.
    pub fn with_keywords<K: AsRef<str>>(
        &self,
        values: impl IntoIterator<Item = (K, toml::Value)>,
    ) -> Result<Self> {
        let known = keywords();
        let spec = self.with_fields(&known, values)?;
        spec.validate().map_err(|e| in_keywords(e, &known))?;
        Ok(spec)
    }

    /// This spec with the keywords `values`, each one of `known`, laid over it
    /// ([`Self::merged`]: not validated as a whole). An unknown keyword is refused with the
    /// list of `known`, and an error names the keyword rather than the field's path.
    pub fn with_fields<K: AsRef<str>>(
        &self,
        known: &[SpecKeyword],
        values: impl IntoIterator<Item = (K, toml::Value)>,
    ) -> Result<Self> {
        let mut table = toml::Table::new();
        for (name, value) in values {
            let name = name.as_ref();
            let Some(k) = known.iter().find(|k| k.name == name) else {
                let names: Vec<&str> = known.iter().map(|k| k.name.as_str()).collect();
                return Err(Error::InvalidConfig {
                    field: name.into(),
                    reason: format!(
                        "{name} is not a keyword of the spec: allowed {}",
                        names.join(", ")
                    ),
                });
            };
            if k.section.is_empty() {
                table.insert(k.field.clone(), value);
            } else {
                let section = table
                    .entry(k.section)
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                if let toml::Value::Table(t) = section {
                    t.insert(k.field.clone(), value);
                }
            }
        }
        self.merged(&table).map_err(|e| in_keywords(e, known))
    }

    /// The value of every keyword ([`keywords`]) in this spec, in its order.
    pub fn keyword_values(&self) -> Result<Vec<(String, toml::Value)>> {
        let spec = toml::Value::try_from(self).map_err(|e| Error::Toml(e.to_string()))?;
        let mut out = Vec::new();
        for k in keywords() {
            let v = if k.section.is_empty() {
                spec.get(&k.field)
            } else {
                spec.get(k.section).and_then(|s| s.get(&k.field))
            };
            if let Some(v) = v {
                out.push((k.name, v.clone()));
            }
        }
        Ok(out)
    }
}

/// `e` with a field's dotted path (`action.mode`, `action.step_size_range_m[1]`) replaced
/// by the keyword that sets it (`action_mode`, `step_size_range_m[1]`), since keywords are
/// what the caller gave.
pub fn in_keywords(e: Error, known: &[SpecKeyword]) -> Error {
    // The keyword of a dotted path, and its renaming.
    let rename = |field: &str| {
        known.iter().find_map(|k| {
            let path = k.path();
            let rest = field.strip_prefix(path.as_str())?;
            (rest.is_empty() || rest.starts_with('['))
                .then(|| (path, format!("{}{rest}", k.name), k.name.clone()))
        })
    };
    match e {
        Error::InvalidConfig { field, reason } => match rename(&field) {
            Some((path, field, name)) => Error::InvalidConfig {
                field,
                reason: replace_path(&reason, &path, &name),
            },
            None => Error::InvalidConfig { field, reason },
        },
        Error::OutOfRange {
            field,
            value,
            min,
            max,
        } => Error::OutOfRange {
            field: rename(&field).map_or(field, |(_, f, _)| f),
            value,
            min,
            max,
        },
        other => other,
    }
}

/// `text` with every whole occurrence of the dotted path `path` replaced by `name`: one not
/// inside a longer name or path (`timings.substeps` in `timings.substeps_x` or
/// `a.timings.substeps` stays).
fn replace_path(text: &str, path: &str, name: &str) -> String {
    let name_char = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(path) {
        let (before, after) = (&rest[..i], &rest[i + path.len()..]);
        // A longer path goes on with `.name`; a full stop ends a sentence.
        let longer = after.starts_with(name_char)
            || after
                .strip_prefix('.')
                .is_some_and(|a| a.starts_with(name_char));
        let whole = !before.ends_with(|c| name_char(c) || c == '.') && !longer;
        out.push_str(before);
        out.push_str(if whole { name } else { path });
        rest = after;
    }
    out.push_str(rest);
    out
}

/// Lays `top` over `base`: tables merge field by field, any other value replaces the field's
/// value if it has the field's type (an integer where a float is: the float), else an error
/// names the field's dotted path. A field `base` does not have is left for the parser to
/// refuse.
fn merge(base: &mut toml::Table, top: &toml::Table, path: &str) -> Result<()> {
    for (k, v) in top {
        let p = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t, &p)?,
            (Some(old), new) => *old = typed(old, new, &p)?,
            (None, new) => {
                base.insert(k.clone(), new.clone());
            }
        }
    }
    Ok(())
}

fn parse(table: toml::Table) -> Result<PipelineSpec> {
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| Error::Toml(e.message().to_owned()))
}

/// The error of the first field of `overrides` that the parser refuses alone over `base`,
/// naming its dotted path (a parser's message, such as an unknown variant, names none).
fn name_the_field(base: &toml::Table, overrides: &toml::Table) -> Option<Error> {
    let mut leaves = Vec::new();
    collect_leaves(overrides, &mut Vec::new(), &mut leaves);
    for (keys, value) in leaves {
        let mut one = value.clone();
        for k in keys.iter().rev() {
            let mut t = toml::Table::new();
            t.insert(k.clone(), one);
            one = toml::Value::Table(t);
        }
        let mut b = base.clone();
        if let toml::Value::Table(one) = one {
            if merge(&mut b, &one, "").is_err() {
                continue;
            }
        }
        if let Err(e) = parse(b) {
            let path = keys.join(".");
            let why = match e {
                Error::Toml(m) => m,
                other => other.to_string(),
            };
            return Some(Error::InvalidConfig {
                field: path.clone(),
                reason: format!("{path} = {value}: {}", why.trim()),
            });
        }
    }
    None
}

fn collect_leaves(
    t: &toml::Table,
    keys: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, toml::Value)>,
) {
    for (k, v) in t {
        keys.push(k.clone());
        match v {
            toml::Value::Table(inner) => collect_leaves(inner, keys, out),
            leaf => out.push((keys.clone(), leaf.clone())),
        }
        keys.pop();
    }
}

/// `new` in the type of `old` (the field at `path`), or the error naming both.
fn typed(old: &toml::Value, new: &toml::Value, path: &str) -> Result<toml::Value> {
    use toml::Value as V;
    let wrong = || Error::InvalidConfig {
        field: path.into(),
        reason: format!("{path} = {new}: expected {}", describe(old)),
    };
    match (old, new) {
        (V::Float(_), V::Integer(i)) => Ok(V::Float(*i as f64)),
        (V::Array(a), V::Array(b)) => {
            if a.len() != b.len() {
                return Err(wrong());
            }
            a.iter()
                .zip(b)
                .enumerate()
                .map(|(i, (x, y))| typed(x, y, &format!("{path}[{i}]")))
                .collect::<Result<Vec<_>>>()
                .map(V::Array)
        }
        (a, b) if std::mem::discriminant(a) == std::mem::discriminant(b) => Ok(b.clone()),
        _ => Err(wrong()),
    }
}

/// A field's type, for errors: `a float`, `2 floats`, ….
fn describe(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(_) => "a number".into(),
        toml::Value::Integer(_) => "an integer".into(),
        toml::Value::Boolean(_) => "a bool".into(),
        toml::Value::String(_) => "a string".into(),
        toml::Value::Array(a) => match a.first() {
            Some(x) => format!("{} values, each {}", a.len(), describe(x)),
            None => "an empty list".into(),
        },
        toml::Value::Table(_) => "a table".into(),
        toml::Value::Datetime(_) => "a date".into(),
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
    fn keywords_are_the_engine_sections_value_fields() {
        let names: Vec<String> = keywords().into_iter().map(|k| k.name).collect();
        for n in [
            "use_imu",
            "action_mode",
            "step_size_range_m",
            "frequency_range_hz",
            "gait_hysteresis",
            "physics_dt_s",
            "control_dt_s",
            "ticks_per_step",
            "substeps",
            "w_velocity",
            "fall_height_m",
            "stall_torque_nm",
        ] {
            assert!(names.iter().any(|x| x == n), "{n} missing from {names:?}");
        }
        assert!(
            !names.iter().any(|x| x == "posture" || x == "mode"),
            "{names:?}"
        );
        let values = PipelineSpec::default().keyword_values().unwrap();
        assert_eq!(values.len(), names.len());
    }

    #[test]
    fn an_overlay_sets_what_it_names_and_keeps_the_rest() {
        let d = PipelineSpec::default();
        let s = d
            .with_keywords([
                ("action_mode", toml::Value::from("shared")),
                ("w_velocity", toml::Value::from(2)),
                ("use_imu", toml::Value::from(true)),
            ])
            .unwrap();
        assert_eq!(s.action.mode, ActionMode::Shared);
        assert_eq!(s.task.w_velocity, 2.0);
        assert!(s.use_imu);
        assert_eq!(s.action.step_size_range_m, d.action.step_size_range_m);
        assert_eq!(s.cpg, d.cpg);
        // control_dt_s alone: substeps follows; ticks_per_step stays.
        let s = d
            .with_keywords([("control_dt_s", toml::Value::from(0.01))])
            .unwrap();
        // 0.01 s / 2.5 ms.
        assert_eq!((s.timings.substeps, s.timings.ticks_per_step), (4, 5));
        let mut t = toml::Table::new();
        t.insert("cpg".into(), toml::toml! { alpha = 20.0 }.into());
        assert_eq!(d.overlay(&t).unwrap().cpg.alpha, 20.0);
    }

    #[test]
    fn a_path_in_a_message_is_renamed_only_where_it_stands_whole() {
        let r = |t: &str| replace_path(t, "timings.substeps", "substeps");
        assert_eq!(
            r("timings.substeps (5) must be timings.substeps_x or a.timings.substeps"),
            "substeps (5) must be timings.substeps_x or a.timings.substeps"
        );
        assert_eq!(
            r("[timings.substeps]: timings.substeps.x, timings.substeps."),
            "[substeps]: timings.substeps.x, substeps."
        );
        assert_eq!(r("no path here"), "no path here");
    }

    #[test]
    fn an_overlay_refuses_unknown_fields_wrong_types_and_bad_ratios() {
        let d = PipelineSpec::default();
        let refused = |name: &str, value: toml::Value| {
            d.with_keywords([(name, value)]).unwrap_err().to_string()
        };
        let e = refused("step_size_range", toml::Value::from(0.1));
        assert!(
            e.contains("step_size_range is not a keyword") && e.contains("step_size_range_m"),
            "{e}"
        );
        let e = refused("gait_hysteresis", toml::Value::from("0.1"));
        assert!(
            e.contains("gait_hysteresis: gait_hysteresis = \"0.1\": expected a number"),
            "{e}"
        );
        let e = refused("action_mode", toml::Value::from("sideways"));
        assert!(
            e.contains("action_mode: action_mode = \"sideways\": unknown variant"),
            "{e}"
        );
        let e = refused("control_dt_s", toml::Value::from(0.003));
        assert!(e.contains("whole multiple"), "{e}");
        let e = refused(
            "step_size_range_m",
            toml::Value::Array(vec![0.0.into(), 0.5.into()]),
        );
        // Keywords name the keyword (and its index), the overlay the spec's dotted path.
        assert!(e.contains("step_size_range_m[1] = 0.5 is out of"), "{e}");
        assert!(!e.contains("action."), "{e}");
        let mut t = toml::Table::new();
        t.insert("cpg".into(), toml::toml! { alfa = 20.0 }.into());
        assert!(d.overlay(&t).unwrap_err().to_string().contains("alfa"));
        let mut t = toml::Table::new();
        t.insert("action".into(), toml::toml! { mode = 5 }.into());
        let e = d.overlay(&t).unwrap_err().to_string();
        assert!(e.contains("action.mode = 5: expected a string"), "{e}");
    }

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
        assert!(e.contains("action.step_size_range_m[1]"), "{e}");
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
