//! A postcard-format serializer (postcard 1.x wire format, encoding only) that
//! writes into a slice with checked indexing only.
//!
//! Why not `postcard::to_slice`: its varint encoder indexes a 5-byte scratch array
//! in a loop the compiler cannot bound at `opt-level = "s"`, which leaves
//! `panic_bounds_check` linked into the firmware. This encoder produces the same
//! bytes (the tests compare it with postcard on every message type) and leaves no
//! panic path; decoding stays with postcard, whose decoder has none.
//!
//! Format: unsigned integers wider than a byte as LEB128 varints, signed ones
//! zigzagged first; floats little-endian; `bool`, `u8`, `i8` one byte; lengths
//! (strings, bytes, sequences, maps) and enum variant indices as varints; `Option`
//! as a 0/1 byte and the value; structs and tuples as their fields in order.

use serde::ser::{self, Serialize};

/// Why a value could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum WireError {
    /// The output slice is too small.
    BufferFull,
    /// A sequence or map without a known length (postcard needs it up front).
    UnknownLength,
    /// The value's own `Serialize` failed.
    Custom,
}

impl core::fmt::Display for WireError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            WireError::BufferFull => "output buffer full",
            WireError::UnknownLength => "sequence length unknown",
            WireError::Custom => "value failed to serialize",
        })
    }
}

impl core::error::Error for WireError {}

impl ser::Error for WireError {
    fn custom<T: core::fmt::Display>(_: T) -> Self {
        WireError::Custom
    }
}

/// Encodes `value` into `out`; returns the number of bytes written.
pub fn to_slice<T: Serialize + ?Sized>(value: &T, out: &mut [u8]) -> Result<usize, WireError> {
    let mut s = Encoder { out, len: 0 };
    value.serialize(&mut s)?;
    Ok(s.len)
}

struct Encoder<'a> {
    out: &'a mut [u8],
    len: usize,
}

impl Encoder<'_> {
    #[inline]
    fn byte(&mut self, b: u8) -> Result<(), WireError> {
        *self.out.get_mut(self.len).ok_or(WireError::BufferFull)? = b;
        self.len += 1;
        Ok(())
    }

    fn bytes(&mut self, b: &[u8]) -> Result<(), WireError> {
        self.out
            .get_mut(self.len..self.len + b.len())
            .ok_or(WireError::BufferFull)?
            .copy_from_slice(b);
        self.len += b.len();
        Ok(())
    }

    /// Any unsigned integer as a LEB128 varint.
    fn varint(&mut self, mut v: u128) -> Result<(), WireError> {
        while v >= 0x80 {
            self.byte((v as u8) | 0x80)?;
            v >>= 7;
        }
        self.byte(v as u8)
    }

    /// [`Self::varint`] in 32-bit arithmetic: variant indices, sequence numbers and
    /// counts in every streamed message, where 128-bit shifts would cost.
    #[inline]
    fn varint32(&mut self, mut v: u32) -> Result<(), WireError> {
        while v >= 0x80 {
            self.byte((v as u8) | 0x80)?;
            v >>= 7;
        }
        self.byte(v as u8)
    }

    fn length(&mut self, len: Option<usize>) -> Result<(), WireError> {
        let len = len.ok_or(WireError::UnknownLength)?;
        self.varint(len as u128)
    }
}

impl<'a> ser::Serializer for &mut Encoder<'a> {
    type Ok = ();
    type Error = WireError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_bool(self, v: bool) -> Result<(), WireError> {
        self.byte(u8::from(v))
    }
    fn serialize_i8(self, v: i8) -> Result<(), WireError> {
        self.byte(v as u8)
    }
    fn serialize_i16(self, v: i16) -> Result<(), WireError> {
        self.varint32(u32::from(((v << 1) ^ (v >> 15)) as u16))
    }
    fn serialize_i32(self, v: i32) -> Result<(), WireError> {
        self.varint32(((v << 1) ^ (v >> 31)) as u32)
    }
    fn serialize_i64(self, v: i64) -> Result<(), WireError> {
        self.varint(u128::from(((v << 1) ^ (v >> 63)) as u64))
    }
    fn serialize_i128(self, v: i128) -> Result<(), WireError> {
        self.varint(((v << 1) ^ (v >> 127)) as u128)
    }
    fn serialize_u8(self, v: u8) -> Result<(), WireError> {
        self.byte(v)
    }
    fn serialize_u16(self, v: u16) -> Result<(), WireError> {
        self.varint32(u32::from(v))
    }
    fn serialize_u32(self, v: u32) -> Result<(), WireError> {
        self.varint32(v)
    }
    fn serialize_u64(self, v: u64) -> Result<(), WireError> {
        self.varint(u128::from(v))
    }
    fn serialize_u128(self, v: u128) -> Result<(), WireError> {
        self.varint(v)
    }
    fn serialize_f32(self, v: f32) -> Result<(), WireError> {
        self.bytes(&v.to_le_bytes())
    }
    fn serialize_f64(self, v: f64) -> Result<(), WireError> {
        self.bytes(&v.to_le_bytes())
    }
    fn serialize_char(self, v: char) -> Result<(), WireError> {
        let mut buf = [0u8; 4];
        self.serialize_str(v.encode_utf8(&mut buf))
    }
    fn serialize_str(self, v: &str) -> Result<(), WireError> {
        self.serialize_bytes(v.as_bytes())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), WireError> {
        self.length(Some(v.len()))?;
        self.bytes(v)
    }
    fn serialize_none(self) -> Result<(), WireError> {
        self.byte(0)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), WireError> {
        self.byte(1)?;
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), WireError> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), WireError> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        i: u32,
        _: &'static str,
    ) -> Result<(), WireError> {
        self.varint32(i)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), WireError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        i: u32,
        _: &'static str,
        value: &T,
    ) -> Result<(), WireError> {
        self.varint32(i)?;
        value.serialize(self)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, WireError> {
        self.length(len)?;
        Ok(self)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self, WireError> {
        Ok(self)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, WireError> {
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        i: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self, WireError> {
        self.varint32(i)?;
        Ok(self)
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Self, WireError> {
        self.length(len)?;
        Ok(self)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, WireError> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        i: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self, WireError> {
        self.varint32(i)?;
        Ok(self)
    }
    fn collect_str<T: core::fmt::Display + ?Sized>(self, _: &T) -> Result<(), WireError> {
        // Would need a buffer of unknown size; no message of ours uses it.
        Err(WireError::Custom)
    }
    fn is_human_readable(&self) -> bool {
        false
    }
}

/// Compound values: their parts in order, nothing between or after.
macro_rules! compound {
    ($($trait:ident :: $method:ident),*) => {$(
        impl<'a> ser::$trait for &mut Encoder<'a> {
            type Ok = ();
            type Error = WireError;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), WireError> {
                value.serialize(&mut **self)
            }
            fn end(self) -> Result<(), WireError> {
                Ok(())
            }
        }
    )*};
}

compound!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl<'a> ser::SerializeMap for &mut Encoder<'a> {
    type Ok = ();
    type Error = WireError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), WireError> {
        key.serialize(&mut **self)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), WireError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> Result<(), WireError> {
        Ok(())
    }
}

macro_rules! fields {
    ($($trait:ident),*) => {$(
        impl<'a> ser::$trait for &mut Encoder<'a> {
            type Ok = ();
            type Error = WireError;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                _: &'static str,
                value: &T,
            ) -> Result<(), WireError> {
                value.serialize(&mut **self)
            }
            fn end(self) -> Result<(), WireError> {
                Ok(())
            }
        }
    )*};
}

fields!(SerializeStruct, SerializeStructVariant);
