//! Injected faults ([`Faults`], [`HotServo`]) and the replies they drop, corrupt or delay.

use super::{Emulator, Reply};

/// Faults to inject.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Faults {
    /// Fraction of replies not sent (0–1).
    pub drop_fraction: f64,
    /// Fraction of replies sent with a wrong checksum (0–1).
    pub corrupt_fraction: f64,
    /// Extra delay before every reply \[µs].
    pub delay_us: u64,
    /// This servo reports full load and trips its overload alarm while its torque is on.
    pub overload_id: Option<u8>,
    /// Supply voltage \[V] (default 12.0).
    pub supply_voltage: Option<f64>,
    /// Answer nothing at all.
    pub silent: bool,
    /// One servo that runs hot (the others stay at 32 °C).
    pub hot: Option<HotServo>,
    /// This servo stops answering once the emulated time reaches this many seconds.
    pub mute: Option<(u8, f64)>,
    /// Seed of the fault generator.
    pub seed: u64,
}

/// A servo whose temperature is `celsius` once the emulated time reaches `after_s` (32 °C
/// before): at or above its Temperature Limit it raises the overheating alarm and, as its
/// Shutdown register says (the default does), turns its torque off; the alarm clears when it
/// is cooler again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HotServo {
    /// Servo id.
    pub id: u8,
    /// Its temperature [°C].
    pub celsius: f64,
    /// From this emulated time on \[s].
    pub after_s: f64,
}

impl Emulator {
    fn random(&mut self) -> f64 {
        // xorshift64*: deterministic for a seed.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(super) fn inject(&mut self, mut r: Reply) -> Option<Reply> {
        if self.faults.silent {
            return None;
        }
        if self.faults.drop_fraction > 0.0 && self.random() < self.faults.drop_fraction {
            return None;
        }
        if self.faults.corrupt_fraction > 0.0 && self.random() < self.faults.corrupt_fraction {
            if let Some(last) = r.bytes.last_mut() {
                *last ^= 0x5A;
            }
        }
        r.delay_us += self.faults.delay_us;
        Some(r)
    }
}
