//! The JSON record of a [`ControllerKeyframe`] (topic `/keyframe/controller`): the
//! running and the warm previous law (kind, generation, file, SHA-256, parameters, the
//! overrun window, the state's status and the state itself as **lowercase hex** text, two
//! digits per byte, in the law's own format), the slew limiter (currents through [`Real`],
//! bit-exact) and the counters. `from_record(to_record(k))` gives back `k`: every field,
//! the used bytes of each text and of the state (unused bytes are zero, as the controller
//! publishes them).

use crate::real::Real;
use crate::records::{RecordError, Recordable, Stamp};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use skyloop_shared_types::messages::{
    ControllerKeyframe, FixedText, LawIdentityStatus, LawSlotKind, LawSnapshot, LawStateStatus,
    SlewSnapshot, LAW_STATE_BYTES,
};

/// What occupies a law slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LawSlotKindRecord {
    /// No law.
    Absent,
    /// The compiled-in safe law.
    Safe,
    /// A plugin law.
    Plugin,
    /// An FMU law.
    Fmu,
}

/// Whether the slot's identity is complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LawIdentityStatusRecord {
    /// File, SHA-256 and parameters are all there.
    Complete,
    /// The file's spec was too long: left empty.
    SpecTooLong,
    /// The parameters were too large: left empty.
    ParamsTooLarge,
}

/// What the slot says of its law's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LawStateStatusRecord {
    /// The law has no state.
    Stateless,
    /// The state is in `state_hex`.
    Saved,
    /// The law's state cannot be saved (see `note`).
    NotSerialisable,
    /// The state was larger than a keyframe holds (see `state_size_bytes`).
    TooLarge,
    /// The save failed (see `note`); the law was taken out at the next tick.
    SaveFailed,
}

/// One law slot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LawSnapshotRecord {
    /// What occupies the slot.
    pub kind: LawSlotKindRecord,
    /// Install generation (0: the safe law).
    pub generation: u64,
    /// The law file as the loader was given it (plugin name or path, FMU path).
    pub spec: String,
    /// SHA-256 of the law file, lowercase hex.
    pub sha256: String,
    /// Parameter text (RON; empty: the law's defaults).
    pub params_ron: String,
    /// Where the parameters came from.
    pub params_origin: String,
    /// Whether the identity above is complete.
    pub identity_status: LawIdentityStatusRecord,
    /// The step guard's overrun window (bit i: the step i steps ago was over budget).
    pub overrun_bits: u32,
    /// What the state is.
    pub state_status: LawStateStatusRecord,
    /// Bytes the law said its state needs.
    pub state_size_bytes: u64,
    /// The saved state, lowercase hex (empty unless `saved`).
    pub state_hex: String,
    /// Why the state is not there.
    pub note: String,
}

/// The slew limiter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SlewRecord {
    /// Ticks still limited.
    pub remaining_ticks: u32,
    /// The last command's currents right-1, right-7, left-1, left-7, A (absent before
    /// the first command).
    pub last_current_a: Option<[Real; 4]>,
}

/// A controller keyframe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerKeyframeRecord {
    /// Layout version of the keyframe.
    pub format: u32,
    /// The tick of the last command before the keyframe.
    pub tick: u64,
    /// The running law.
    pub current: LawSnapshotRecord,
    /// The warm previous law.
    pub previous: LawSnapshotRecord,
    /// The slew limiter.
    pub slew: SlewRecord,
    /// Laws installed by swaps so far.
    pub swaps: u64,
    /// Faults so far.
    pub faults: u64,
}

impl Recordable for ControllerKeyframe {
    const JSON_ONLY: bool = true;
    const TOPIC: &'static str = "/keyframe/controller";
    const SCHEMA: &'static str = "skyloop.ControllerKeyframe";
    type Record = ControllerKeyframeRecord;

    fn to_record(&self) -> ControllerKeyframeRecord {
        ControllerKeyframeRecord {
            format: self.format,
            tick: self.tick,
            current: slot_record(&self.current),
            previous: slot_record(&self.previous),
            slew: SlewRecord {
                remaining_ticks: self.slew.remaining_ticks,
                last_current_a: (self.slew.has_last != 0).then(|| self.slew.last_a.map(Real)),
            },
            swaps: self.swaps,
            faults: self.faults,
        }
    }

    fn from_record(r: ControllerKeyframeRecord) -> Result<Self, RecordError> {
        let mut k = Box::new(ControllerKeyframe::EMPTY);
        k.format = r.format;
        k.tick = r.tick;
        fill_slot(&r.current, &mut k.current)?;
        fill_slot(&r.previous, &mut k.previous)?;
        k.slew = SlewSnapshot {
            remaining_ticks: r.slew.remaining_ticks,
            has_last: u32::from(r.slew.last_current_a.is_some()),
            last_a: r.slew.last_current_a.map_or([0.0; 4], |a| a.map(|x| x.0)),
        };
        k.swaps = r.swaps;
        k.faults = r.faults;
        Ok(*k)
    }

    fn stamp(&self) -> Stamp {
        Stamp::new(self.tick, 0)
    }
}

/// The text, or a note that it was unreadable when recorded.
fn text<const N: usize>(t: &FixedText<N>) -> String {
    t.as_str()
        .map(str::to_string)
        .unwrap_or_else(|e| format!("(unreadable: {e})"))
}

fn slot_record(s: &LawSnapshot) -> LawSnapshotRecord {
    LawSnapshotRecord {
        kind: match s.kind {
            LawSlotKind::Absent => LawSlotKindRecord::Absent,
            LawSlotKind::Safe => LawSlotKindRecord::Safe,
            LawSlotKind::Plugin => LawSlotKindRecord::Plugin,
            LawSlotKind::Fmu => LawSlotKindRecord::Fmu,
        },
        generation: s.generation,
        spec: text(&s.spec),
        sha256: text(&s.sha256),
        params_ron: text(&s.params),
        params_origin: text(&s.params_origin),
        identity_status: match s.identity_status {
            LawIdentityStatus::Complete => LawIdentityStatusRecord::Complete,
            LawIdentityStatus::SpecTooLong => LawIdentityStatusRecord::SpecTooLong,
            LawIdentityStatus::ParamsTooLarge => LawIdentityStatusRecord::ParamsTooLarge,
        },
        overrun_bits: s.overrun_bits,
        state_status: match s.state_status {
            LawStateStatus::Stateless => LawStateStatusRecord::Stateless,
            LawStateStatus::Saved => LawStateStatusRecord::Saved,
            LawStateStatus::NotSerialisable => LawStateStatusRecord::NotSerialisable,
            LawStateStatus::TooLarge => LawStateStatusRecord::TooLarge,
            LawStateStatus::SaveFailed => LawStateStatusRecord::SaveFailed,
        },
        state_size_bytes: s.state_size_bytes,
        state_hex: to_hex(s.state_bytes()),
        note: text(&s.note),
    }
}

fn fill_slot(r: &LawSnapshotRecord, out: &mut LawSnapshot) -> Result<(), RecordError> {
    out.kind = match r.kind {
        LawSlotKindRecord::Absent => LawSlotKind::Absent,
        LawSlotKindRecord::Safe => LawSlotKind::Safe,
        LawSlotKindRecord::Plugin => LawSlotKind::Plugin,
        LawSlotKindRecord::Fmu => LawSlotKind::Fmu,
    };
    out.generation = r.generation;
    out.spec = FixedText::new(&r.spec, "the keyframe's law spec")?;
    out.sha256 = FixedText::new(&r.sha256, "the keyframe's law SHA-256")?;
    out.params = FixedText::new(&r.params_ron, "the keyframe's law parameters")?;
    out.params_origin = FixedText::new(&r.params_origin, "the keyframe's parameter origin")?;
    out.identity_status = match r.identity_status {
        LawIdentityStatusRecord::Complete => LawIdentityStatus::Complete,
        LawIdentityStatusRecord::SpecTooLong => LawIdentityStatus::SpecTooLong,
        LawIdentityStatusRecord::ParamsTooLarge => LawIdentityStatus::ParamsTooLarge,
    };
    out.overrun_bits = r.overrun_bits;
    out.state_status = match r.state_status {
        LawStateStatusRecord::Stateless => LawStateStatus::Stateless,
        LawStateStatusRecord::Saved => LawStateStatus::Saved,
        LawStateStatusRecord::NotSerialisable => LawStateStatus::NotSerialisable,
        LawStateStatusRecord::TooLarge => LawStateStatus::TooLarge,
        LawStateStatusRecord::SaveFailed => LawStateStatus::SaveFailed,
    };
    out.state_size_bytes = r.state_size_bytes;
    let len = from_hex(&r.state_hex, &mut out.state)?;
    // At most LAW_STATE_BYTES, which fits in u32.
    out.state_len = len as u32;
    out.note = FixedText::new(&r.note, "the keyframe's note")?;
    Ok(())
}

fn to_hex(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(2 * bytes.len());
    for &b in bytes {
        s.push(char::from(DIGITS[usize::from(b >> 4)]));
        s.push(char::from(DIGITS[usize::from(b & 0xf)]));
    }
    s
}

/// Decodes `hex` into the start of `out`; the number of bytes.
fn from_hex(hex: &str, out: &mut [u8; LAW_STATE_BYTES]) -> Result<usize, RecordError> {
    let bad = |detail: String| RecordError::UnreadableText {
        field: "state_hex",
        detail,
    };
    let digits = hex.as_bytes();
    if !digits.len().is_multiple_of(2) {
        return Err(bad(format!("{} hex digits, an odd number", digits.len())));
    }
    let len = digits.len() / 2;
    if len > LAW_STATE_BYTES {
        return Err(bad(format!(
            "{len} bytes of state; a keyframe holds at most {LAW_STATE_BYTES}"
        )));
    }
    let digit = |d: u8| match d {
        b'0'..=b'9' => Ok(d - b'0'),
        b'a'..=b'f' => Ok(d - b'a' + 10),
        b'A'..=b'F' => Ok(d - b'A' + 10),
        _ => Err(bad(format!("{:?} is not a hex digit", char::from(d)))),
    };
    for (i, pair) in digits.chunks_exact(2).enumerate() {
        out[i] = (digit(pair[0])? << 4) | digit(pair[1])?;
    }
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::json_schema;
    use skyloop_test_support::json_schema_judge::JsonSchemaJudge;

    fn sample() -> Box<ControllerKeyframe> {
        let mut k = Box::new(ControllerKeyframe::EMPTY);
        k.tick = 20_000;
        k.swaps = 2;
        k.faults = 1;
        k.slew = SlewSnapshot {
            remaining_ticks: 17,
            has_last: 1,
            last_a: [0.1, 1.0 / 3.0, f64::MIN_POSITIVE, 2.0],
        };
        let c = &mut k.current;
        c.kind = LawSlotKind::Plugin;
        c.generation = 3;
        c.spec = FixedText::new("faulty", "spec").unwrap();
        c.sha256 = FixedText::new(&"0f".repeat(32), "sha").unwrap();
        c.params = FixedText::new("(fault: Error, after_steps: 500)", "p").unwrap();
        c.params_origin = FixedText::new("faulty.ron", "o").unwrap();
        c.overrun_bits = 0b1010;
        c.state_status = LawStateStatus::Saved;
        c.state[..9].copy_from_slice(&[0, 1, 0x7f, 0x80, 0xff, 0xab, 0xcd, 0xef, 9]);
        c.state_len = 9;
        c.state_size_bytes = 9;
        let p = &mut k.previous;
        p.kind = LawSlotKind::Fmu;
        p.generation = 2;
        p.spec = FixedText::new("/opt/laws/law.fmu", "spec").unwrap();
        p.state_status = LawStateStatus::NotSerialisable;
        p.note = FixedText::new("the FMU does not declare …", "note").unwrap();
        k
    }

    fn assert_same(a: &ControllerKeyframe, b: &ControllerKeyframe) {
        assert_eq!(a.format, b.format);
        assert_eq!(a.tick, b.tick);
        assert_eq!((a.swaps, a.faults), (b.swaps, b.faults));
        assert_eq!(a.slew.remaining_ticks, b.slew.remaining_ticks);
        assert_eq!(a.slew.has_last, b.slew.has_last);
        assert_eq!(
            a.slew.last_a.map(f64::to_bits),
            b.slew.last_a.map(f64::to_bits)
        );
        for (x, y) in [(&a.current, &b.current), (&a.previous, &b.previous)] {
            assert_eq!(x.kind, y.kind);
            assert_eq!(x.generation, y.generation);
            assert_eq!(x.spec.as_str(), y.spec.as_str());
            assert_eq!(x.sha256.as_str(), y.sha256.as_str());
            assert_eq!(x.params.as_str(), y.params.as_str());
            assert_eq!(x.params_origin.as_str(), y.params_origin.as_str());
            assert_eq!(x.identity_status, y.identity_status);
            assert_eq!(x.overrun_bits, y.overrun_bits);
            assert_eq!(x.state_status, y.state_status);
            assert_eq!(x.state_len, y.state_len);
            assert_eq!(x.state_size_bytes, y.state_size_bytes);
            assert_eq!(x.note.as_str(), y.note.as_str());
            assert_eq!(x.state[..], y.state[..], "the whole state array");
        }
    }

    #[test]
    fn a_keyframe_round_trips_through_json_text_bit_for_bit() {
        let k = sample();
        let record = k.to_record();
        assert_eq!(record.current.state_hex, "00017f80ffabcdef09");
        assert_eq!(
            record.previous.state_hex, "",
            "only a saved state is written"
        );
        let text = serde_json::to_string(&record).unwrap();
        let back: ControllerKeyframeRecord = serde_json::from_str(&text).unwrap();
        assert_same(&k, &ControllerKeyframe::from_record(back).unwrap());
    }

    #[test]
    fn a_record_matches_its_schema() {
        let schema = json_schema::<ControllerKeyframe>();
        assert_eq!(schema["title"], "skyloop.ControllerKeyframe");
        let value = serde_json::to_string(&sample().to_record()).unwrap();
        let Some(judge) = JsonSchemaJudge::installed_or_skip("the controller keyframe") else {
            return;
        };
        assert!(judge.is_valid(&schema.to_string(), &value), "{value}");
    }

    #[test]
    fn bad_state_hex_is_refused_with_its_reason() {
        for (hex, needle) in [("abc", "odd"), ("zz", "not a hex digit")] {
            let mut r = sample().to_record();
            r.current.state_hex = hex.to_string();
            let e = ControllerKeyframe::from_record(r).unwrap_err();
            assert!(e.to_string().contains(needle), "{hex}: {e}");
        }
        let mut r = sample().to_record();
        r.current.state_hex = "00".repeat(LAW_STATE_BYTES + 1);
        let e = ControllerKeyframe::from_record(r).unwrap_err();
        assert!(e.to_string().contains("at most"), "{e}");
    }
}
