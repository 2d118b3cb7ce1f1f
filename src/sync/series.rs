//! Every message of one topic decoded into its typed value, in log-time order: the small
//! streams (ground truth, joint states, events) that a stage reads whole.

use crate::ingest::{ReadFilter, Recording};
use crate::msg::typed::TypedMessage;

use super::error::{SyncError, is_type, wire_format};

/// The messages of `topic` as `M`, with their log times, in log-time order. Empty when the
/// recording has no such topic; a channel of another type, a read error or a message that does
/// not decode is the error (naming the file, the topic and the log time).
pub fn typed_series<M: TypedMessage>(
    rec: &Recording,
    topic: &str,
) -> Result<Vec<(i64, M)>, SyncError> {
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
    if formats.iter().all(Option::is_none) {
        return Ok(Vec::new());
    }
    let filter = ReadFilter {
        topics: vec![topic.to_string()],
        ..ReadFilter::all()
    };
    let mut out = Vec::new();
    rec.messages(&filter).try_for_each_ref(|m| {
        let Some(Some(format)) = formats.get(m.channel) else {
            return Ok::<(), SyncError>(());
        };
        let msg = M::decode(m.data, *format).map_err(|error| SyncError::Decode {
            path: rec.path().to_path_buf(),
            topic: topic.to_string(),
            log_time_ns: m.log_time_ns,
            error: Box::new(error),
        })?;
        out.push((m.log_time_ns, msg));
        Ok(())
    })?;
    out.sort_by_key(|(t, _)| *t);
    Ok(out)
}
