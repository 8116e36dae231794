//! A trained policy (an MLP exported by `train/export.py`) run without Python.
//!
//! # File format: `hexapod-policy`, version 1
//! A [safetensors](https://github.com/huggingface/safetensors) file (8-byte little-endian
//! header length, a JSON header, raw little-endian tensor data) holding:
//!
//! | tensor | dtype | shape | meaning |
//! |---|---|---|---|
//! | `obs_mean` | F64 or F32 | `[obs_dim]` | running mean of the observation (SB3 `VecNormalize.obs_rms.mean`) |
//! | `obs_var` | F64 or F32 | `[obs_dim]` | running variance (`obs_rms.var`) |
//! | `layer.{i}.weight` | F32 or F64 | `[out, in]` | weights of layer `i` (torch's `nn.Linear` layout), `i = 0, 1, …` |
//! | `layer.{i}.bias` | F32 or F64 | `[out]` | its bias |
//!
//! and these metadata strings:
//!
//! | key | values | meaning |
//! |---|---|---|
//! | `format` | `hexapod-policy` | identifies the file |
//! | `version` | `1` | this layout |
//! | `activation` | `tanh` or `relu` | after every layer but the last |
//! | `output` | `clip` or `tanh` | applied to the last layer: clip to [-1, 1] (PPO's mean action) or tanh (SAC's squashed mean) |
//! | `obs_clip` | a number | the normalised observation is clipped to ±`obs_clip` |
//! | `obs_epsilon` | a number | `obs_norm = (obs − mean) / sqrt(var + epsilon)` |
//! | `data_crc32` | 8 hex digits | CRC-32 (IEEE, as zlib's `crc32`) of the data section: every byte after the JSON header ([`data_checksum`]) |
//!
//! Checks when a file is read: the checksum, every tensor's dtype and shape, every value
//! finite (`obs_var` ≥ 0), and no layer able to overflow: with the normalised observation
//! bounded by `obs_clip`, a bound on every layer's output (the sum of |weight| times the
//! input bound, plus |bias|) must stay finite, so [`Policy::act`] can never produce NaN
//! or infinity from a finite observation.
//!
//! Other metadata (`pipeline_spec`, `env_id`, `algo`, `source`, …) is kept and readable
//! with [`Policy::metadata`]. `pipeline_spec` is the one record of how the policy acts and
//! observes: the robot runtime takes the action table, the observation and the policy
//! period from it, and the simulated env is built from it (`HexapodCPGEnv(spec=…)`). Files
//! written before it was the only carrier also hold `env_kwargs` (the training env's
//! keywords as JSON); nothing reads it. The action is always in [-1, 1], the environment's
//! action space.
//!
//! [`Policy::act`] does not allocate: every layer writes into a buffer owned by the policy.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector};
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::error::{Error, Result};

/// The `format` metadata value of a policy file.
pub const FORMAT: &str = "hexapod-policy";
/// The version of the format this code reads.
pub const VERSION: &str = "1";

/// Nonlinearity between hidden layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// `tanh` (SB3's default for PPO).
    Tanh,
    /// `max(0, x)` (SB3's default for SAC).
    Relu,
}

/// What turns the last layer into an action in [-1, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// Clip to [-1, 1] (a Gaussian policy's mean).
    Clip,
    /// `tanh` (a squashed Gaussian's mean).
    Tanh,
}

#[derive(Debug, Clone)]
struct Layer {
    weight: DMatrix<f64>,
    bias: DVector<f64>,
    out: DVector<f64>,
}

/// An MLP policy with its observation normalisation (see the module doc for the file).
#[derive(Debug, Clone)]
pub struct Policy {
    mean: DVector<f64>,
    inv_std: DVector<f64>,
    obs_clip: f64,
    input: DVector<f64>,
    layers: Vec<Layer>,
    activation: Activation,
    output: Output,
    metadata: HashMap<String, String>,
}

/// The metadata key of the data checksum.
pub const CHECKSUM_KEY: &str = "data_crc32";

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320: zlib's `crc32`) of `data`, as the
/// 8 lower-case hex digits a policy file's `data_crc32` holds.
pub fn data_checksum(data: &[u8]) -> String {
    /// The reflected IEEE polynomial.
    const POLY: u32 = 0xEDB8_8320;
    let mut crc = u32::MAX;
    for byte in data {
        crc ^= u32::from(*byte);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (POLY & mask);
        }
    }
    format!("{:08x}", !crc)
}

/// The data section of a safetensors file: the bytes after the 8-byte header length and the
/// header.
fn data_section(bytes: &[u8]) -> Option<&[u8]> {
    let len: [u8; 8] = bytes.get(..8)?.try_into().ok()?;
    let n = usize::try_from(u64::from_le_bytes(len)).ok()?;
    bytes.get(8usize.checked_add(n)?..)
}

fn bad(path: &str, reason: impl Into<String>) -> Error {
    Error::InvalidConfig {
        field: format!("policy file {path}"),
        reason: reason.into(),
    }
}

fn values(path: &str, name: &str, view: &TensorView<'_>) -> Result<Vec<f64>> {
    let data = view.data();
    match view.dtype() {
        Dtype::F64 => Ok(data
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
            .collect()),
        Dtype::F32 => Ok(data
            .chunks_exact(4)
            .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
            .collect()),
        other => Err(bad(
            path,
            format!("tensor {name} has dtype {other:?}, expected F32 or F64"),
        )),
    }
}

impl Policy {
    /// Reads a policy file.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let p = path.as_ref().display().to_string();
        let bytes = crate::files::read_limited(path.as_ref(), crate::files::MAX_POLICY_BYTES)
            .map_err(|e| Error::Io {
                path: p.clone(),
                reason: e.to_string(),
            })?;
        Self::from_bytes(&bytes, &p)
    }

    /// Parses a policy file's bytes; `origin` names it in errors.
    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Self> {
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| bad(origin, format!("not a safetensors file: {e}")))?;
        let metadata: HashMap<String, String> = header.metadata().clone().unwrap_or_default();
        let tensors = SafeTensors::deserialize(bytes)
            .map_err(|e| bad(origin, format!("not a safetensors file: {e}")))?;
        let meta = |key: &str| -> Result<&str> {
            metadata
                .get(key)
                .map(String::as_str)
                .ok_or_else(|| bad(origin, format!("metadata {key:?} is missing")))
        };
        if meta("format")? != FORMAT {
            return Err(bad(
                origin,
                format!("format = {:?}, expected {FORMAT:?}", meta("format")?),
            ));
        }
        if meta("version")? != VERSION {
            return Err(bad(
                origin,
                format!(
                    "version = {:?}; this build reads version {VERSION}",
                    meta("version")?
                ),
            ));
        }
        let activation = match meta("activation")? {
            "tanh" => Activation::Tanh,
            "relu" => Activation::Relu,
            other => {
                return Err(bad(
                    origin,
                    format!("activation = {other:?}, expected tanh or relu"),
                ))
            }
        };
        let output = match meta("output")? {
            "clip" => Output::Clip,
            "tanh" => Output::Tanh,
            other => {
                return Err(bad(
                    origin,
                    format!("output = {other:?}, expected clip or tanh"),
                ))
            }
        };
        let number = |key: &str| -> Result<f64> {
            let s = meta(key)?;
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
                _ => Err(bad(
                    origin,
                    format!("{key} = {s:?}, expected a positive number"),
                )),
            }
        };
        let want = meta(CHECKSUM_KEY)?;
        let got = data_section(bytes).map(data_checksum).unwrap_or_default();
        if want != got {
            return Err(bad(
                origin,
                format!("{CHECKSUM_KEY} = {want:?} but the data's is {got:?}: the file is damaged"),
            ));
        }
        let obs_clip = number("obs_clip")?;
        let epsilon = number("obs_epsilon")?;
        let tensor = |name: &str| -> Result<(Vec<usize>, Vec<f64>)> {
            let view = tensors
                .tensor(name)
                .map_err(|_| bad(origin, format!("tensor {name} is missing")))?;
            Ok((view.shape().to_vec(), values(origin, name, &view)?))
        };
        let (mean_shape, mean) = tensor("obs_mean")?;
        let (var_shape, var) = tensor("obs_var")?;
        if mean_shape.len() != 1 || var_shape != mean_shape {
            return Err(bad(
                origin,
                format!("obs_mean {mean_shape:?} and obs_var {var_shape:?} must be equal vectors"),
            ));
        }
        if let Some(v) = var.iter().find(|v| !(**v >= 0.0 && v.is_finite())) {
            return Err(bad(
                origin,
                format!("obs_var holds {v}, expected finite values ≥ 0"),
            ));
        }
        if let Some(v) = mean.iter().find(|v| !v.is_finite()) {
            return Err(bad(
                origin,
                format!("obs_mean holds {v}, expected finite values"),
            ));
        }
        // A bound on every entry of the layer's input: the clipped observation, then each
        // layer's output bound (tanh bounds it by 1).
        let mut bound = obs_clip;
        let obs_dim = mean.len();
        let mut layers = Vec::new();
        let mut width = obs_dim;
        while tensors
            .tensor(&format!("layer.{}.weight", layers.len()))
            .is_ok()
        {
            let i = layers.len();
            let (w_shape, w) = tensor(&format!("layer.{i}.weight"))?;
            let (b_shape, b) = tensor(&format!("layer.{i}.bias"))?;
            if w_shape.len() != 2 || w_shape[1] != width || b_shape != [w_shape[0]] {
                return Err(bad(
                    origin,
                    format!(
                        "layer.{i}: weight {w_shape:?} and bias {b_shape:?} do not take {width} inputs"
                    ),
                ));
            }
            if let Some(v) = w.iter().chain(b.iter()).find(|v| !v.is_finite()) {
                return Err(bad(origin, format!("layer.{i} holds {v}")));
            }
            let rows = w_shape[0];
            let out_bound = (0..rows)
                .map(|r| {
                    let row = &w[r * width..(r + 1) * width];
                    row.iter().map(|x| x.abs() * bound).sum::<f64>() + b[r].abs()
                })
                .fold(0.0, f64::max);
            if !out_bound.is_finite() {
                return Err(bad(
                    origin,
                    format!(
                        "layer.{i} can overflow: its outputs are bounded only by {out_bound} \
                         for inputs within ±{bound}"
                    ),
                ));
            }
            bound = match activation {
                Activation::Tanh => out_bound.min(1.0),
                Activation::Relu => out_bound,
            };
            layers.push(Layer {
                weight: DMatrix::from_row_slice(rows, width, &w),
                bias: DVector::from_vec(b),
                out: DVector::zeros(rows),
            });
            width = rows;
        }
        if layers.is_empty() {
            return Err(bad(origin, "no layer.0.weight: the file holds no network"));
        }
        Ok(Self {
            mean: DVector::from_vec(mean),
            inv_std: DVector::from_iterator(
                obs_dim,
                var.iter().map(|v| 1.0 / libm::sqrt(v + epsilon)),
            ),
            obs_clip,
            input: DVector::zeros(obs_dim),
            layers,
            activation,
            output,
            metadata,
        })
    }

    /// Length of the observation the policy takes.
    pub fn obs_dim(&self) -> usize {
        self.mean.len()
    }

    /// Length of the action it returns.
    pub fn action_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out.len())
    }

    /// A metadata string of the file (`env_id`, `pipeline_spec`, `algo`, …).
    pub fn metadata(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(String::as_str)
    }

    /// All metadata of the file.
    pub fn metadata_map(&self) -> &HashMap<String, String> {
        &self.metadata
    }

    /// The action in [-1, 1] for an observation, written into `action`; no allocation.
    pub fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        if obs.len() != self.obs_dim() {
            return Err(Error::InvalidConfig {
                field: "observation".into(),
                reason: format!(
                    "has {} entries, the policy takes {}",
                    obs.len(),
                    self.obs_dim()
                ),
            });
        }
        if action.len() != self.action_dim() {
            return Err(Error::InvalidConfig {
                field: "action".into(),
                reason: format!(
                    "has {} entries, the policy returns {}",
                    action.len(),
                    self.action_dim()
                ),
            });
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(Error::NotFinite {
                field: format!("observation[{i}]"),
                value: obs[i],
            });
        }
        for i in 0..obs.len() {
            let z = (obs[i] - self.mean[i]) * self.inv_std[i];
            self.input[i] = z.clamp(-self.obs_clip, self.obs_clip);
        }
        let last = self.layers.len() - 1;
        for k in 0..self.layers.len() {
            let (before, rest) = self.layers.split_at_mut(k);
            let layer = &mut rest[0];
            let x = if k == 0 {
                &self.input
            } else {
                &before[k - 1].out
            };
            layer.out.copy_from(&layer.bias);
            layer.out.gemv(1.0, &layer.weight, x, 1.0);
            if k < last {
                match self.activation {
                    Activation::Tanh => layer.out.apply(|v| *v = libm::tanh(*v)),
                    Activation::Relu => layer.out.apply(|v| *v = v.max(0.0)),
                }
            }
        }
        let out = &self.layers[last].out;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(Error::NotFinite {
                field: format!("policy output[{i}]"),
                value: out[i],
            });
        }
        for (a, v) in action.iter_mut().zip(out.iter()) {
            *a = match self.output {
                Output::Clip => v.clamp(-1.0, 1.0),
                Output::Tanh => libm::tanh(*v),
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
