//! The live view: the logged channels served over the Foxglove WebSocket protocol while the
//! session runs, by Foxglove's own SDK (crate `foxglove`), so that Foxglove can connect to a
//! running session (`ws://ADDR`).
//!
//! It runs inside the logger process, off the real-time path: the SDK's server lives on its
//! own tokio runtime threads, and the logger hands it each record as it writes it to the
//! MCAP (same channels, schemas and log times; so the live view is as far behind the
//! session as the logger's ordering window). Each topic is served at most at the view's rate
//! (`--live-rate`, 100 Hz by default: the 1 kHz topics are thinned to every tenth message,
//! which is what a plot or a 3-D panel can show), so that a connected client costs the
//! real-time pair as little as it can; the MCAP keeps every message. A message with no
//! client subscribed to its channel costs nothing beyond the call.

use std::cell::Cell;
use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde_json::Value;

/// The WebSocket server and one channel per logged topic.
pub struct Live {
    /// The SDK's context: it owns the channels' registration with the server (the server
    /// and the channels hold it weakly), so it lives as long as the view.
    _ctx: Arc<Context>,
    server: Option<foxglove::WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    /// Shortest log-time step between two messages served on one topic (ns).
    min_step_ns: u64,
    /// The log time of the last message served, per topic.
    last: Vec<Cell<Option<u64>>>,
    /// The address it listens on.
    pub addr: SocketAddr,
}

impl Live {
    /// Starts the server on `addr` with one channel per `(topic, schema name, schema)`,
    /// serving each topic at most `rate_hz` messages per second of log time.
    pub fn start(
        addr: SocketAddr,
        topics: &[(&str, &str, Value)],
        rate_hz: f64,
    ) -> crate::Result<Self> {
        let ctx = Context::new();
        let mut channels = Vec::new();
        for (topic, name, schema) in topics {
            let data = serde_json::to_vec(schema)?;
            let ch = ChannelBuilder::new(*topic)
                .context(&ctx)
                .message_encoding("json")
                .schema(Schema::new(*name, "jsonschema", data))
                .build_raw()
                .map_err(|e| crate::Error::Live(format!("channel {topic}: {e}")))?;
            channels.push(ch);
        }
        let server = WebSocketServer::new()
            .name(format!("cdpr {}", env!("CARGO_PKG_VERSION")))
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .start_blocking()
            .map_err(|e| crate::Error::Live(format!("cannot serve on {addr}: {e}")))?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        // 1 µs short of the period, so that messages exactly a period apart are all served
        // (a 1 kHz topic at 100 Hz: every tenth message).
        let min_step_ns = ((1e9 / rate_hz).round() as u64).saturating_sub(1_000);
        Ok(Self {
            _ctx: ctx,
            server: Some(server),
            last: channels.iter().map(|_| Cell::new(None)).collect(),
            channels,
            min_step_ns,
            addr,
        })
    }

    /// Sends one record on topic index `topic` with its log time (ns since the epoch), unless
    /// one was served on that topic less than the view's period ago.
    pub fn send(&self, topic: usize, log_time: u64, body: &[u8]) {
        let (Some(ch), Some(last)) = (self.channels.get(topic), self.last.get(topic)) else {
            return;
        };
        if last
            .get()
            .is_some_and(|l| log_time < l.saturating_add(self.min_step_ns))
        {
            return;
        }
        last.set(Some(log_time));
        ch.log_with_meta(
            body,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            // Closes the clients' connections; their tasks end with the process.
            s.stop().detach_all();
        }
    }
}
