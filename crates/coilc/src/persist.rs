//! File I/O the CLI, the C ABI and the Python binding share: durable,
//! atomic writes of results and learning states, and size-capped reads of
//! every input.
//!
//! The library computes and reads its inputs; [`write_atomic`] is its only
//! writer, so that "a crash loses nothing learned" is implemented once, and
//! [`read_capped`] its only reader, so that no input — a mistyped path to
//! `/dev/zero`, a sparse file, a runaway log named `.csv` — can make it
//! allocate more than [`MAX_INPUT_BYTES`].

use std::fs;
use std::io::{Read, Write};
use std::path::Path;

/// The size cap on every file the library reads (experiment, CSV
/// trajectory, URDF, learning state): 256 MiB, far above any real
/// experiment, trajectory, robot description or learning state (the
/// largest state a grid allows, `MAX_STATE_VALUES` numbers as JSON, is
/// smaller).
pub const MAX_INPUT_BYTES: u64 = 256 << 20;

/// Reads at most `cap` bytes of `path`: the whole file when it has at most
/// `cap` bytes, else an error of kind `InvalidData` whose message names the
/// file and the cap. Never trusts the file's stated length (a device such
/// as `/dev/zero` states none): it reads in 64 KiB pieces into a buffer
/// that never holds more than `cap` bytes, and stops at the first byte past
/// the cap. A folder is refused by name.
pub fn read_capped(path: &Path, cap: u64) -> std::io::Result<Vec<u8>> {
    let mut file = fs::File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("`{}` is a folder, not a file", path.display()),
        ));
    }
    let too_large = || {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "`{}` is larger than the {} cap on input files ({cap} bytes)",
                path.display(),
                human_bytes(cap)
            ),
        )
    };
    // A regular file states its length: refuse it without reading.
    if meta.is_file() && meta.len() > cap {
        return Err(too_large());
    }
    let cap = usize::try_from(cap).unwrap_or(usize::MAX);
    let mut bytes: Vec<u8> = Vec::new();
    if meta.is_file() {
        bytes.reserve_exact(meta.len() as usize);
    }
    let mut chunk = vec![0u8; 64 << 10];
    loop {
        let got = match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(k) => k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if got > cap - bytes.len() {
            return Err(too_large());
        }
        // Grow by doubling, but never past the cap.
        if bytes.capacity() - bytes.len() < got {
            let want = (bytes.capacity() * 2).max(bytes.len() + got).min(cap);
            bytes.reserve_exact(want - bytes.len());
        }
        bytes.extend_from_slice(&chunk[..got]);
    }
    Ok(bytes)
}

/// `cap` as `256 MiB`, `16 KiB` or `100 bytes` (for messages).
fn human_bytes(cap: u64) -> String {
    if cap >= 1 << 20 && cap.is_multiple_of(1 << 20) {
        format!("{} MiB", cap >> 20)
    } else if cap >= 1 << 10 && cap.is_multiple_of(1 << 10) {
        format!("{} KiB", cap >> 10)
    } else {
        format!("{cap} bytes")
    }
}
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder
/// with a name no other writer uses (`.NAME.tmp-PID-N`, created with
/// `create_new`), synced, renamed over `path`, and the folder synced so the
/// rename itself is durable. A reader sees the old file or the new one,
/// never a part; on error the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("`{}` does not name a file", path.display()),
        )
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // The rename is durable once the folder is; a folder that cannot be
    // opened for syncing (some file systems) does not undo the write.
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
