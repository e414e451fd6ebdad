//! The fields of one record body, read front to back: every field is checked against the
//! bytes left in the body before it is read, so no length from the file reaches a slice or an
//! allocation unchecked (an allocation is at most the body, which the reader has bounded).
//! Errors are plain text naming the field and the rule; the caller adds the record and where.

use std::collections::BTreeMap;

/// The fields of one record body, read front to back, each checked against what is left.
pub(super) struct Fields<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    pub(super) fn new(body: &'a [u8]) -> Self {
        Self { body, pos: 0 }
    }

    /// Bytes read so far.
    pub(super) fn consumed(&self) -> usize {
        self.pos
    }

    fn left(&self) -> usize {
        self.body.len() - self.pos
    }

    fn bytes(&mut self, n: u64, field: &str) -> Result<&'a [u8], String> {
        let left = self.left();
        if n > left as u64 {
            return Err(format!(
                "field '{field}' needs {n} bytes, only {left} are left in the record"
            ));
        }
        let s = &self.body[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], String> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N as u64, field)?);
        Ok(a)
    }

    pub(super) fn u8(&mut self, field: &str) -> Result<u8, String> {
        Ok(self.array::<1>(field)?[0])
    }

    pub(super) fn u16(&mut self, field: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(field)?))
    }

    pub(super) fn u32(&mut self, field: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }

    pub(super) fn u64(&mut self, field: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(field)?))
    }

    /// A `uint32` length and that many bytes.
    pub(super) fn bytes32(&mut self, field: &str) -> Result<&'a [u8], String> {
        let n = self.u32(field)?;
        self.bytes(n as u64, field)
    }

    /// A `uint32` length and that many bytes of UTF-8.
    pub(super) fn string(&mut self, field: &str) -> Result<String, String> {
        let b = self.bytes32(field)?;
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|e| format!("field '{field}' is not UTF-8: {e}"))
    }

    /// A `uint32` byte length and that many bytes of string pairs.
    pub(super) fn string_map(&mut self, field: &str) -> Result<BTreeMap<String, String>, String> {
        let mut inner = Fields::new(self.bytes32(field)?);
        let mut map = BTreeMap::new();
        while inner.left() > 0 {
            let k = inner.string(field)?;
            let v = inner.string(field)?;
            if map.contains_key(&k) {
                return Err(format!("field '{field}' repeats the key '{k}'"));
            }
            map.insert(k, v);
        }
        Ok(map)
    }

    /// A `uint32` byte length and that many bytes of (`uint16`, `uint64`) pairs.
    pub(super) fn id_map(&mut self, field: &str) -> Result<BTreeMap<u16, u64>, String> {
        let mut map = BTreeMap::new();
        let b = self.bytes32(field)?;
        for (k, v) in entries(b, field, 10, |e| (le_u16(&e[..2]), le_u64(&e[2..])))? {
            if map.insert(k, v).is_some() {
                return Err(format!("field '{field}' repeats the key {k}"));
            }
        }
        Ok(map)
    }

    /// Everything left.
    pub(super) fn rest(&mut self) -> &'a [u8] {
        let s = &self.body[self.pos..];
        self.pos = self.body.len();
        s
    }

    /// Fails unless every byte was read.
    pub(super) fn end(&self) -> Result<(), String> {
        match self.left() {
            0 => Ok(()),
            n => Err(format!("{n} bytes left over after the last field")),
        }
    }
}

/// The bytes `b` of the field `field` as `size`-byte entries, each handed to `entry`.
pub(super) fn entries<T>(
    b: &[u8],
    field: &str,
    size: usize,
    entry: impl FnMut(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    if b.len() % size != 0 {
        return Err(format!(
            "field '{field}' has {} bytes, not a whole number of {size}-byte entries",
            b.len()
        ));
    }
    Ok(b.chunks_exact(size).map(entry).collect())
}

/// A little-endian `uint16` of exactly two bytes.
fn le_u16(b: &[u8]) -> u16 {
    u16::from_le_bytes([b[0], b[1]])
}

/// A little-endian `uint64` of exactly eight bytes.
pub(super) fn le_u64(b: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(b);
    u64::from_le_bytes(a)
}
