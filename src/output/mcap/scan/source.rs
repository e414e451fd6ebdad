//! The bytes a scan reads: a [`Source`] gives random access to a file or to bytes in memory,
//! one range at a time, and fails (never returns fewer bytes) when a range is not all there.
//! A [`FileSource`] keeps the size the file had when it was opened, so a file that changes
//! while it is read fails with a read error, never with a mixture.

/// The bytes a scan reads: random access to a file or to bytes in memory, never more than a
/// record at a time.
pub trait Source {
    /// Its size \[bytes\].
    fn size(&self) -> u64;
    /// Fills `out` with the bytes from `pos` on; fails if they are not all there.
    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()>;
}

impl Source for [u8] {
    fn size(&self) -> u64 {
        self.len() as u64
    }

    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()> {
        let end = pos.checked_add(out.len() as u64);
        match end {
            Some(end) if end <= self.len() as u64 => {
                out.copy_from_slice(&self[pos as usize..end as usize]);
                Ok(())
            }
            _ => Err(std::io::ErrorKind::UnexpectedEof.into()),
        }
    }
}

/// A file of a fixed size (the one it had when it was opened: a file that changes while it
/// is read fails with a read error, never with a mixture).
pub struct FileSource {
    file: std::fs::File,
    size: u64,
}

impl FileSource {
    /// `file`, of `size` bytes.
    pub fn new(file: std::fs::File, size: u64) -> Self {
        Self { file, size }
    }
}

impl Source for FileSource {
    fn size(&self) -> u64 {
        self.size
    }

    fn read_at(&self, pos: u64, out: &mut [u8]) -> std::io::Result<()> {
        if pos
            .checked_add(out.len() as u64)
            .is_none_or(|end| end > self.size)
        {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::FileExt::read_exact_at(&self.file, out, pos)
        }
        #[cfg(windows)]
        {
            let (mut pos, mut out) = (pos, out);
            while !out.is_empty() {
                match std::os::windows::fs::FileExt::seek_read(&self.file, out, pos)? {
                    0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                    n => {
                        pos += n as u64;
                        out = &mut out[n..];
                    }
                }
            }
            Ok(())
        }
    }
}
