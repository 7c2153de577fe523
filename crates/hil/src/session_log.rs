//! Reading session logs (MCAP) without trusting them: the reader behind `cdpr report`,
//! `cdpr report --validate` and the summary a session draws at its end.
//!
//! The mcap crate's streaming readers (`MessageStream`) trust the length of a record inside
//! a compressed chunk: one flipped bit there makes them reserve the claimed length (up to
//! 2^64 bytes) and the process aborts. This reader walks the file's top-level records with
//! the crate's sans-io [`LinearReader`], so it knows each record's offset, and reads every
//! chunk on its own:
//!
//! * a chunk whose declared uncompressed size exceeds [`CHUNK_LIMIT`], or whose compression
//!   is not `zstd`, `lz4` or none, is refused before anything is decompressed;
//! * the chunk is decompressed into a buffer of its declared size and its CRC is checked
//!   before any of its records is used; every record length inside it is limited to that
//!   size;
//! * a chunk is delivered whole or not at all: its messages reach the caller only once
//!   every record in it has parsed.
//!
//! The first problem ends the reading with a [`LogError`] naming the byte offset of the
//! record (the chunk) where it is; every message before it has been delivered. A log that
//! simply stops (a session that was killed before closing it: no end magic) ends with
//! [`LogError::Truncated`]; damage anywhere else is [`LogError::Corrupt`].

use std::borrow::Cow;
use std::collections::{BTreeMap, VecDeque};

use mcap::read::ChannelAccumulator;
use mcap::records::{ChunkHeader, Record, Statistics};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, McapError, Message};

/// Largest uncompressed chunk accepted (bytes). The session's logger writes chunks of
/// 1 MiB; a larger declared size is damage (or another writer's choice, refused alike).
pub const CHUNK_LIMIT: u64 = 64 << 20;

/// Opcode and length in front of every record (bytes).
const RECORD_PREFIX: u64 = 9;

/// A top-level record: its offset, opcode and body.
type TopRecord<'a> = (u64, u8, &'a [u8]);

/// Why a log could not be read (to the end).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LogError {
    /// The file is empty.
    #[error("not an MCAP file: it is empty")]
    Empty,
    /// The file does not start with the MCAP magic.
    #[error("not an MCAP file: it starts with {found}, not the MCAP magic \\x89MCAP0\\r\\n")]
    NotMcap {
        /// The first bytes, escaped.
        found: String,
    },
    /// The log stops in the middle of a record and has no end magic: it was not closed.
    #[error(
        "the log ends in the middle of the record at byte {offset} ({len} bytes in all): it \
         was not closed (the session did not finish writing it)"
    )]
    Truncated {
        /// Offset of the record that is cut.
        offset: u64,
        /// Size of the file.
        len: u64,
    },
    /// A record is damaged.
    #[error("the log is corrupt at byte {offset}: {what}")]
    Corrupt {
        /// Offset of the damaged record (for a chunk: the chunk record).
        offset: u64,
        /// What is wrong.
        what: String,
    },
}

impl LogError {
    /// The byte offset the error names, if any.
    pub fn offset(&self) -> Option<u64> {
        match self {
            LogError::Truncated { offset, .. } | LogError::Corrupt { offset, .. } => Some(*offset),
            LogError::Empty | LogError::NotMcap { .. } => None,
        }
    }
}

/// Checks that `data` starts with the MCAP magic.
pub fn check_magic(data: &[u8]) -> Result<(), LogError> {
    if data.is_empty() {
        return Err(LogError::Empty);
    }
    if data.starts_with(MAGIC) {
        return Ok(());
    }
    let head = &data[..data.len().min(MAGIC.len())];
    Err(LogError::NotMcap {
        found: format!("\"{}\"", head.escape_ascii()),
    })
}

/// Streams the messages of a session log, checking it as it goes (see the module
/// documentation). Yields `Ok` messages in file order, then at most one `Err`, then `None`.
pub struct LogReader<'a> {
    data: &'a [u8],
    top: LinearReader,
    /// Bytes given to `top` so far.
    fed: usize,
    /// Offset of the next top-level record.
    next: u64,
    /// Whether chunks are decompressed (off for a scan of the top-level records).
    decode: bool,
    /// Whether the file ends with the magic (a closed log): then a cut record is damage.
    closed: bool,
    channels: ChannelAccumulator<'static>,
    pending: VecDeque<Message<'static>>,
    metadata: Vec<mcap::records::Metadata>,
    statistics: Option<Statistics>,
    past_data_end: bool,
    footer: bool,
    chunks: u64,
    done: bool,
}

impl<'a> LogReader<'a> {
    /// A reader over a whole log; fails at once on a file that is not MCAP.
    pub fn new(data: &'a [u8]) -> Result<Self, LogError> {
        check_magic(data)?;
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(data.len());
        Ok(Self {
            data,
            top: LinearReader::new_with_options(options),
            fed: 0,
            next: MAGIC.len() as u64,
            decode: true,
            closed: data.len() >= 2 * MAGIC.len() && data.ends_with(MAGIC),
            channels: ChannelAccumulator::default(),
            pending: VecDeque::new(),
            metadata: Vec::new(),
            statistics: None,
            past_data_end: false,
            footer: false,
            chunks: 0,
            done: false,
        })
    }

    /// The metadata records read so far (all of them once the reader is exhausted).
    pub fn metadata(&self) -> &[mcap::records::Metadata] {
        &self.metadata
    }

    /// The summary's statistics record, if one was read.
    pub fn statistics(&self) -> Option<&Statistics> {
        self.statistics.as_ref()
    }

    /// Whether the footer was read (the log was closed).
    pub fn has_footer(&self) -> bool {
        self.footer
    }

    /// Chunks read so far.
    pub fn chunks(&self) -> u64 {
        self.chunks
    }

    fn corrupt(&self, offset: u64, what: impl Into<String>) -> LogError {
        LogError::Corrupt {
            offset,
            what: what.into(),
        }
    }

    /// The error for a failure of the top-level reader at the record starting at `next`.
    fn top_error(&self, e: &McapError) -> LogError {
        let offset = self.next;
        let len = self.data.len() as u64;
        let cut = match e {
            McapError::UnexpectedEof => true,
            McapError::RecordTooLarge { len: claimed, .. } => {
                offset
                    .saturating_add(RECORD_PREFIX)
                    .saturating_add(*claimed)
                    > len
            }
            _ => false,
        };
        if cut && !self.closed {
            LogError::Truncated { offset, len }
        } else if cut {
            self.corrupt(
                offset,
                format!("a record runs past the end of the file ({e})"),
            )
        } else {
            self.corrupt(offset, e.to_string())
        }
    }

    /// The next top-level record: its offset, opcode and body (borrowed from the file).
    fn next_record(&mut self) -> Option<Result<TopRecord<'a>, LogError>> {
        loop {
            let event = match self.top.next_event()? {
                Ok(e) => e,
                Err(e) => return Some(Err(self.top_error(&e))),
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(self.data.len() - self.fed);
                    self.top
                        .insert(n)
                        .copy_from_slice(&self.data[self.fed..self.fed + n]);
                    self.top.notify_read(n);
                    self.fed += n;
                }
                LinearReadEvent::Record { opcode, data } => {
                    // Exactly the bytes asked for are fed, so the record ends where the
                    // feeding stopped.
                    let start = self.next;
                    let end = self.fed;
                    let body_start = end - data.len();
                    self.next = end as u64;
                    let Some(body) = self.data.get(body_start..end) else {
                        return Some(Err(self.corrupt(start, "record outside the file")));
                    };
                    return Some(Ok((start, opcode, body)));
                }
            }
        }
    }

    /// Decodes one chunk into `pending`, all or nothing.
    fn read_chunk(
        &mut self,
        offset: u64,
        header: &ChunkHeader,
        body: &'a [u8],
    ) -> Result<(), LogError> {
        let what = |e: &dyn std::fmt::Display| {
            format!(
                "chunk of {} bytes ({} compression, {} bytes uncompressed): {e}",
                body.len(),
                if header.compression.is_empty() {
                    "no"
                } else {
                    header.compression.as_str()
                },
                header.uncompressed_size
            )
        };
        if !matches!(header.compression.as_str(), "" | "zstd" | "lz4") {
            return Err(self.corrupt(
                offset,
                what(&format!(
                    "unknown compression `{}`",
                    header.compression.escape_debug()
                )),
            ));
        }
        if header.uncompressed_size > CHUNK_LIMIT {
            return Err(self.corrupt(
                offset,
                what(&format!(
                    "the declared uncompressed size exceeds the limit of {CHUNK_LIMIT} bytes"
                )),
            ));
        }
        // Every length inside the chunk is bounded by the chunk's own sizes.
        let limit = header
            .uncompressed_size
            .max(body.len() as u64)
            .clamp(64 << 10, CHUNK_LIMIT);
        let options = LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(usize::try_from(limit).unwrap_or(usize::MAX));
        let mut inner = LinearReader::new_with_options(options);
        // The whole chunk record, opcode and length first.
        let start = usize::try_from(offset).unwrap_or(usize::MAX);
        let end = start.saturating_add(RECORD_PREFIX as usize + body.len());
        let Some(raw) = self.data.get(start..end) else {
            return Err(self.corrupt(offset, what(&"chunk outside the file")));
        };
        let mut fed = 0usize;
        let mut out = Vec::new();
        let mut channels = std::mem::take(&mut self.channels);
        let result = (|| -> Result<(), String> {
            while let Some(event) = inner.next_event() {
                match event.map_err(|e| e.to_string())? {
                    LinearReadEvent::ReadRequest(need) => {
                        let n = need.min(raw.len() - fed);
                        inner.insert(n).copy_from_slice(&raw[fed..fed + n]);
                        inner.notify_read(n);
                        fed += n;
                    }
                    LinearReadEvent::Record { opcode, data } => {
                        match mcap::parse_record(opcode, data).map_err(|e| e.to_string())? {
                            Record::Schema { header, data } => channels
                                .add_schema_from_slice(header, &data)
                                .map_err(|e| e.to_string())?,
                            Record::Channel(c) => {
                                channels.add_channel(c).map_err(|e| e.to_string())?;
                            }
                            Record::Message { header, data } => {
                                let channel = channels.get(header.channel_id).ok_or_else(|| {
                                    format!(
                                        "a message on channel {} before that channel's record",
                                        header.channel_id
                                    )
                                })?;
                                out.push(Message {
                                    channel,
                                    sequence: header.sequence,
                                    log_time: header.log_time,
                                    publish_time: header.publish_time,
                                    data: Cow::Owned(data.into_owned()),
                                });
                            }
                            _ => {}
                        }
                    }
                }
            }
            Ok(())
        })();
        match result {
            Ok(()) => {
                self.channels = channels;
                self.pending.extend(out);
                self.chunks += 1;
                Ok(())
            }
            Err(e) => {
                self.channels = channels;
                Err(self.corrupt(offset, what(&e)))
            }
        }
    }

    /// Handles one top-level record; `Some` for a message to deliver.
    fn top_record(
        &mut self,
        offset: u64,
        opcode: u8,
        body: &'a [u8],
    ) -> Result<Option<Message<'static>>, LogError> {
        let record =
            mcap::parse_record(opcode, body).map_err(|e| self.corrupt(offset, e.to_string()))?;
        let bad = |s: &Self, e: McapError| s.corrupt(offset, e.to_string());
        match record {
            Record::Chunk { header, .. } if self.decode && !self.past_data_end => {
                let data_len = body.len() as u64;
                if header.compressed_size > data_len {
                    return Err(self.corrupt(
                        offset,
                        format!(
                            "chunk declares {} compressed bytes, its record holds {data_len}",
                            header.compressed_size
                        ),
                    ));
                }
                self.read_chunk(offset, &header, body)?;
            }
            Record::Schema { header, data } if !self.past_data_end && self.decode => {
                self.channels
                    .add_schema_from_slice(header, &data)
                    .map_err(|e| bad(self, e))?;
            }
            Record::Channel(c) if !self.past_data_end && self.decode => {
                self.channels.add_channel(c).map_err(|e| bad(self, e))?;
            }
            Record::Message { header, data } if !self.past_data_end && self.decode => {
                let channel = self.channels.get(header.channel_id).ok_or_else(|| {
                    self.corrupt(
                        offset,
                        format!(
                            "a message on channel {} before that channel's record",
                            header.channel_id
                        ),
                    )
                })?;
                return Ok(Some(Message {
                    channel,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: Cow::Owned(data.into_owned()),
                }));
            }
            Record::Metadata(m) => self.metadata.push(m),
            Record::Statistics(s) => self.statistics = Some(s),
            Record::DataEnd(_) => self.past_data_end = true,
            Record::Footer(_) => self.footer = true,
            _ => {}
        }
        Ok(None)
    }

    /// Reads the remaining top-level records without decompressing chunks (for the
    /// metadata and the statistics); stops at the first problem.
    pub fn scan(mut self) -> (Self, Option<LogError>) {
        self.decode = false;
        while let Some(r) = self.next_record() {
            let (offset, opcode, body) = match r {
                Ok(x) => x,
                Err(e) => return (self, Some(e)),
            };
            if let Err(e) = self.top_record(offset, opcode, body) {
                return (self, Some(e));
            }
        }
        (self, None)
    }
}

impl Iterator for LogReader<'_> {
    type Item = Result<Message<'static>, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(m) = self.pending.pop_front() {
                return Some(Ok(m));
            }
            if self.done {
                return None;
            }
            let step = match self.next_record() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => Err(e),
                Some(Ok((offset, opcode, body))) => self.top_record(offset, opcode, body),
            };
            match step {
                Ok(Some(m)) => return Some(Ok(m)),
                Ok(None) => {}
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            }
        }
    }
}

/// The first metadata record named `name`, from a scan of the top-level records (no chunk
/// is decompressed). A damaged log gives what was found before the damage.
pub fn find_metadata(data: &[u8], name: &str) -> Option<BTreeMap<String, String>> {
    let reader = LogReader::new(data).ok()?;
    let (reader, _) = reader.scan();
    reader
        .metadata
        .into_iter()
        .find(|m| m.name == name)
        .map(|m| m.metadata)
}
