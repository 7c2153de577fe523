//! The session-log reader (`cdpr_hil::session_log`, what `cdpr report`, `cdpr report --validate`
//! and the session's own summary read) on arbitrary bytes, seeded with real lockstep session
//! logs and damaged copies of them (a flipped bit in a compressed chunk, in a record length,
//! in a CRC; cut short).
//!
//! Promises checked: no input panics, aborts or allocates beyond the limits (libFuzzer's
//! `-rss_limit_mb` and `-malloc_limit_mb` catch a huge reservation); the reader yields
//! messages, then at most one error, then nothing; an error names an offset inside the
//! file; every message's channel has a topic; a scan of the top-level records (the metadata
//! lookup) ends too.

#![no_main]

use cdpr_hil::session_log::{LogError, LogReader, find_metadata};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = find_metadata(data, "cdpr.session");
    let Ok(reader) = LogReader::new(data) else {
        return;
    };
    let mut reader = reader;
    let mut errors = 0;
    for item in reader.by_ref() {
        match item {
            Ok(m) => {
                assert_eq!(errors, 0, "a message after an error");
                let _ = m.channel.topic.len();
            }
            Err(e) => {
                errors += 1;
                if let Some(offset) = e.offset() {
                    assert!(
                        offset <= data.len() as u64,
                        "{e} names an offset beyond the {} bytes",
                        data.len()
                    );
                }
                assert!(
                    !matches!(e, LogError::Empty | LogError::NotMcap { .. }),
                    "a magic error after the magic was accepted: {e}"
                );
            }
        }
    }
    assert!(errors <= 1, "{errors} errors");
    assert!(reader.next().is_none(), "the reader goes on after its end");
    if let Ok(r) = LogReader::new(data) {
        let (scanned, _) = r.scan();
        let _ = scanned.metadata().len();
    }
});
