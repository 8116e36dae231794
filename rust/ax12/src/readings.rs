//! What a bank of AX-12A servos reports.

/// The registers read from `N` servos, one entry per servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoReadings<const N: usize> {
    /// Present position \[ticks].
    pub position: [u16; N],
    /// Present-speed register (bit 10 = clockwise).
    pub speed: [u16; N],
    /// Present-load register (bit 10 = clockwise).
    pub load: [u16; N],
}

impl<const N: usize> Default for ServoReadings<N> {
    fn default() -> Self {
        ServoReadings {
            position: [0; N],
            speed: [0; N],
            load: [0; N],
        }
    }
}
