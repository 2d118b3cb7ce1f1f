//! [`PipelinedRecorder`]: the caller encodes CDR, a writer thread compresses and writes.
//!
//! Compression is most of a recording's cost (zstd over ~1.4 GB of pixels for a 60 s run), so
//! it runs on its own thread while the caller goes on rendering. Jobs travel over a bounded
//! `std::sync::mpsc::sync_channel` (memory stays at `queue_len` messages; a full queue makes
//! the caller wait) and are applied in the order they were sent, to one [`Recorder`], so the
//! file is byte-identical to the one the same calls on a plain [`Recorder`] write.
//!
//! After the writer thread fails it stops reading; the caller's next call (or `finish`)
//! returns that error.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use super::recorder::{RecordError, RecordSummary, Recorder};
use crate::msg::CdrEncode;

/// One call, as the writer thread replays it.
enum Job {
    Message {
        topic: String,
        type_name: &'static str,
        log_time_ns: i64,
        data: Vec<u8>,
    },
    Attachment {
        name: String,
        media_type: String,
        log_time_ns: i64,
        data: Vec<u8>,
    },
    Metadata {
        name: String,
        entries: BTreeMap<String, String>,
    },
    /// Sent by `finish` only: a queue closed without it (the caller dropped the
    /// recorder, e.g. on its own error) leaves no file, as a dropped [`Recorder`] does.
    Finish,
}

type Outcome = Result<RecordSummary, RecordError>;

/// A [`Recorder`] driven from a writer thread. Same calls, same bytes.
pub struct PipelinedRecorder {
    path: PathBuf,
    tx: Option<SyncSender<Job>>,
    handle: Option<JoinHandle<Outcome>>,
}

fn apply(recorder: &mut Recorder, job: Job) -> Result<(), RecordError> {
    match job {
        Job::Message {
            topic,
            type_name,
            log_time_ns,
            data,
        } => recorder.write_cdr(&topic, type_name, log_time_ns, &data),
        Job::Attachment {
            name,
            media_type,
            log_time_ns,
            data,
        } => recorder.attachment(&name, &media_type, log_time_ns, &data),
        Job::Metadata { name, entries } => recorder.metadata(&name, &entries),
        // Handled by `run`.
        Job::Finish => Ok(()),
    }
}

fn run(mut recorder: Recorder, rx: Receiver<Job>) -> Outcome {
    for job in rx {
        if let Job::Finish = job {
            return recorder.finish();
        }
        apply(&mut recorder, job)?;
    }
    Err(RecordError::Abandoned {
        path: recorder.path().to_path_buf(),
    })
}

impl PipelinedRecorder {
    /// Moves `recorder` to a new writer thread that takes up to `queue_len` jobs ahead.
    pub fn spawn(recorder: Recorder, queue_len: usize) -> Result<Self, RecordError> {
        let path = recorder.path().to_path_buf();
        let (tx, rx) = sync_channel(queue_len);
        let handle = std::thread::Builder::new()
            .name("synth-recorder".into())
            .spawn(move || run(recorder, rx))
            .map_err(|source| RecordError::Io {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            path,
            tx: Some(tx),
            handle: Some(handle),
        })
    }

    /// Encodes `msg` on this thread and queues it for `topic`.
    pub fn write<M: CdrEncode>(
        &mut self,
        topic: &str,
        log_time_ns: i64,
        msg: &M,
    ) -> Result<(), RecordError> {
        let data = msg.to_cdr().map_err(|source| RecordError::Encode {
            path: self.path.clone(),
            topic: topic.to_owned(),
            source,
        })?;
        self.write_cdr(topic, M::TYPE_NAME, log_time_ns, data)
    }

    /// Queues an already-encoded message.
    pub fn write_cdr(
        &mut self,
        topic: &str,
        type_name: &'static str,
        log_time_ns: i64,
        data: Vec<u8>,
    ) -> Result<(), RecordError> {
        self.send(Job::Message {
            topic: topic.to_owned(),
            type_name,
            log_time_ns,
            data,
        })
    }

    /// Queues an attachment.
    pub fn attachment(
        &mut self,
        name: &str,
        media_type: &str,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.send(Job::Attachment {
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            log_time_ns,
            data: data.to_vec(),
        })
    }

    /// Queues a metadata record.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.send(Job::Metadata {
            name: name.to_owned(),
            entries: entries.clone(),
        })
    }

    /// Waits for the writer thread to write everything queued and finish the file.
    pub fn finish(mut self) -> Outcome {
        self.send(Job::Finish)?;
        self.tx = None;
        self.join()
    }

    fn send(&mut self, job: Job) -> Result<(), RecordError> {
        let sent = match &self.tx {
            Some(tx) => tx.send(job).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // The thread stopped reading: it failed. Its error explains why.
        self.tx = None;
        match self.join() {
            Err(e) => Err(e),
            Ok(_) => Err(RecordError::WriterThread {
                path: self.path.clone(),
            }),
        }
    }

    fn join(&mut self) -> Outcome {
        let lost = || RecordError::WriterThread {
            path: self.path.clone(),
        };
        match self.handle.take() {
            Some(handle) => handle.join().unwrap_or_else(|_| Err(lost())),
            None => Err(lost()),
        }
    }
}

impl Drop for PipelinedRecorder {
    /// Closes the queue without `Finish`: the thread drops its recorder (no file is left) and
    /// this waits for it.
    fn drop(&mut self) {
        self.tx = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}
