//! Output files that appear whole or not at all: written to a temporary file beside the
//! target, renamed over it on [`AtomicFile::commit`]. Dropped without commit (an error, a
//! panic), the temporary file is removed and no half-written output is left behind.

use crate::error::{FormatError, Result};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tempfile::NamedTempFile;

/// A file being written atomically.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    temp: NamedTempFile,
}

impl AtomicFile {
    /// Starts writing `path` (its directory must exist and be writable).
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        // A temporary file is private (0600); the output it becomes is an ordinary file.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        let temp = builder.tempfile_in(&dir).map_err(|e| FormatError::io(&path, e))?;
        Ok(Self { path, temp })
    }
    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// The temporary file, for writing.
    pub fn file(&mut self) -> &mut std::fs::File {
        self.temp.as_file_mut()
    }
    /// A buffered writer over the temporary file.
    pub fn writer(&mut self) -> BufWriter<&mut std::fs::File> {
        BufWriter::with_capacity(1 << 20, self.temp.as_file_mut())
    }
    /// Flushes, syncs and renames the temporary file over the target.
    pub fn commit(mut self) -> Result<()> {
        let path = self.path.clone();
        self.temp.as_file_mut().flush().map_err(|e| FormatError::io(&path, e))?;
        self.temp.persist(&path).map_err(|e| FormatError::io(&path, e.error))?;
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    let p = f.path().to_path_buf();
    f.file().write_all(bytes).map_err(|e| FormatError::io(p, e))?;
    f.commit()
}

/// Writes headerless records of `N` little-endian `f64` (SBET, SMRMSG) atomically.
pub fn write_f64_records<const N: usize>(
    path: impl AsRef<Path>,
    records: impl IntoIterator<Item = [f64; N]>,
) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    let p = f.path().to_path_buf();
    {
        let mut w = f.writer();
        for r in records {
            for v in r {
                w.write_all(&v.to_le_bytes()).map_err(|e| FormatError::io(&p, e))?;
            }
        }
        w.flush().map_err(|e| FormatError::io(&p, e))?;
    }
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        {
            let mut f = AtomicFile::create(&target).unwrap();
            f.file().write_all(b"partial").unwrap();
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_atomic(&target, b"whole").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o644, "outputs are readable like any file");
        }
    }

    #[test]
    fn unwritable_directory_is_an_error_naming_the_file() {
        let e = AtomicFile::create("/nonexistent-dir/out.csv").unwrap_err().to_string();
        assert!(e.contains("/nonexistent-dir/out.csv"), "{e}");
    }
}
