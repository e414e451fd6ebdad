//! Bounded reads of the files freefloat takes as input (scenarios, URDF files, meshes,
//! baselines, tolerances, logs): a file is opened without blocking (a FIFO cannot hang the
//! open), must be a regular file (never `/dev/zero`, a FIFO, a socket or a folder), and is read
//! only when its size is within the cap of its kind, and then never beyond the cap, should it
//! grow meanwhile. Every cap is far above what a real file of the kind holds and far below what
//! would strain the memory of the machine reading it.

use std::io::Read as _;
use std::path::Path;

/// Largest scenario file \[bytes\]: the shipped scenarios are 1 to 5 kB, and the longest a
/// scenario written link by link can usefully be (the model's limits bound its bodies) is a
/// few hundred kB; 1 MiB leaves room and keeps `toml` parsing instant.
pub const SCENARIO_MAX_BYTES: u64 = 1 << 20;

/// Largest URDF file \[bytes\]: the shipped arms are 10 to 20 kB, and published robots
/// (Franka, KUKA, UR, a humanoid's hundred links) stay below 1 MB of XML since their geometry
/// lives in mesh files; 16 MiB leaves room for generated URDFs of thousands of links.
pub const URDF_MAX_BYTES: u64 = 16 << 20;

/// Largest baseline file \[bytes\]: a shipped baseline is 2 to 4 kB (a few dozen figures per
/// plant); 4 MiB is a thousand times that.
pub const BASELINE_MAX_BYTES: u64 = 4 << 20;

/// Largest tolerances file \[bytes\]: the shipped one is 3 kB (a band per figure, a few
/// overrides); 1 MiB is ample.
pub const TOLERANCES_MAX_BYTES: u64 = 1 << 20;

/// Largest mesh embedded in a log \[bytes\]: a detailed arm link in STL or glTF is 0.1 to
/// 5 MB; a larger one is a scan or a CAD export that a log people share should not carry
/// (it is left out, with a warning naming its size and this cap).
pub const MESH_MAX_BYTES: u64 = 32 << 20;

/// Most mesh bytes one scenario embeds, every visual counting its file's size (each visual's
/// entry in the log carries the bytes) \[bytes\]: a whole detailed robot is 10 to 50 MB of
/// meshes; past 128 MiB the next mesh is left out, with a warning naming the sizes. (Each
/// log carries them once, on the reference's scene.)
pub const MESHES_MAX_BYTES: u64 = 128 << 20;

/// Why a file could not be read within its bounds.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file is not a regular file.
    #[error("is {kind}, not a regular file: {what} files are read from regular files only")]
    NotRegular {
        /// What it is (`a character device`, `a FIFO`, `a folder`).
        kind: &'static str,
        /// The kind of input (`scenario`, `URDF`).
        what: &'static str,
    },
    /// The file is larger than its kind may be.
    #[error("is {size} bytes, more than the {cap} bytes a {what} file may have")]
    TooLarge {
        /// Its size (at least; it may have grown).
        size: u64,
        /// The cap of its kind.
        cap: u64,
        /// The kind of input.
        what: &'static str,
    },
}

/// What a file that is not regular is, for messages.
fn kind_of(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else {
        "not a file"
    }
}

fn invalid(e: ReadError) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, e)
}

/// Opens `path` for reading without blocking (a FIFO with no writer would block a plain open)
/// and checks that it is a regular file; returns it with its size.
pub fn open_regular(path: &Path, what: &'static str) -> std::io::Result<(std::fs::File, u64)> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(invalid(ReadError::NotRegular {
            kind: kind_of(meta.file_type()),
            what,
        }));
    }
    Ok((file, meta.len()))
}

/// The bytes of the regular file `path`, at most `cap` of them: a larger file is refused
/// before anything is read (and one that grows past `cap` while being read, when it does).
/// `what` names the kind of input in errors. Errors are I/O errors whose inner error is a
/// [`ReadError`] when a bound is broken.
pub fn read_capped(path: &Path, cap: u64, what: &'static str) -> std::io::Result<Vec<u8>> {
    let (file, size) = open_regular(path, what)?;
    if size > cap {
        return Err(invalid(ReadError::TooLarge { size, cap, what }));
    }
    let mut buf = Vec::with_capacity(size as usize);
    file.take(cap + 1).read_to_end(&mut buf)?;
    if buf.len() as u64 > cap {
        return Err(invalid(ReadError::TooLarge {
            size: buf.len() as u64,
            cap,
            what,
        }));
    }
    Ok(buf)
}

/// [`read_capped`] as UTF-8 text.
pub fn read_text_capped(path: &Path, cap: u64, what: &'static str) -> std::io::Result<String> {
    String::from_utf8(read_capped(path, cap, what)?).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}
