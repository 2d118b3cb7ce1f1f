//! The run id: the content hash that every output row carries, so tables of one log join.
//!
//! BLAKE3 (the `blake3` crate: SIMD, about 1 GB/s and more on one core here, 256-bit, a
//! published specification) over the bytes of the files the recording was read from, as
//! lowercase hex (64 characters):
//! - one file (an `.mcap`, a `.bag`, a `.db3`): BLAKE3 of its bytes — what `b3sum FILE` prints;
//! - several files (a ROS 2 bag directory split into several storage files, in the order
//!   `inspect` lists them under `files`): BLAKE3 of the concatenated 32-byte BLAKE3 hashes of
//!   each file, in that order.
//!
//! A ROS 2 bag directory is hashed by its storage files (`.db3`, `.mcap`), not its
//! `metadata.yaml`: a bag of one storage file has that file's `b3sum`.
//!
//! The id depends on content only: a copied or renamed log keeps its id.

use std::fs::File;
use std::path::Path;

use super::error::OutputError;
use crate::ingest::Recording;

/// The run id of an open recording (see the module doc).
pub fn run_id(recording: &Recording) -> Result<String, OutputError> {
    run_id_of_files(&recording.info().files)
}

/// The run id of a log made of `files`, in order.
pub fn run_id_of_files(files: &[impl AsRef<Path>]) -> Result<String, OutputError> {
    match files {
        [one] => Ok(hash_file(one.as_ref())?.to_hex().to_string()),
        several => {
            let mut outer = blake3::Hasher::new();
            for file in several {
                outer.update(hash_file(file.as_ref())?.as_bytes());
            }
            Ok(outer.finalize().to_hex().to_string())
        }
    }
}

fn hash_file(path: &Path) -> Result<blake3::Hash, OutputError> {
    let file = File::open(path).map_err(|e| OutputError::io(path, "cannot read to hash", e))?;
    let mut hasher = blake3::Hasher::new();
    hasher
        .update_reader(file)
        .map_err(|e| OutputError::io(path, "cannot read to hash", e))?;
    Ok(hasher.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_file_hashes_to_its_blake3_and_several_to_the_hash_of_hashes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        std::fs::write(&a, b"abc").expect("write");
        std::fs::write(&b, b"").expect("write");
        // The BLAKE3 test vector of "abc" (the reference implementation's README).
        assert_eq!(
            run_id_of_files(&[&a]).expect("hashes"),
            "6437b3ac38465133ffb63b75273a8db548c558465d79db03fd359c6cd5bd9d85"
        );
        let mut outer = blake3::Hasher::new();
        outer.update(blake3::hash(b"abc").as_bytes());
        outer.update(blake3::hash(b"").as_bytes());
        assert_eq!(
            run_id_of_files(&[&a, &b]).expect("hashes"),
            outer.finalize().to_hex().to_string()
        );
        let missing = dir.path().join("missing");
        assert!(matches!(
            run_id_of_files(&[&missing]),
            Err(OutputError::Io { .. })
        ));
    }
}
