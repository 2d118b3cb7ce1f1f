//! Every message of one topic decoded into its typed value, in log-time order: the small
//! streams (ground truth, joint states, events) that a stage reads whole.

use crate::ingest::{ReadFilter, Recording};
use crate::msg::WireFormat;
use crate::msg::typed::TypedMessage;

use super::error::{SyncError, is_type, wire_format};

/// The messages of `topic` as `M`, with their log times, in log-time order. Empty when the
/// recording has no such topic; a channel of another type, a read error or a message that does
/// not decode is the error (naming the file, the topic and the log time).
pub fn typed_series<M: TypedMessage>(
    rec: &Recording,
    topic: &str,
) -> Result<Vec<(i64, M)>, SyncError> {
    let mut series = Series::<M>::new(rec, topic)?;
    if series.is_absent() {
        return Ok(Vec::new());
    }
    let filter = ReadFilter {
        topics: vec![topic.to_string()],
        ..ReadFilter::all()
    };
    rec.messages(&filter)
        .try_for_each_ref(|m| series.take(rec, m.channel, m.log_time_ns, m.data))?;
    Ok(series.finish())
}

/// One topic's messages decoded as they pass by, for a reader that visits several topics in one
/// pass over the recording (see [`crate::sync::TfBuffer::from_recording_and`]).
pub struct Series<M> {
    topic: String,
    formats: Vec<Option<WireFormat>>,
    out: Vec<(i64, M)>,
}

impl<M: TypedMessage> Series<M> {
    /// Checks the type of `topic`'s channels in `rec`.
    pub fn new(rec: &Recording, topic: &str) -> Result<Series<M>, SyncError> {
        let mut formats = Vec::with_capacity(rec.channels().len());
        for ch in rec.channels() {
            if ch.topic != topic {
                formats.push(None);
                continue;
            }
            if !is_type(&ch.message_type, M::TYPE_NAME) {
                return Err(SyncError::WrongType {
                    path: rec.path().to_path_buf(),
                    topic: ch.topic.clone(),
                    found: ch.message_type.clone(),
                    expected: M::TYPE_NAME,
                });
            }
            formats.push(Some(wire_format(rec, ch)?));
        }
        Ok(Series {
            topic: topic.to_string(),
            formats,
            out: Vec::new(),
        })
    }

    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Whether the recording has no channel of the topic.
    pub fn is_absent(&self) -> bool {
        self.formats.iter().all(Option::is_none)
    }

    /// Decodes one message if it is on the topic's channels and hands it to `use_it` (log
    /// time, message) instead of keeping it.
    pub fn take_with(
        &mut self,
        rec: &Recording,
        channel: usize,
        log_time_ns: i64,
        data: &[u8],
        use_it: impl FnOnce(i64, M),
    ) -> Result<(), SyncError> {
        let Some(Some(format)) = self.formats.get(channel) else {
            return Ok(());
        };
        let msg = M::decode(data, *format).map_err(|error| SyncError::Decode {
            path: rec.path().to_path_buf(),
            topic: self.topic.clone(),
            log_time_ns,
            error: Box::new(error),
        })?;
        use_it(log_time_ns, msg);
        Ok(())
    }

    /// Decodes one message if it is on the topic's channels.
    pub fn take(
        &mut self,
        rec: &Recording,
        channel: usize,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), SyncError> {
        let mut taken = None;
        self.take_with(rec, channel, log_time_ns, data, |t, m| taken = Some((t, m)))?;
        self.out.extend(taken);
        Ok(())
    }

    /// The messages taken, in log-time order.
    pub fn finish(mut self) -> Vec<(i64, M)> {
        self.out.sort_by_key(|(t, _)| *t);
        self.out
    }
}
