//! Command{k}: the four damper currents computed from Estimate{k}, applied by the plant
//! over `[t_(k+1), t_(k+2))` if it arrives before t_(k+1).

use super::MessageHeader;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Bytes of the law name carried in a command (NUL-padded UTF-8).
pub const LAW_NAME_BYTES: usize = 32;

/// Flags of a command.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::CommandStatus::v1")]
pub struct CommandStatus {
    /// Bit set of `CommandStatus::*` flags.
    pub flags: u32,
}

impl CommandStatus {
    /// The running law faulted on this tick (non-finite or out-of-range current, error,
    /// panic, overrun); the command comes from the law that took over.
    pub const LAW_FAULT: u32 = 1;
    /// The estimate was flagged bad.
    pub const BAD_ESTIMATE: u32 = 2;
    /// The first command of a law installed by a hot swap.
    pub const LAW_SWAPPED: u32 = 4;
    /// The hand-over slew limit changed at least one current of this command.
    pub const SLEW_LIMITED: u32 = 8;
    /// The command comes from the compiled-in safe law.
    pub const SAFE_LAW: u32 = 16;
}

/// Controller → plant, once per Estimate.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Command::v2")]
pub struct Command {
    /// Tick and stamps (the tick of the estimate it was computed from).
    pub header: MessageHeader,
    /// Currents right-1, right-7, left-1, left-7, A.
    pub current_a: [f64; 4],
    /// Name of the law that produced it, NUL-padded UTF-8.
    pub law_name: [u8; LAW_NAME_BYTES],
    /// Flags.
    pub status: CommandStatus,
    /// Timing of this control step up to the command's publication.
    pub stamps: super::StepStamps,
}

impl Command {
    /// Encodes a law name (truncated to [`LAW_NAME_BYTES`]).
    pub fn encode_law_name(name: &str) -> [u8; LAW_NAME_BYTES] {
        let mut out = [0u8; LAW_NAME_BYTES];
        let bytes = name.as_bytes();
        let n = bytes.len().min(LAW_NAME_BYTES);
        out[..n].copy_from_slice(&bytes[..n]);
        out
    }

    /// The law name as text.
    pub fn law_name_str(&self) -> &str {
        let end = self
            .law_name
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(LAW_NAME_BYTES);
        std::str::from_utf8(&self.law_name[..end]).unwrap_or("<invalid>")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_name_round_trips() {
        let c = Command {
            header: MessageHeader::default(),
            current_a: [0.0; 4],
            law_name: Command::encode_law_name("skyhook-nonlinear"),
            status: CommandStatus::default(),
            stamps: Default::default(),
        };
        assert_eq!(c.law_name_str(), "skyhook-nonlinear");
    }
}
