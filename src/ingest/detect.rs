//! Format detection from content, never from the file name.
//!
//! A directory is a ROS 2 bag when it holds `metadata.yaml`; a file is MCAP by its magic, a
//! ROS 1 bag by its `#ROSBAG V2.0` line, a ROS 2 single-file bag by the sqlite header; a
//! `metadata.yaml` file stands for its bag directory.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::error::IngestError;

/// What a path holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Detected {
    Mcap,
    Rosbag1,
    /// A ROS 2 bag directory (the path is the directory).
    Rosbag2Dir(PathBuf),
    /// A single sqlite `.db3` file.
    Rosbag2Db3,
}

const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";
const ROSBAG_PREFIX: &[u8] = b"#ROSBAG V";
const ROSBAG_V2: &[u8] = b"#ROSBAG V2.0\n";

/// Looks at `path` and says which reader opens it.
pub fn detect(path: &Path) -> Result<Detected, IngestError> {
    let meta = std::fs::metadata(path).map_err(|e| IngestError::io(path, e))?;
    if meta.is_dir() {
        if path.join("metadata.yaml").is_file() {
            return Ok(Detected::Rosbag2Dir(path.to_path_buf()));
        }
        return Err(IngestError::NotRecording {
            path: path.to_path_buf(),
            reason: "a directory without metadata.yaml".into(),
        });
    }
    if meta.len() == 0 {
        return Err(IngestError::Empty {
            path: path.to_path_buf(),
        });
    }
    let mut head = Vec::with_capacity(64);
    std::fs::File::open(path)
        .and_then(|f| f.take(64).read_to_end(&mut head))
        .map_err(|e| IngestError::io(path, e))?;
    classify(path, &head)
}

fn classify(path: &Path, head: &[u8]) -> Result<Detected, IngestError> {
    if head.starts_with(super::mcap_reader::MAGIC) {
        return Ok(Detected::Mcap);
    }
    if head.starts_with(ROSBAG_V2) {
        return Ok(Detected::Rosbag1);
    }
    if head.starts_with(ROSBAG_PREFIX) {
        let line = head.split(|&b| b == b'\n').next().unwrap_or(head);
        let version = String::from_utf8_lossy(&line[ROSBAG_PREFIX.len()..]).into_owned();
        return Err(IngestError::UnsupportedVersion {
            path: path.to_path_buf(),
            format: "ROS 1 bag",
            version,
        });
    }
    if head.starts_with(SQLITE_MAGIC) {
        return Ok(Detected::Rosbag2Db3);
    }
    if head.starts_with(b"rosbag2_bagfile_information")
        && let Some(dir) = path.parent()
    {
        {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            return Ok(Detected::Rosbag2Dir(dir.to_path_buf()));
        }
    }
    Err(IngestError::NotRecording {
        path: path.to_path_buf(),
        reason: "no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_decides() {
        let p = Path::new("x.bag");
        assert_eq!(classify(p, b"\x89MCAP0\r\nrest").unwrap(), Detected::Mcap);
        assert_eq!(classify(p, b"#ROSBAG V2.0\nE").unwrap(), Detected::Rosbag1);
        assert_eq!(
            classify(p, b"SQLite format 3\0....").unwrap(),
            Detected::Rosbag2Db3
        );
        assert_eq!(
            classify(p, b"#ROSBAG V1.2\n").unwrap_err().to_string(),
            "x.bag: unsupported ROS 1 bag version \"1.2\""
        );
        assert_eq!(
            classify(p, b"hello").unwrap_err().to_string(),
            "x.bag: not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)"
        );
    }
}
