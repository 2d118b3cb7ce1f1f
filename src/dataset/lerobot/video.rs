//! MP4 videos for `--video`: raw RGB frames piped into an `ffmpeg` found on `PATH`, one
//! process per video file, H.264 (`libx264`) where that ffmpeg has it, else AV1 (`libsvtav1`,
//! then `libaom-av1`), 4:2:0 (`yuv420p`), a keyframe every 2 frames (LeRobot's `g`, so that
//! frames decode quickly at any timestamp), constant frame rate. Frame n of a file is at n / fps
//! s, so an episode that starts at frame m starts at m / fps in the file.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use super::super::DatasetError;

/// A video encoder ffmpeg has, with how LeRobot names its codec and the settings used.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoder {
    pub ffmpeg: PathBuf,
    /// ffmpeg's encoder (`libx264`, `libsvtav1`, `libaom-av1`).
    pub name: &'static str,
    /// The codec as PyAV's `canonical_name` gives it (`h264`, `av1`): LeRobot's `video.codec`.
    pub codec: &'static str,
    pub crf: u32,
    pub preset: Option<&'static str>,
}

/// The keyframe interval (LeRobot's default `g`).
pub const GOP: u32 = 2;

/// The encoders tried, in order: (ffmpeg name, codec, crf, preset).
const ENCODERS: [(&str, &str, u32, Option<&str>); 3] = [
    ("libx264", "h264", 23, Some("veryfast")),
    ("libsvtav1", "av1", 30, Some("12")),
    ("libaom-av1", "av1", 30, None),
];

/// `name` on `PATH`, if there.
fn on_path(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(name))
            .find(|p| p.is_file())
    })
}

impl Encoder {
    /// The first of the encoders ffmpeg has; `--video` without an ffmpeg on `PATH`, or with
    /// one that has none of them, is the error.
    pub fn find() -> Result<Encoder, DatasetError> {
        let ffmpeg = on_path("ffmpeg").ok_or_else(|| {
            DatasetError::Options(
                "--video needs ffmpeg on PATH to encode the MP4 videos (e.g. apt-get install ffmpeg); without --video the images go into the data files"
                    .to_string(),
            )
        })?;
        let out = Command::new(&ffmpeg)
            .args(["-hide_banner", "-encoders"])
            .output()
            .map_err(|e| DatasetError::io(&ffmpeg, "running ffmpeg -encoders", e))?;
        let listed = String::from_utf8_lossy(&out.stdout);
        let has = |name: &str| {
            listed
                .lines()
                .any(|l| l.split_whitespace().nth(1) == Some(name))
        };
        ENCODERS
            .iter()
            .find(|(name, ..)| has(name))
            .map(|&(name, codec, crf, preset)| Encoder {
                ffmpeg: ffmpeg.clone(),
                name,
                codec,
                crf,
                preset,
            })
            .ok_or_else(|| {
                DatasetError::Options(format!(
                    "--video: {} has none of the encoders libx264, libsvtav1, libaom-av1",
                    ffmpeg.display()
                ))
            })
    }
}

/// One MP4 being written by ffmpeg from raw RGB frames.
pub struct VideoFile {
    pub path: PathBuf,
    log: PathBuf,
    child: Child,
    stdin: Option<ChildStdin>,
    /// Frames written so far.
    pub frames: u64,
}

impl VideoFile {
    /// Starts ffmpeg writing `path` (its messages go to `path` with `.log` added).
    pub fn start(
        encoder: &Encoder,
        path: &Path,
        width: u32,
        height: u32,
        fps: u32,
    ) -> Result<VideoFile, DatasetError> {
        if !width.is_multiple_of(2) || !height.is_multiple_of(2) {
            return Err(DatasetError::Options(format!(
                "--video: the frames are {width}x{height}; 4:2:0 video needs an even width and height (leave out --video to keep the images)"
            )));
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| DatasetError::io(dir, "creating the video folder", e))?;
        }
        let log = path.with_extension("mp4.log");
        let log_file = std::fs::File::create(&log)
            .map_err(|e| DatasetError::io(&log, "creating ffmpeg's log", e))?;
        let mut cmd = Command::new(&encoder.ffmpeg);
        cmd.args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{width}x{height}")])
            .args(["-framerate", &fps.to_string(), "-i", "pipe:0"])
            .args(["-c:v", encoder.name, "-pix_fmt", "yuv420p"])
            .args(["-g", &GOP.to_string(), "-crf", &encoder.crf.to_string()]);
        match (encoder.name, encoder.preset) {
            ("libaom-av1", _) => {
                cmd.args(["-b:v", "0", "-cpu-used", "8"]);
            }
            (_, Some(p)) => {
                cmd.args(["-preset", p]);
            }
            _ => {}
        }
        cmd.args(["-r", &fps.to_string(), "-f", "mp4"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::from(log_file));
        let mut child = cmd
            .spawn()
            .map_err(|e| DatasetError::io(&encoder.ffmpeg, "starting ffmpeg", e))?;
        let stdin = child.stdin.take();
        Ok(VideoFile {
            path: path.to_path_buf(),
            log,
            child,
            stdin,
            frames: 0,
        })
    }

    /// Appends one frame (`width·height·3` bytes of RGB).
    pub fn push(&mut self, rgb: &[u8]) -> Result<(), DatasetError> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failure("ffmpeg's input is closed"));
        };
        if stdin.write_all(rgb).is_err() {
            return Err(self.failure("ffmpeg stopped taking frames"));
        }
        self.frames += 1;
        Ok(())
    }

    /// Bytes of the file so far (ffmpeg writes as it goes).
    pub fn bytes_on_disk(&self) -> u64 {
        std::fs::metadata(&self.path).map_or(0, |m| m.len())
    }

    /// Closes ffmpeg's input and waits for the file; ffmpeg failing is the error, with its
    /// last message.
    pub fn finish(mut self) -> Result<PathBuf, DatasetError> {
        drop(self.stdin.take());
        let status = self
            .child
            .wait()
            .map_err(|e| DatasetError::io(&self.path, "waiting for ffmpeg", e))?;
        if !status.success() {
            return Err(self.failure("ffmpeg failed"));
        }
        let _ = std::fs::remove_file(&self.log);
        Ok(self.path.clone())
    }

    /// An error naming the file, with ffmpeg's last message where it left one.
    fn failure(&mut self, what: &str) -> DatasetError {
        drop(self.stdin.take());
        let _ = self.child.wait();
        let said = std::fs::read_to_string(&self.log).unwrap_or_default();
        let last = said.lines().rev().find(|l| !l.trim().is_empty());
        let message = match last {
            Some(l) => format!("{what}: {}", l.trim()),
            None => what.to_string(),
        };
        DatasetError::io(
            &self.path,
            "encoding the video",
            std::io::Error::other(message),
        )
    }
}

impl Drop for VideoFile {
    fn drop(&mut self) {
        if self.stdin.is_some() {
            drop(self.stdin.take());
            let _ = self.child.wait();
        }
    }
}
