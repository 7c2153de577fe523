//! The logger: subscribes to every topic and writes MCAP (jsonschema + json channels, so
//! Foxglove can plot every field, plus `foxglove.SceneUpdate` for the 3-D panel).
//!
//! It is off the real-time path: nobody waits for it, and if it dies control goes on.
//!
//! It writes its file's header before it subscribes (the session starts the plant only
//! once the logger has subscribed, so no session runs unlogged), never overwrites a log,
//! and, asked to stop, takes every message until the writers have gone before it finishes
//! the file. A crash at any moment leaves a file that reads up to its last whole chunk.
//! Records are written in a deterministic order — by simulated time, then topic, then
//! sequence — once they are older than a lag window, so that a lockstep run with the same
//! seed gives the same file message for message.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::update_connections::UpdateConnections;
use serde_json::Value;

use super::bus::{Bus, drain, send};
use super::msg::{CommandMsg, Loggable, ProgressMsg, SensorMsg, StatusMsg, TargetMsg, TruthMsg};
use super::scene::Scene;
use super::schema;
use super::supervise::Supervision;
use crate::error::{Error, Result};
use crate::topics::{self, channel};

/// Why the MCAP log could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The log's folder or file could not be created.
    #[error("cannot create {}: {source}", path.display())]
    Create {
        /// The folder or file.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// Something other than a regular file is at the log's path.
    #[error("{} exists and is not a regular file", .0.display())]
    NotRegular(PathBuf),
    /// The log's file holds data already.
    #[error("{} already holds {bytes} bytes: a log is never overwritten", path.display())]
    NotEmpty {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// The MCAP writer failed.
    #[error("mcap {what}: {source}")]
    Mcap {
        /// The operation (`header`, `schema`, `write`, `finish`, …).
        what: &'static str,
        /// The writer's reason.
        #[source]
        source: mcap::McapError,
    },
    /// A schema or a drawn record could not be encoded as JSON.
    #[error("cannot encode a record: {0}")]
    Encode(#[from] serde_json::Error),
    /// A record named a channel the log does not have.
    #[error("no channel {0}")]
    NoChannel(usize),
    /// A write failed mid-run: where the log ends.
    #[error(
        "logger: cannot write {} at t = {:.3} s simulated after {written} messages ({source}); the log ends there, possibly mid-chunk (its last records may be lost), and control goes on without it",
        out.display(),
        *t_ns as f64 * 1e-9
    )]
    Ends {
        /// The log.
        out: PathBuf,
        /// Simulated time of the record that failed (ns).
        t_ns: u64,
        /// Messages written before it.
        written: u64,
        /// Why.
        #[source]
        source: Box<WriteError>,
    },
}

/// An MCAP writer's error for `what`.
fn mcap(what: &'static str) -> impl FnOnce(mcap::McapError) -> WriteError {
    move |source| WriteError::Mcap { what, source }
}

/// How far behind the newest sensor time a record must be before it is written (ns).
const LAG_NS: u64 = 500_000_000;

/// Scene messages per simulated second.
const SCENE_HZ: u64 = 30;

/// The schema name and JSON schema of every logged channel, in [`channel::ALL`] order.
pub fn embedded_schemas() -> Vec<(&'static str, Value)> {
    vec![
        ("cdpr.SensorMsg", SensorMsg::schema()),
        ("cdpr.TruthMsg", TruthMsg::schema()),
        ("cdpr.CommandMsg", CommandMsg::schema()),
        ("cdpr.StatusMsg", StatusMsg::schema()),
        ("cdpr.TargetMsg", TargetMsg::schema()),
        (
            "foxglove.SceneUpdate",
            schema::vendored(schema::SCENE_UPDATE),
        ),
        (
            "foxglove.FrameTransforms",
            schema::vendored(schema::FRAME_TRANSFORMS),
        ),
    ]
}

/// An MCAP file with one JSON channel per topic. Log time = the session's UTC start plus
/// the simulated time, so that Foxglove's timeline shows when the session ran.
pub struct McapLog {
    writer: mcap::Writer<BufWriter<File>>,
    channels: Vec<u16>,
    seqs: Vec<u32>,
    start_ns: u64,
    /// Messages written.
    pub written: u64,
}

impl McapLog {
    /// Creates the file, writes the session's metadata record, then the channels. The file
    /// may exist only if it is an empty regular file (the session creates it, to claim the
    /// name): a log is never overwritten. The metadata goes first: written after the first
    /// schema it would close a chunk that holds no message (an empty chunk, which Foxglove
    /// reads as a start at time 0).
    pub fn create(
        path: &Path,
        start_ns: u64,
        metadata: BTreeMap<String, String>,
    ) -> Result<Self, WriteError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| WriteError::Create {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        if let Ok(m) = std::fs::symlink_metadata(path) {
            if !m.file_type().is_file() {
                return Err(WriteError::NotRegular(path.to_path_buf()));
            }
            if m.len() > 0 {
                return Err(WriteError::NotEmpty {
                    path: path.to_path_buf(),
                    bytes: m.len(),
                });
            }
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|source| WriteError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        // Compression in this thread, not in zstd's pool of worker threads: the pool's
        // threads kept the logger's low priority when it raised it to finish the file,
        // and on a loaded machine the summary then waited for them (50-250 ms measured).
        let mut writer = mcap::WriteOptions::new()
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap("header"))?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.to_string(),
                metadata,
            })
            .map_err(mcap("metadata"))?;
        // Header and metadata to the file now, so that a file that cannot be written fails
        // here; no chunk is open yet, so this writes none (a flush after the schemas would
        // close a chunk without messages).
        writer.flush().map_err(mcap("flush"))?;
        let schemas = embedded_schemas();
        let mut channels = Vec::new();
        for ((name, schema), topic) in schemas.iter().zip(channel::ALL_NAMES) {
            let data = serde_json::to_vec(schema)?;
            let sid = writer
                .add_schema(name, "jsonschema", &data)
                .map_err(mcap("schema"))?;
            let cid = writer
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(mcap("channel"))?;
            channels.push(cid);
        }
        Ok(Self {
            writer,
            channels,
            seqs: vec![0; channel::ALL.len()],
            start_ns,
            written: 0,
        })
    }

    /// Writes one record on topic index `topic` at simulated time `t_ns`.
    pub fn write(&mut self, topic: usize, t_ns: u64, body: &[u8]) -> Result<(), WriteError> {
        let log_time = self.start_ns.saturating_add(t_ns);
        let (Some(&channel_id), Some(seq)) = (self.channels.get(topic), self.seqs.get_mut(topic))
        else {
            return Err(WriteError::NoChannel(topic));
        };
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, body)
            .map_err(mcap("write"))?;
        self.written += 1;
        Ok(())
    }

    /// Writes a metadata record (`name`, string map).
    pub fn metadata(
        &mut self,
        name: &str,
        map: BTreeMap<String, String>,
    ) -> Result<(), WriteError> {
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: map,
            })
            .map_err(mcap("metadata"))
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<u64, WriteError> {
        self.writer.finish().map_err(mcap("finish"))?;
        Ok(self.written)
    }
}

/// Name of the MCAP metadata record that describes the session.
pub const METADATA_NAME: &str = "cdpr.session";

/// The session's description for the log: the device and scenario files as text, and the
/// options, so that a log can be understood (and `cdpr report` drawn) on its own.
/// `start_ns` is the session's UTC start ([`start_ns`]).
pub fn session_metadata(
    role: &super::RoleArgs,
    s: &cdpr_device::scenario::Scenario,
    start_ns: u64,
) -> Result<BTreeMap<String, String>> {
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    let mut m = BTreeMap::new();
    m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert("start_time".into(), super::format_start_time(start_ns));
    m.insert("start_ns".into(), start_ns.to_string());
    // The device as loaded (the scenario's own path is relative to the scenario folder).
    let device_path = s
        .device
        .source
        .clone()
        .unwrap_or_else(|| s.device_path.clone());
    m.insert("device_path".into(), device_path.display().to_string());
    m.insert("device_file".into(), read(&device_path));
    m.insert("scenario_path".into(), s.source.display().to_string());
    m.insert("scenario_file".into(), read(&s.source));
    m.insert("device".into(), s.device.name.clone());
    m.insert("scenario".into(), s.name.clone());
    m.insert("rate_hz".into(), role.rate.to_string());
    m.insert("mode".into(), format!("{:?}", role.mode).to_lowercase());
    m.insert("controller".into(), format!("{:?}", role.controller));
    m.insert("seed".into(), s.seed.to_string());
    m.insert("duration_s".into(), s.duration.to_string());
    m.insert(
        "f_min_n".into(),
        s.device.tension.f_min.max(s.pretension).to_string(),
    );
    m.insert("f_max_n".into(), s.device.tension.f_max.to_string());
    m.insert("targets".into(), serde_json::to_string(&s.targets)?);
    if !role.inject.is_empty() {
        // A log with injected faults says so (tests only; never in a normal session).
        let list: Vec<String> = role.inject.iter().map(ToString::to_string).collect();
        m.insert("fault_injection".into(), list.join(" "));
    }
    Ok(m)
}

/// The session's UTC start (ns since the epoch): `--start-time` when given, else now in
/// realtime and [`super::LOCKSTEP_START_NS`] in lockstep (a lockstep log depends only on
/// its inputs).
pub fn start_ns(role: &super::RoleArgs) -> u64 {
    match (role.start_time, role.mode) {
        (Some(t), _) => t,
        (None, super::Mode::Lockstep) => super::LOCKSTEP_START_NS,
        (None, super::Mode::Realtime) => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
    }
}

/// Options of the logger process.
pub struct LoggerArgs {
    /// The role options (prefix, mode, the session's pid).
    pub role: super::RoleArgs,
    /// The session's metadata (written as one MCAP metadata record).
    pub metadata: BTreeMap<String, String>,
    /// MCAP file.
    pub out: PathBuf,
    /// Give up when nothing arrives for this long (s).
    pub idle_timeout: f64,
    /// The session's UTC start (ns since the epoch): log time = start + simulated time.
    pub start_ns: u64,
    /// The device, for the 3-D scene.
    pub device: cdpr_device::device::Device,
    /// Serve the live view (Foxglove WebSocket) on this address.
    pub live: Option<std::net::SocketAddr>,
    /// The live view's rate per topic (Hz).
    pub live_rate: f64,
}

impl LoggerArgs {
    /// The logger's options for the session `role` describes.
    pub fn new(
        role: &super::RoleArgs,
        out: PathBuf,
        idle_timeout: f64,
        live: Option<std::net::SocketAddr>,
        live_rate: f64,
    ) -> Result<Self> {
        let s = super::load_scenario(role)?;
        let start_ns = start_ns(role);
        Ok(Self {
            role: role.clone(),
            metadata: session_metadata(role, &s, start_ns)?,
            out,
            idle_timeout,
            start_ns,
            device: s.device,
            live,
            live_rate,
        })
    }
}

/// Runs the logger until told to stop (or until the session goes silent).
pub fn run(args: &LoggerArgs) -> Result<()> {
    // The file first: a logger that cannot write it never subscribes.
    let mut log = McapLog::create(&args.out, args.start_ns, args.metadata.clone())
        .map_err(|e| write_failed(e, &args.out, 0, 0))?;
    let bus = Bus::new(&args.role.prefix, "logger")?;
    // The progress publisher first, with a first (empty) report in its history: the session
    // starts the plant once the logger's subscribers exist, so a lockstep plant then always
    // knows there is a logger to wait for, even when the logger is slow to get going (a
    // plant that has heard nothing runs free, and a starved logger then loses messages).
    let progress = bus.publisher(topics::PROGRESS)?;
    send(
        &progress,
        ProgressMsg {
            seq: 1,
            received: [0; 5],
        },
    )?;
    let sensors = bus.subscriber(topics::SENSORS)?;
    let truth = bus.subscriber(topics::TRUTH)?;
    let command = bus.subscriber(topics::COMMAND)?;
    let status = bus.subscriber(topics::STATUS)?;
    let target = bus.subscriber(topics::TARGET)?;
    let control = bus.subscriber(topics::CONTROL)?;
    let mut sup = Supervision::new(&args.role, &bus.node)?;
    // The writers: plant (sensors, truth), controller (command, status), HMI (target).
    let writer_counts = [
        Box::new(bus.publisher_count(topics::SENSORS)?) as Box<dyn Fn() -> usize>,
        Box::new(bus.publisher_count(topics::TRUTH)?),
        Box::new(bus.publisher_count(topics::COMMAND)?),
        Box::new(bus.publisher_count(topics::STATUS)?),
        Box::new(bus.publisher_count(topics::TARGET)?),
    ];
    let writers = || writer_counts.iter().map(|c| c()).sum::<usize>();
    let mut stopping: Option<Instant> = None;
    let mut received = [0u64; 5];
    let mut published = [0u64; 5];
    let mut progress_seq = 1u64;
    let mut last_progress = Instant::now();
    let live = match args.live {
        Some(addr) => {
            let topics: Vec<(&str, &str, Value)> = channel::ALL_NAMES
                .iter()
                .zip(embedded_schemas())
                .map(|(topic, (name, schema))| (*topic, name, schema))
                .collect();
            // Without its live view the session still logs: say so and go on.
            match super::live::Live::start(addr, &topics, args.live_rate) {
                Ok(l) => {
                    eprintln!(
                        "logger: live view on ws://{} at up to {} messages/s per topic (in Foxglove: Open connection, Foxglove WebSocket)",
                        l.addr, args.live_rate
                    );
                    Some(l)
                }
                Err(e) => {
                    eprintln!("logger: no live view: {e:#}; the session is logged as usual");
                    None
                }
            }
        }
        None => None,
    };
    let mut out = Out {
        log: &mut log,
        live: live.as_ref(),
        scene: Scene::new(args.device.clone(), args.start_ns),
        scene_truth: BTreeMap::new(),
        statuses: BTreeMap::new(),
    };
    let mut pending: BTreeMap<(u64, usize, u64), Vec<u8>> = BTreeMap::new();
    let mut newest: u64 = 0;
    // The per-period topics count from step 1: a first message after 1 is a loss too.
    let mut last_seq: HashMap<usize, u64> = (0..4).map(|topic| (topic, 0)).collect();
    let mut gaps: u64 = 0;
    let mut lost = [0u64; 5];
    let mut gap_reports = 0u32;
    let mut last_activity = Instant::now();
    let scene_every = 1_000_000_000 / SCENE_HZ;
    let period_ns = (1e9 / args.role.rate).round() as u64;
    // The newest time received on each per-period topic (each arrives in step order).
    let mut latest = [0u64; channel::PER_PERIOD.len()];
    let mut next_scene = 0u64;
    loop {
        let mut got = 0usize;
        let mut push = |topic: usize,
                        t: u64,
                        seq: u64,
                        v: Value,
                        pending: &mut BTreeMap<(u64, usize, u64), Vec<u8>>|
         -> Result<()> {
            if let Some(prev) = last_seq.insert(topic, seq)
                && seq > prev + 1
                && topic != channel::TARGET.order
            {
                // Safe overflow drops the oldest samples of a full subscriber buffer: the
                // loss is counted, reported here and recorded in the log's metadata.
                let n = seq - prev - 1;
                gaps += n;
                if let Some(l) = lost.get_mut(topic) {
                    *l += n;
                }
                gap_reports += 1;
                if gap_reports <= 10 {
                    eprintln!(
                        "logger: t = {:.3} s: {n} message(s) lost on {} (seq {} to {}): never received (its subscriber buffer of {} overflowed: the logger fell behind)",
                        t as f64 * 1e-9,
                        channel::ALL.get(topic).map_or("?", |c| c.name),
                        prev + 1,
                        seq - 1,
                        super::bus::BUFFER
                    );
                }
            }
            if let Some(r) = received.get_mut(topic) {
                *r = (*r).max(seq);
            }
            if let Some(l) = latest.get_mut(topic) {
                *l = (*l).max(t);
            }
            pending.insert((t, topic, seq), serde_json::to_vec(&v)?);
            Ok(())
        };
        for m in drain(&sensors)? {
            newest = newest.max(m.t_ns);
            push(
                channel::SENSORS.order,
                m.t_ns,
                m.seq,
                m.json(),
                &mut pending,
            )?;
            got += 1;
        }
        for m in drain(&truth)? {
            if m.t_ns >= next_scene {
                // Drawn when this truth is written, with the status written before it.
                next_scene = m.t_ns - m.t_ns % scene_every + scene_every;
                out.scene_truth.insert(m.seq, m);
            }
            push(channel::TRUTH.order, m.t_ns, m.seq, m.json(), &mut pending)?;
            got += 1;
        }
        for m in drain(&command)? {
            push(
                channel::COMMAND.order,
                m.t_ns,
                m.seq,
                m.json(),
                &mut pending,
            )?;
            got += 1;
        }
        for m in drain(&status)? {
            out.statuses.insert(m.seq, m);
            push(channel::STATUS.order, m.t_ns, m.seq, m.json(), &mut pending)?;
            got += 1;
        }
        for m in drain(&target)? {
            push(channel::TARGET.order, m.t_ns, m.seq, m.json(), &mut pending)?;
            got += 1;
        }
        if stopping.is_none() && sup.poll(&control)?.is_some() {
            stopping = Some(Instant::now());
        }
        // Report progress when it changed (at most every 2 ms while busy; after a stop at
        // once), before writing, so that writers that wait for the logger before exiting
        // see their last message acknowledged without waiting for the file.
        if received != published
            && (got == 0
                || stopping.is_some()
                || last_progress.elapsed() > Duration::from_millis(2))
        {
            last_progress = Instant::now();
            progress_seq += 1;
            published = received;
            send(
                &progress,
                ProgressMsg {
                    seq: progress_seq,
                    received,
                },
            )?;
        }
        // Write what is old enough, in (time, topic, seq) order. After a stop, the
        // writers' last messages are on their way, and each per-period topic arrives in
        // step order: nothing older than the oldest of their newest times can still come
        // but an HMI target (stamped an HMI period ahead of the status it answers), so
        // all but the last HMI period is written while the writers end, a few hundred
        // records per turn so that their last messages are taken (and acknowledged) as
        // they come, and finishing the file after them is quick.
        let lagged = newest.saturating_sub(LAG_NS);
        let cut = match stopping {
            None => lagged,
            Some(_) => latest
                .iter()
                .min()
                .map_or(0, |t| t.saturating_sub(args.role.hmi_div * period_ns))
                .max(lagged),
        };
        let mut budget = if stopping.is_some() { 256 } else { usize::MAX };
        while let Some(entry) = pending.first_entry() {
            if entry.key().0 >= cut || budget == 0 {
                break;
            }
            budget -= 1;
            let ((t, topic, seq), body) = entry.remove_entry();
            out.write(topic, t, seq, &body)
                .map_err(|e| write_failed(e, &args.out, t, out.log.written))?;
        }
        if got > 0 {
            last_activity = Instant::now();
        } else {
            // After a stop the writers end one by one, each once its last message is
            // acknowledged; the file is finished when all have gone (or, where a killed
            // writer's publisher stays registered, once they have been quiet for a while).
            if let Some(since) = stopping {
                let quiet = since.max(last_activity).elapsed();
                if writers() == 0 || quiet > writers_gone_after(args.role.mode) {
                    break;
                }
            }
            if last_activity.elapsed().as_secs_f64() > args.idle_timeout {
                eprintln!(
                    "logger: nothing received for {:.0} s; closing the log",
                    args.idle_timeout
                );
                break;
            }
            // Deliver the first report (history) to a plant that subscribed after it.
            let _ = progress.update_connections();
            if budget > 0 {
                std::thread::sleep(Duration::from_micros(500));
            }
        }
    }
    let closing = Instant::now();
    for ((t, topic, seq), body) in std::mem::take(&mut pending) {
        out.write(topic, t, seq, &body)
            .map_err(|e| write_failed(e, &args.out, t, out.log.written))?;
    }
    drop(out);
    // What the logger itself lost, for anyone who reads the log later.
    let mut m = BTreeMap::new();
    m.insert("written".to_string(), log.written.to_string());
    m.insert("lost_to_overflow".to_string(), gaps.to_string());
    for (topic, n) in channel::ALL_NAMES.iter().zip(lost) {
        m.insert(format!("lost{topic}"), n.to_string());
    }
    let (written, end) = (log.written, newest);
    log.metadata(LOGGER_METADATA_NAME, m)
        .and_then(|()| log.finish())
        .map_err(|e| write_failed(e, &args.out, end, written))?;
    eprintln!(
        "logger: wrote {written} messages to {} ({gaps} lost to buffer overflow){}",
        args.out.display(),
        stopping.map_or(String::new(), |t| format!(
            "; finished {:.1} ms after the stop ({:.1} ms of it writing the last records and the summary)",
            t.elapsed().as_secs_f64() * 1e3,
            closing.elapsed().as_secs_f64() * 1e3
        ))
    );
    if gaps > 0 {
        return Err(Error::Lost(gaps));
    }
    match sup.stop() {
        Some(why) if why.session_gone() => Err(Error::SessionGone {
            role: "logger",
            why: why.to_string(),
            after: "; the log is finished",
        }),
        _ => Ok(()),
    }
}

/// Silence of every writer after a stop after which the logger finishes its file although
/// some writer's publisher is still registered (a killed process's stays): 200 ms in
/// realtime, where a live writer sends every period; 2 s in lockstep.
fn writers_gone_after(mode: super::Mode) -> Duration {
    match mode {
        super::Mode::Realtime => Duration::from_millis(200),
        super::Mode::Lockstep => Duration::from_secs(2),
    }
}

/// Where written records go: the MCAP, the live view, and the scene drawn from them.
struct Out<'a> {
    log: &'a mut McapLog,
    live: Option<&'a super::live::Live>,
    scene: Scene,
    /// Truth messages to draw (scene rate), by step.
    scene_truth: BTreeMap<u64, TruthMsg>,
    /// Status messages not yet written, by step.
    statuses: BTreeMap<u64, StatusMsg>,
}

impl Out<'_> {
    /// Writes one record; after a truth of the scene rate, the transforms and the scene of
    /// that step (drawn with the latest status up to that step, so a lockstep log depends
    /// only on what was written before, never on arrival order).
    fn write(&mut self, topic: usize, t: u64, seq: u64, body: &[u8]) -> Result<(), WriteError> {
        self.emit(topic, t, body)?;
        if topic == channel::TRUTH.order
            && let Some(truth) = self.scene_truth.remove(&seq)
        {
            // Statuses of later steps stay for later scenes.
            let status = self.statuses.range(..=seq).next_back().map(|(_, s)| *s);
            let keep = self.statuses.split_off(&seq);
            self.statuses = keep;
            let tf = serde_json::to_vec(&self.scene.transforms(&truth))?;
            self.emit(channel::TF.order, t, &tf)?;
            let scene = serde_json::to_vec(&self.scene.update(&truth, status.as_ref()))?;
            self.emit(channel::SCENE.order, t, &scene)?;
        }
        Ok(())
    }

    fn emit(&mut self, topic: usize, t: u64, body: &[u8]) -> Result<(), WriteError> {
        self.log.write(topic, t, body)?;
        if let Some(l) = self.live {
            l.send(topic, self.log.start_ns.saturating_add(t), body);
        }
        Ok(())
    }
}

/// Name of the MCAP metadata record in which the logger states its own losses.
pub const LOGGER_METADATA_NAME: &str = "cdpr.logger";

/// The error of a failed write (a full disk, usually), with where the log ends.
fn write_failed(e: WriteError, out: &Path, t_ns: u64, written: u64) -> WriteError {
    WriteError::Ends {
        out: out.to_path_buf(),
        t_ns,
        written,
        source: Box::new(e),
    }
}
