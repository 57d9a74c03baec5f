//! CDR (XCDR1, little-endian, plain): the binary message encoding of ROS 2, which Foxglove,
//! PlotJuggler and Python's `mcap-ros2-support` decode with a `ros2msg` schema.
//!
//! [`to_cdr`] and [`from_cdr`] are a serde `Serializer` and `Deserializer` over the record
//! types of [`crate::records`], so the bytes follow the same serde model as the
//! [`crate::ros2msg`] schema that describes them (which is traced from the same types):
//! the two cannot drift. The format is not human-readable, so [`crate::Real`] writes its
//! raw f64 (bit for bit, NaN payload included).
//!
//! Layout: the 4-byte encapsulation header `00 01 00 00` (CDR_LE), then the fields in
//! declaration order, each scalar aligned to its size counted from the end of the header;
//! a string is a u32 length (bytes + its NUL), the bytes and a NUL; a fixed array
//! (`[T; N]`, `float64[14]`) its N elements; a sequence (`Vec<T>`, `T[]`) a u32 count and
//! its elements; an `Option<T>` a bounded sequence `T[<=1]` (count 0 or 1), except an
//! optional sequence, which is the sequence itself, empty for none (so a present one must
//! not be empty); a unit enum variant its serde name as a string. A struct field that serde
//! skips when serializing (`skip_serializing_if = "Option::is_none"`, the only use in the
//! records) is written as none.

use crate::serde_forwarding::{
    deserialize_like_cdr, refuse_variants_with_data, serialize_elements,
    serialize_names_and_newtypes, ElementReader, Elements, UnitVariant,
};
use serde::de::{self, DeserializeSeed, Visitor};
use serde::ser::{self, Serialize};

/// The encapsulation header of CDR, little-endian (XCDR1, no options).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a value could not be written or read as CDR.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// serde's own message (a record's field was invalid, …).
    #[error("{0}")]
    Message(String),
    /// A kind of value CDR (or this encoder) has no layout for.
    #[error("CDR has no layout for {0}")]
    Unsupported(&'static str),
    /// The bytes end before the value does.
    #[error("the message ends at byte {len}; {need} more bytes were needed at byte {at}")]
    Truncated {
        /// Where the read started.
        at: usize,
        /// Bytes it needed.
        need: usize,
        /// Length of the message.
        len: usize,
    },
    /// The message does not start with the little-endian CDR header.
    #[error(
        "the message does not start with the CDR little-endian header 00 01 (it starts {0:02x?})"
    )]
    Header(Vec<u8>),
    /// Bytes are left after the value.
    #[error("{0} bytes are left after the message's value")]
    Trailing(usize),
    /// A string is not NUL-terminated UTF-8.
    #[error("the string at byte {at} {detail}")]
    BadString {
        /// Where its length is.
        at: usize,
        /// What is wrong.
        detail: &'static str,
    },
    /// A count does not fit (an option with more than one element, a present optional
    /// sequence that is empty, a sequence longer than the message, a bool not 0/1).
    #[error("at byte {at}: {detail}")]
    BadValue {
        /// Where.
        at: usize,
        /// What is wrong.
        detail: String,
    },
}

impl ser::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Message(msg.to_string())
    }
}

impl de::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Message(msg.to_string())
    }
}

/// Writes `value` as a CDR message into `out` (cleared first: reuse one buffer, so that
/// encoding allocates nothing once the buffer has grown to a message's size).
pub fn to_cdr<T: Serialize + ?Sized>(value: &T, out: &mut Vec<u8>) -> Result<(), CdrError> {
    out.clear();
    out.extend_from_slice(&CDR_LE_HEADER);
    value.serialize(&mut CdrSerializer {
        out,
        option_count_at: None,
    })
}

/// Reads a CDR message (its header included) as a `T`; every byte must belong to it.
pub fn from_cdr<T: de::DeserializeOwned>(data: &[u8]) -> Result<T, CdrError> {
    if data.len() < 4 || data[0] != 0x00 || data[1] != 0x01 {
        return Err(CdrError::Header(data[..data.len().min(4)].to_vec()));
    }
    let mut d = CdrDeserializer {
        data,
        pos: 4,
        option_count: None,
    };
    let value = T::deserialize(&mut d)?;
    if d.pos != data.len() {
        return Err(CdrError::Trailing(data.len() - d.pos));
    }
    Ok(value)
}

/// Padding before a value of `size` bytes written at `len` (alignment counts from the end
/// of the 4-byte header).
fn padding(len: usize, size: usize) -> usize {
    let offset = len - 4;
    (size - offset % size) % size
}

// ---------------------------------------------------------------------------------------
// Writing.

struct CdrSerializer<'a> {
    out: &'a mut Vec<u8>,
    /// Where the count of the option being written is, when its value comes next.
    option_count_at: Option<usize>,
}

impl CdrSerializer<'_> {
    fn align(&mut self, size: usize) {
        let pad = padding(self.out.len(), size);
        self.out.resize(self.out.len() + pad, 0);
    }

    /// A value that is not a sequence: an option around it keeps its count of 1.
    fn single(&mut self) {
        self.option_count_at = None;
    }

    fn u32_at_aligned(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// The count of a sequence: written here, or as the count of the option around it.
    fn count(&mut self, len: Option<usize>) -> Result<(), CdrError> {
        let len = len.ok_or(CdrError::Unsupported("a sequence of unknown length"))?;
        let len32 = u32::try_from(len).map_err(|_| CdrError::BadValue {
            at: self.out.len(),
            detail: format!("a sequence of {len} elements (more than u32)"),
        })?;
        match self.option_count_at.take() {
            Some(at) => {
                if len == 0 {
                    return Err(CdrError::BadValue {
                        at,
                        detail: "a present optional sequence is empty (CDR writes none as the empty sequence)".into(),
                    });
                }
                self.out[at..at + 4].copy_from_slice(&len32.to_le_bytes());
            }
            None => self.u32_at_aligned(len32),
        }
        Ok(())
    }
}

macro_rules! put_scalar {
    ($name:ident, $t:ty) => {
        fn $name(self, v: $t) -> Result<(), CdrError> {
            self.single();
            self.align(std::mem::size_of::<$t>());
            self.out.extend_from_slice(&v.to_le_bytes());
            Ok(())
        }
    };
}

impl ser::Serializer for &mut CdrSerializer<'_> {
    type Ok = ();
    type Error = CdrError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = ser::Impossible<(), CdrError>;
    type SerializeMap = ser::Impossible<(), CdrError>;
    type SerializeStruct = Self;
    type SerializeStructVariant = ser::Impossible<(), CdrError>;

    fn is_human_readable(&self) -> bool {
        false
    }

    fn serialize_bool(self, v: bool) -> Result<(), CdrError> {
        self.serialize_u8(v as u8)
    }
    put_scalar!(serialize_i8, i8);
    put_scalar!(serialize_i16, i16);
    put_scalar!(serialize_i32, i32);
    put_scalar!(serialize_i64, i64);
    put_scalar!(serialize_u8, u8);
    put_scalar!(serialize_u16, u16);
    put_scalar!(serialize_u32, u32);
    put_scalar!(serialize_u64, u64);
    put_scalar!(serialize_f32, f32);
    put_scalar!(serialize_f64, f64);

    fn serialize_char(self, _: char) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("a char"))
    }

    fn serialize_str(self, v: &str) -> Result<(), CdrError> {
        self.single();
        let len = u32::try_from(v.len() + 1).map_err(|_| CdrError::BadValue {
            at: self.out.len(),
            detail: "a string longer than u32".into(),
        })?;
        self.u32_at_aligned(len);
        self.out.extend_from_slice(v.as_bytes());
        self.out.push(0);
        Ok(())
    }

    fn serialize_bytes(self, v: &[u8]) -> Result<(), CdrError> {
        self.count(Some(v.len()))?;
        self.out.extend_from_slice(v);
        Ok(())
    }

    fn serialize_none(self) -> Result<(), CdrError> {
        self.single();
        self.u32_at_aligned(0);
        Ok(())
    }

    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), CdrError> {
        self.single();
        self.u32_at_aligned(1);
        self.option_count_at = Some(self.out.len() - 4);
        value.serialize(&mut *self)?;
        self.option_count_at = None;
        Ok(())
    }

    fn serialize_unit(self) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("a unit value"))
    }

    fn serialize_unit_struct(self, _: &'static str) -> Result<(), CdrError> {
        Err(CdrError::Unsupported("a unit struct"))
    }

    serialize_names_and_newtypes!();
    refuse_variants_with_data!(CdrError::Unsupported("an enum variant with data"));

    fn serialize_seq(self, len: Option<usize>) -> Result<Self, CdrError> {
        self.count(len)?;
        Ok(self)
    }

    fn serialize_tuple(self, _: usize) -> Result<Self, CdrError> {
        self.single();
        Ok(self)
    }

    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, CdrError> {
        self.single();
        Ok(self)
    }

    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, CdrError> {
        Err(CdrError::Unsupported("a map"))
    }

    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, CdrError> {
        self.single();
        Ok(self)
    }
}

impl CdrSerializer<'_> {
    /// An element of a sequence, a tuple or a tuple struct: written in place.
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CdrError> {
        value.serialize(self)
    }

    /// The end of a compound: nothing to write.
    fn finish(&mut self) -> Result<(), CdrError> {
        Ok(())
    }
}

serialize_elements!(&mut CdrSerializer<'_>, CdrError:
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field
);

impl ser::SerializeStruct for &mut CdrSerializer<'_> {
    type Ok = ();
    type Error = CdrError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        _: &'static str,
        value: &T,
    ) -> Result<(), CdrError> {
        value.serialize(&mut **self)
    }
    /// A field serde skipped (`skip_serializing_if = "Option::is_none"`): none.
    fn skip_field(&mut self, _: &'static str) -> Result<(), CdrError> {
        self.single();
        self.u32_at_aligned(0);
        Ok(())
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Reading.

struct CdrDeserializer<'de> {
    data: &'de [u8],
    pos: usize,
    /// The count of the option just read, when its value comes next.
    option_count: Option<u32>,
}

impl<'de> CdrDeserializer<'de> {
    fn take(&mut self, size: usize, align: usize) -> Result<&'de [u8], CdrError> {
        let pad = padding(self.pos, align);
        let need = pad + size;
        if self.data.len() - self.pos < need {
            return Err(CdrError::Truncated {
                at: self.pos,
                need,
                len: self.data.len(),
            });
        }
        let start = self.pos + pad;
        self.pos = start + size;
        Ok(&self.data[start..start + size])
    }

    fn read_u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A value that is not a sequence: an option around it must hold exactly one.
    fn single(&mut self) -> Result<(), CdrError> {
        match self.option_count.take() {
            None | Some(1) => Ok(()),
            Some(n) => Err(CdrError::BadValue {
                at: self.pos,
                detail: format!("an optional value with {n} elements (at most 1)"),
            }),
        }
    }

    /// The count of a sequence: the option's count around it, or its own.
    fn count(&mut self) -> Result<usize, CdrError> {
        let n = match self.option_count.take() {
            Some(n) => n,
            None => self.read_u32()?,
        } as usize;
        if n > self.data.len() - self.pos {
            return Err(CdrError::BadValue {
                at: self.pos,
                detail: format!(
                    "a sequence of {n} elements in the {} bytes left",
                    self.data.len() - self.pos
                ),
            });
        }
        Ok(n)
    }

    fn read_str(&mut self) -> Result<&'de str, CdrError> {
        self.single()?;
        let at = self.pos;
        let len = self.read_u32()? as usize;
        if len == 0 {
            return Ok("");
        }
        let bytes = self.take(len, 1)?;
        let (nul, text) = bytes.split_last().expect("len > 0");
        if *nul != 0 {
            return Err(CdrError::BadString {
                at,
                detail: "does not end with NUL",
            });
        }
        std::str::from_utf8(text).map_err(|_| CdrError::BadString {
            at,
            detail: "is not UTF-8",
        })
    }
}

macro_rules! get_scalar {
    ($name:ident, $t:ty, $visit:ident) => {
        fn $name<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            self.single()?;
            const N: usize = std::mem::size_of::<$t>();
            let b = self.take(N, N)?;
            let mut a = [0u8; N];
            a.copy_from_slice(b);
            visitor.$visit(<$t>::from_le_bytes(a))
        }
    };
}

impl<'de> de::Deserializer<'de> for &mut CdrDeserializer<'de> {
    type Error = CdrError;

    fn is_human_readable(&self) -> bool {
        false
    }

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported(
            "a value of unknown type (CDR is not self-describing)",
        ))
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.single()?;
        let at = self.pos;
        match self.take(1, 1)?[0] {
            0 => visitor.visit_bool(false),
            1 => visitor.visit_bool(true),
            b => Err(CdrError::BadValue {
                at,
                detail: format!("a bool of {b}"),
            }),
        }
    }

    get_scalar!(deserialize_i8, i8, visit_i8);
    get_scalar!(deserialize_i16, i16, visit_i16);
    get_scalar!(deserialize_i32, i32, visit_i32);
    get_scalar!(deserialize_i64, i64, visit_i64);
    get_scalar!(deserialize_u8, u8, visit_u8);
    get_scalar!(deserialize_u16, u16, visit_u16);
    get_scalar!(deserialize_u32, u32, visit_u32);
    get_scalar!(deserialize_u64, u64, visit_u64);
    get_scalar!(deserialize_f32, f32, visit_f32);
    get_scalar!(deserialize_f64, f64, visit_f64);

    deserialize_like_cdr!();

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_borrowed_str(self.read_str()?)
    }

    fn deserialize_bytes<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let n = self.count()?;
        visitor.visit_borrowed_bytes(self.take(n, 1)?)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.single()?;
        match self.read_u32()? {
            0 => visitor.visit_none(),
            n => {
                self.option_count = Some(n);
                let value = visitor.visit_some(&mut *self)?;
                self.option_count = None;
                Ok(value)
            }
        }
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let left = self.count()?;
        visitor.visit_seq(Elements { reader: self, left })
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        self.single()?;
        visitor.visit_seq(Elements {
            reader: self,
            left: len,
        })
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        self.deserialize_tuple(fields.len(), visitor)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        _: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        let name = self.read_str()?;
        visitor.visit_enum(UnitVariant(name))
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported(
            "skipping a value (CDR is not self-describing)",
        ))
    }
}

impl<'de> ElementReader<'de> for &mut CdrDeserializer<'de> {
    fn read<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<T::Value, CdrError> {
        seed.deserialize(&mut **self)
    }
}
