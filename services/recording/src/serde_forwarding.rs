//! The serde methods that the crate's own serializers and deserializers answer alike: the
//! CDR serializer and deserializer ([`crate::cdr`]), the ros2msg schema's tracer
//! ([`crate::ros2msg`]) and the CSV export's row cells and map keys (`row_cells`). Each
//! of them models a record the same way where serde leaves a choice (a newtype is its
//! content, a unit variant its name, the elements of a sequence, a tuple and a tuple
//! struct alike), so those methods are written here once, as macros expanded inside their
//! `impl`s, and [`UnitVariant`] is the one enum access of the two deserializers.

use crate::cdr::CdrError;
use serde::de::{self, DeserializeSeed, Visitor};

/// In an `impl Serializer`: a unit variant is its name (`serialize_str`), a newtype
/// struct its content.
macro_rules! serialize_names_and_newtypes {
    () => {
        fn serialize_unit_variant(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
        ) -> Result<Self::Ok, Self::Error> {
            self.serialize_str(variant)
        }

        fn serialize_newtype_struct<T: serde::Serialize + ?Sized>(
            self,
            _: &'static str,
            value: &T,
        ) -> Result<Self::Ok, Self::Error> {
            value.serialize(self)
        }
    };
}
pub(crate) use serialize_names_and_newtypes;

/// In an `impl Serializer`: every enum variant with data is refused with `$error`.
macro_rules! refuse_variants_with_data {
    ($error:expr) => {
        fn serialize_newtype_variant<T: serde::Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Self::Ok, Self::Error> {
            Err($error)
        }

        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Self::Error> {
            Err($error)
        }

        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Self::Error> {
            Err($error)
        }
    };
}
pub(crate) use refuse_variants_with_data;

/// The sequence-like compounds (`SerializeSeq::serialize_element`, …) of `$type`, each
/// element by `$type::element` and the end by `$type::finish`: a sequence, a tuple and a
/// tuple struct (and a tuple variant, where it is listed) are written alike.
macro_rules! serialize_elements {
    ($type:ty, $error:ty: $($compound:ident::$method:ident),+) => {$(
        impl serde::ser::$compound for $type {
            type Ok = ();
            type Error = $error;
            fn $method<T: serde::Serialize + ?Sized>(&mut self, value: &T) -> Result<(), $error> {
                self.element(value)
            }
            fn end(self) -> Result<(), $error> {
                self.finish()
            }
        }
    )+};
}
pub(crate) use serialize_elements;

/// In an `impl Deserializer` of a format that is not self-describing and has no chars,
/// units or maps (CDR and its tracer): those are refused, an owned string or byte buffer
/// is read as the borrowed one, a newtype struct is its content, a tuple struct a tuple
/// and an identifier a string.
macro_rules! deserialize_like_cdr {
    () => {
        fn deserialize_char<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
            Err(CdrError::Unsupported("a char"))
        }

        fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            self.deserialize_str(visitor)
        }

        fn deserialize_byte_buf<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            self.deserialize_bytes(visitor)
        }

        fn deserialize_unit<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
            Err(CdrError::Unsupported("a unit value"))
        }

        fn deserialize_unit_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            _: V,
        ) -> Result<V::Value, CdrError> {
            Err(CdrError::Unsupported("a unit struct"))
        }

        fn deserialize_newtype_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            visitor: V,
        ) -> Result<V::Value, CdrError> {
            visitor.visit_newtype_struct(self)
        }

        fn deserialize_tuple_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            len: usize,
            visitor: V,
        ) -> Result<V::Value, CdrError> {
            self.deserialize_tuple(len, visitor)
        }

        fn deserialize_map<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
            Err(CdrError::Unsupported("a map"))
        }

        fn deserialize_identifier<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            self.deserialize_str(visitor)
        }
    };
}
pub(crate) use deserialize_like_cdr;

/// Reads the next element of a sequence or an array (the count is [`Elements`]'s).
pub(crate) trait ElementReader<'de> {
    /// The next element, by `seed`.
    fn read<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<T::Value, CdrError>;
}

/// The `left` elements of a sequence or an array, each read by `reader`: the sequence
/// access of CDR and of its tracer.
pub(crate) struct Elements<R> {
    pub reader: R,
    pub left: usize,
}

impl<'de, R: ElementReader<'de>> de::SeqAccess<'de> for Elements<R> {
    type Error = CdrError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, CdrError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        self.reader.read(seed).map(Some)
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

/// A unit enum variant, by its name: the enum access of CDR and of its tracer (a variant
/// with data is refused).
pub(crate) struct UnitVariant<'a>(pub &'a str);

impl<'de, 'a: 'de> de::EnumAccess<'de> for UnitVariant<'a> {
    type Error = CdrError;
    type Variant = Self;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self), CdrError> {
        let name = de::value::BorrowedStrDeserializer::<CdrError>::new(self.0);
        Ok((seed.deserialize(name)?, self))
    }
}

impl<'de, 'a: 'de> de::VariantAccess<'de> for UnitVariant<'a> {
    type Error = CdrError;

    fn unit_variant(self) -> Result<(), CdrError> {
        Ok(())
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, _: T) -> Result<T::Value, CdrError> {
        Err(CdrError::Unsupported("an enum variant with data"))
    }

    fn tuple_variant<V: Visitor<'de>>(self, _: usize, _: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("an enum variant with data"))
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("an enum variant with data"))
    }
}
