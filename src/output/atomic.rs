//! The crate's one write-then-rename: a file is written as `<path>.tmp` beside its final name
//! (so the rename stays on one file system) and renamed when complete. A [`Pending`] dropped
//! before [`Pending::commit`] removes its temporary file, so no reader ever sees half a file
//! and a failed write leaves nothing behind. Used by the Parquet writer, the MCAP recorder and
//! every small file the commands write (specs, manifests).

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// A file being written under its temporary name.
#[derive(Debug)]
pub struct Pending {
    path: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

/// `NAME.ext` → `NAME.ext.tmp`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

impl Pending {
    /// Creates (or truncates) `<path>.tmp` for writing.
    pub fn create(path: &Path) -> io::Result<(Pending, File)> {
        let pending = Pending {
            path: path.to_path_buf(),
            tmp: tmp_path(path),
            committed: false,
        };
        let file = File::create(&pending.tmp)?;
        Ok((pending, file))
    }

    /// The final name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary name being written.
    pub fn tmp(&self) -> &Path {
        &self.tmp
    }

    /// Renames the finished temporary file to its final name. The caller has flushed (and
    /// where it matters synced) and closed its file.
    pub fn commit(mut self) -> io::Result<()> {
        std::fs::rename(&self.tmp, &self.path)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Pending {
    /// Best effort: an error here has nobody to go to.
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` through its temporary name.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    use std::io::Write as _;
    let (pending, mut file) = Pending::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()?;
    drop(file);
    pending.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_file_appears_whole_and_a_dropped_one_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.yaml");
        write_atomically(&path, b"x: 1\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"x: 1\n");
        assert!(!tmp_path(&path).exists());

        let other = dir.path().join("b.yaml");
        let (pending, _file) = Pending::create(&other).unwrap();
        assert!(pending.tmp().exists());
        drop(pending);
        assert!(!tmp_path(&other).exists() && !other.exists());
    }
}
