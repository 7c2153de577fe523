//! The check of a recorded log: every message read back, the per-period counts against
//! rate × simulated time, monotonic log times and every JSON body against its channel's
//! schema.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;

use cdpr_device::input::escape;
use serde::Serialize;
use serde_json::Value;

use super::*;
// ---------------------------------------------------------------------------------------
// Validation.

/// What was checked on one topic.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TopicCheck {
    /// Messages read.
    pub messages: u64,
    /// Bodies validated against the schema.
    pub schema_checked: u64,
    /// First log time (s).
    pub first_s: Option<f64>,
    /// Last log time (s).
    pub last_s: Option<f64>,
}

/// The result of [`validate`].
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// The MCAP file.
    pub log: String,
    /// Whether nothing was wrong.
    pub ok: bool,
    /// Messages read and checked.
    pub checked: u64,
    /// Per topic.
    pub topics: BTreeMap<String, TopicCheck>,
    /// Control rate (Hz) from the metadata.
    pub rate_hz: Option<f64>,
    /// Requested duration (s) from the metadata.
    pub duration_s: Option<f64>,
    /// Plant steps (highest /plant/sensors sequence number).
    pub steps: u64,
    /// Last /plant/sensors log time (s).
    pub simulated_s: f64,
    /// rate × simulated time.
    pub expected_steps: Option<f64>,
    /// Violations found (all of them).
    pub violation_count: u64,
    /// The first violations, described.
    pub violations: Vec<String>,
}

/// Schema keywords the validator understands (annotations included).
const KEYWORDS: [&str; 14] = [
    "type",
    "properties",
    "items",
    "required",
    "oneOf",
    "const",
    "minimum",
    "maximum",
    "description",
    "title",
    "$schema",
    "$id",
    "$comment",
    "contentEncoding",
];

/// Collects the keywords of `schema` that [`check_schema`] does not understand.
fn unsupported(schema: &Value, at: &str, out: &mut Vec<String>) {
    let Some(obj) = schema.as_object() else {
        out.push(format!("{at}: a schema must be an object"));
        return;
    };
    for (k, v) in obj {
        if !KEYWORDS.contains(&k.as_str()) {
            out.push(format!("{at}: unsupported schema keyword `{k}`"));
        }
        match k.as_str() {
            "properties" => match v.as_object() {
                Some(props) => {
                    for (name, s) in props {
                        unsupported(s, &format!("{at}.{name}"), out);
                    }
                }
                None => out.push(format!("{at}: `properties` must be an object")),
            },
            "items" => unsupported(v, &format!("{at}[]"), out),
            "oneOf" => match v.as_array() {
                Some(alternatives) => {
                    for (i, a) in alternatives.iter().enumerate() {
                        unsupported(a, &format!("{at}.oneOf[{i}]"), out);
                    }
                }
                None => out.push(format!("{at}: `oneOf` must be an array")),
            },
            _ => {}
        }
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_i64() || n.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

fn has_type(t: &str, v: &Value) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "null" => v.is_null(),
        "number" => v.is_number(),
        // JSON Schema: an integer is a number with a zero fractional part.
        "integer" => v.as_f64().is_some_and(|x| x.fract() == 0.0),
        _ => false,
    }
}

/// Checks `v` against the subset of JSON Schema the session uses (`type`, `properties`,
/// `items`, `required`); pushes one line per mismatch.
fn check_schema(schema: &Value, v: &Value, at: &str, out: &mut Vec<String>) {
    if let Some(t) = schema.get("type") {
        let ok = match t {
            Value::String(s) => has_type(s, v),
            Value::Array(a) => a.iter().any(|s| s.as_str().is_some_and(|s| has_type(s, v))),
            _ => false,
        };
        if !ok {
            out.push(format!("{at}: expected {t}, found {}", type_name(v)));
            return;
        }
    }
    if let Some(c) = schema.get("const")
        && !same_value(c, v)
    {
        out.push(format!("{at}: expected {c}, found {v}"));
        return;
    }
    if let Some(Value::Array(alternatives)) = schema.get("oneOf") {
        let matching = alternatives
            .iter()
            .filter(|a| {
                let mut e = Vec::new();
                check_schema(a, v, at, &mut e);
                e.is_empty()
            })
            .count();
        if matching != 1 {
            out.push(format!(
                "{at}: {v} matches {matching} of the `oneOf` alternatives (one expected)"
            ));
            return;
        }
    }
    if let (Some(lo), Some(x)) = (schema.get("minimum").and_then(Value::as_f64), v.as_f64())
        && x < lo
    {
        out.push(format!("{at}: {x} is below the minimum {lo}"));
    }
    if let (Some(hi), Some(x)) = (schema.get("maximum").and_then(Value::as_f64), v.as_f64())
        && x > hi
    {
        out.push(format!("{at}: {x} is above the maximum {hi}"));
    }
    if let (Some(Value::Array(req)), Value::Object(obj)) = (schema.get("required"), v) {
        for k in req.iter().filter_map(Value::as_str) {
            if !obj.contains_key(k) {
                out.push(format!("{at}: required property `{k}` is missing"));
            }
        }
    }
    if let (Some(Value::Object(props)), Value::Object(obj)) = (schema.get("properties"), v) {
        for (k, s) in props {
            if let Some(x) = obj.get(k) {
                check_schema(s, x, &format!("{at}.{k}"), out);
            }
        }
    }
    if let (Some(items), Value::Array(arr)) = (schema.get("items"), v) {
        for (i, x) in arr.iter().enumerate() {
            check_schema(items, x, &format!("{at}[{i}]"), out);
        }
    }
}

/// JSON equality with numbers compared by value (`1` equals `1.0`).
fn same_value(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

struct Violations {
    count: u64,
    list: Vec<String>,
}

impl Violations {
    fn push(&mut self, s: String) {
        self.count += 1;
        if self.list.len() < MAX_LISTED {
            self.list.push(s);
        }
    }
}

/// Reads back every message of a session log and checks it: the per-period topics each hold
/// one message per plant step (sequence numbers 1, 2, …) and the steps match rate ×
/// simulated time within one period; log times never go back, per channel and overall;
/// every body is JSON that validates against its channel's `jsonschema`; the summary's
/// statistics match what was read; the metadata record is there.
pub fn validate(path: &Path) -> Result<Validation> {
    let data = read_log(path)?;
    let mut bad = Violations {
        count: 0,
        list: Vec::new(),
    };
    let meta = read_metadata(&data);
    match &meta {
        None => bad.push(format!("no `{METADATA_NAME}` metadata record")),
        Some(m) => {
            for k in ["version", "device_file", "scenario_file", "rate_hz"] {
                if m.get(k).is_none_or(String::is_empty) {
                    bad.push(format!("the metadata record has no `{k}`"));
                }
            }
        }
    }
    let num = |k: &str| {
        meta.as_ref()
            .and_then(|m| m.get(k))
            .and_then(|s| s.parse::<f64>().ok())
    };
    let (rate, duration) = (num("rate_hz"), num("duration_s"));
    let start = start_of(meta.as_ref());
    if meta.as_ref().is_some_and(|m| !m.contains_key("start_ns")) {
        bad.push("the metadata record has no `start_ns` (the session's UTC start)".to_string());
    }

    let mut topics: BTreeMap<String, TopicCheck> = TOPICS
        .iter()
        .map(|t| (t.to_string(), TopicCheck::default()))
        .collect();
    let mut schemas: HashMap<u16, Option<Value>> = HashMap::new();
    let mut per_channel_last: HashMap<u16, u64> = HashMap::new();
    let mut per_channel_count: BTreeMap<u16, u64> = BTreeMap::new();
    let mut last_seq: HashMap<String, u64> = HashMap::new();
    let mut last_time = 0u64;
    let mut checked = 0u64;
    let mut steps = 0u64;
    let mut sensors_last = 0u64;
    let mut stream = LogReader::new(&data).map_err(log_error(path))?;
    let mut stopped = false;
    for m in stream.by_ref() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                bad.push(format!("unreadable record after {checked} messages: {e}"));
                stopped = true;
                break;
            }
        };
        checked += 1;
        let ch = &m.channel;
        let topic = ch.topic.clone();
        let tc = topics.entry(topic.clone()).or_default();
        tc.messages += 1;
        if m.log_time < start {
            bad.push(format!(
                "{topic}: log time {} ns is before the session's start {start} ns",
                m.log_time
            ));
        }
        // Simulated time (s): log time less the session's start.
        let ts = m.log_time.saturating_sub(start) as f64 * 1e-9;
        tc.first_s.get_or_insert(ts);
        tc.last_s = Some(ts);
        *per_channel_count.entry(ch.id).or_default() += 1;
        if m.log_time < last_time {
            bad.push(format!(
                "{topic}: log time {} ns goes back from {last_time} ns (file order)",
                m.log_time
            ));
        }
        last_time = last_time.max(m.log_time);
        if let Some(prev) = per_channel_last.insert(ch.id, m.log_time)
            && m.log_time < prev
        {
            bad.push(format!(
                "{topic}: log time {} ns goes back from {prev} ns on its channel",
                m.log_time
            ));
        }
        let schema = schemas.entry(ch.id).or_insert_with(|| {
            if ch.message_encoding != "json" {
                bad.push(format!(
                    "{topic}: message encoding `{}`, not json",
                    ch.message_encoding
                ));
            }
            let Some(s) = &ch.schema else {
                bad.push(format!("{topic}: the channel has no schema"));
                return None;
            };
            if s.encoding != "jsonschema" {
                bad.push(format!(
                    "{topic}: schema encoding `{}`, not jsonschema",
                    s.encoding
                ));
                return None;
            }
            match serde_json::from_slice::<Value>(&s.data) {
                Ok(v) => {
                    let mut un = Vec::new();
                    unsupported(&v, &format!("schema {}", s.name), &mut un);
                    for l in crate::schema::lint(&v) {
                        un.push(format!("Foxglove cannot import the schema {}: {l}", s.name));
                    }
                    for u in un {
                        bad.push(format!("{topic}: {u}"));
                    }
                    Some(v)
                }
                Err(e) => {
                    bad.push(format!("{topic}: the schema {} is not JSON: {e}", s.name));
                    None
                }
            }
        });
        let body: Value = match serde_json::from_slice(&m.data) {
            Ok(v) => v,
            Err(e) => {
                bad.push(format!("{topic} at {ts:.6} s: the body is not JSON: {e}"));
                continue;
            }
        };
        if let Some(s) = schema {
            let mut errs = Vec::new();
            check_schema(s, &body, "$", &mut errs);
            for e in errs {
                bad.push(format!("{topic} at {ts:.6} s: {e}"));
            }
            tc.schema_checked += 1;
        }
        // The body's own time is the log time.
        if let Some(t) = body.get("t").and_then(Value::as_f64)
            && (t * 1e9 - m.log_time.saturating_sub(start) as f64).abs() > 1e3
        {
            bad.push(format!(
                "{topic}: body time {t} s differs from the log time {ts} s"
            ));
        }
        if PER_PERIOD.contains(&topic.as_str()) {
            let seq = body.get("seq").and_then(Value::as_u64).unwrap_or(0);
            let prev = last_seq.insert(topic.clone(), seq).unwrap_or(0);
            if seq != prev + 1 {
                bad.push(format!(
                    "{topic}: step {seq} follows step {prev} (every step must be logged once)"
                ));
            }
            if topic == channel::SENSORS.name {
                steps = steps.max(seq);
                sensors_last = m.log_time.saturating_sub(start);
            }
        }
    }
    for topic in PER_PERIOD {
        let n = topics.get(topic).map_or(0, |t| t.messages);
        if n != steps {
            bad.push(format!(
                "{topic}: {n} messages for {steps} plant steps (one per step expected)"
            ));
        }
    }
    for (topic, t) in &topics {
        if t.messages == 0 {
            bad.push(format!("{topic}: no messages"));
        }
    }
    let simulated = sensors_last as f64 * 1e-9;
    let expected = rate.map(|r| r * simulated);
    if let Some(e) = expected
        && (steps as f64 - e).abs() > 1.0
    {
        bad.push(format!(
            "{steps} plant steps, but rate × simulated time = {e:.1} (more than one period apart)"
        ));
    }
    // The summary section comes after the messages: read when the stream reached the end
    // (a log that stopped at damage has its violation already).
    match (stream.has_footer(), stream.statistics()) {
        _ if stopped => {}
        (true, stats) => {
            if let Some(stats) = stats {
                if stats.message_count != checked {
                    bad.push(format!(
                        "the summary counts {} messages, {checked} were read",
                        stats.message_count
                    ));
                }
                for (id, n) in &per_channel_count {
                    let s = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                    if s != *n {
                        bad.push(format!(
                            "channel {id}: the summary counts {s} messages, {n} were read"
                        ));
                    }
                }
            }
        }
        (false, _) => {
            bad.push("the log has no summary section (it was not closed)".to_string());
        }
    }
    Ok(Validation {
        log: path.display().to_string(),
        ok: bad.count == 0,
        checked,
        topics,
        rate_hz: rate,
        duration_s: duration,
        steps,
        simulated_s: simulated,
        expected_steps: expected,
        violation_count: bad.count,
        violations: bad.list,
    })
}

impl Validation {
    /// Writes the validation as text (strings from the log escaped).
    pub fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            w,
            "validation of {}: {} messages read, {}",
            escape(&self.log),
            self.checked,
            if self.ok {
                "no violations".to_string()
            } else {
                format!("{} VIOLATION(S)", self.violation_count)
            }
        )?;
        writeln!(
            w,
            "  {:<22} {:>9} {:>14} {:>12} {:>12}",
            "topic", "messages", "schema-checked", "first (s)", "last (s)"
        )?;
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        for (k, t) in &self.topics {
            writeln!(
                w,
                "  {:<22} {:>9} {:>14} {:>12} {:>12}",
                escape(k),
                t.messages,
                t.schema_checked,
                f(t.first_s),
                f(t.last_s)
            )?;
        }
        writeln!(
            w,
            "  plant steps {} over {:.3} s simulated; rate × time = {}",
            self.steps,
            self.simulated_s,
            self.expected_steps
                .map_or("unknown (no rate)".to_string(), |e| format!("{e:.1}"))
        )?;
        for v in &self.violations {
            writeln!(w, "  violation: {}", escape(v))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_schema_subset_catches_wrong_types_in_objects_and_arrays() {
        let schema = json!({"type": "object", "required": ["a"], "properties": {
            "a": {"type": "integer"}, "b": {"type": "array", "items": {"type": "number"}},
            "c": {"type": "object", "properties": {"d": {"type": "boolean"}}}}});
        let mut out = Vec::new();
        check_schema(
            &schema,
            &json!({"a": 3, "b": [1.5, 2], "c": {"d": true}}),
            "$",
            &mut out,
        );
        assert!(out.is_empty(), "{out:?}");
        check_schema(
            &schema,
            &json!({"a": 3.5, "b": [1.0, null], "c": {"d": 1}}),
            "$",
            &mut out,
        );
        assert_eq!(out.len(), 3, "{out:?}");
        out.clear();
        check_schema(&schema, &json!({"b": []}), "$", &mut out);
        assert_eq!(out, ["$: required property `a` is missing"]);
        let mut un = Vec::new();
        unsupported(&json!({"type": "string", "enum": ["x"]}), "s", &mut un);
        assert_eq!(un.len(), 1);
    }
}
