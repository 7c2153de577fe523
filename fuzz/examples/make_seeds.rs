//! Writes the checked-in seed corpora of the binary fuzz targets (`fuzz/seeds/<target>/`):
//! the real devices' tension problems for `core_solvers`, a well-formed session exchange
//! for `ipc_messages`, the README's pose and wrench examples for `cli_vectors`, and
//! damaged copies of the real session logs in `fuzz/seeds/session_log/` for `session_log`
//! (the logs themselves come from `fuzz/make_log_seeds.sh`, which runs real lockstep
//! sessions and then this program). (`device_file` and `scenario_file` are seeded with
//! `devices/` and `scenarios/` themselves.)
//!
//! `cd fuzz && cargo +nightly run --release --example make_seeds` (the link targets' seeds:
//! `cargo run -p cdpr-link --example fuzz_seeds` from the root)

use std::path::Path;

use cdpr_fuzz::{DEVICE_FILES, Writer, devices};

fn save(target: &str, name: &str, bytes: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("seeds")
        .join(target);
    if let Err(e) =
        std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(dir.join(name), bytes))
    {
        panic!("cannot write seed {target}/{name}: {e}");
    }
}

fn main() {
    core_solvers();
    ipc_messages();
    cli_vectors();
    session_log();
}

/// Damaged copies of the first clean log `seeds/session_log/<name>.mcap` (in name order):
/// one bit flipped in the compressed records of its chunk of messages (the last chunk), in
/// that chunk's declared uncompressed size, in its CRC and in the first record's length,
/// and the log cut in the middle of that chunk.
fn session_log() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("seeds/session_log");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    let mut clean: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "mcap")
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("damaged-"))
        })
        .collect();
    clean.sort();
    for path in clean.into_iter().take(1) {
        let Ok(data) = std::fs::read(&path) else {
            panic!("cannot read {}", path.display());
        };
        let stem = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        // Top-level records: opcode, u64 length, body.
        let mut chunks = Vec::new();
        let mut at = 8usize;
        while at + 9 <= data.len() {
            let len = u64::from_le_bytes(data[at + 1..at + 9].try_into().unwrap_or([0; 8]));
            let Ok(len) = usize::try_from(len) else { break };
            if data[at] == 0x06 {
                chunks.push((at, len));
            }
            if data[at] == 0x02 {
                break;
            }
            at += 9 + len;
        }
        let Some(&(chunk, len)) = chunks.last() else {
            panic!("{} has no chunk", path.display());
        };
        let body = chunk + 9;
        let clen = u32::from_le_bytes(data[body + 28..body + 32].try_into().unwrap_or([0; 4]));
        let records = body + 32 + clen as usize + 8;
        let flip = |offset: usize, bit: u8| {
            let mut d = data.clone();
            d[offset] ^= 1 << bit;
            d
        };
        let mid = records + (body + len - records) / 2;
        save("session_log", &format!("damaged-{stem}-chunk-bit"), &flip(mid, 4));
        save("session_log", &format!("damaged-{stem}-chunk-size"), &flip(body + 23, 7));
        save("session_log", &format!("damaged-{stem}-chunk-crc"), &flip(body + 24, 0));
        save("session_log", &format!("damaged-{stem}-record-length"), &flip(8 + 8, 6));
        save(
            "session_log",
            &format!("damaged-{stem}-cut"),
            &data[..chunk + len / 2],
        );
    }
}

/// Shape byte (see fuzz_targets/core_solvers.rs), objective, W column-major, w, bounds.
fn core_solvers() {
    for (d, (name, _)) in devices().iter().zip(DEVICE_FILES.iter()) {
        let Ok(k) = d.model.kinematics(&d.workspace.centre()) else {
            panic!("no kinematics at the centre of {name}");
        };
        let (n, m) = (d.model.dof(), d.model.cables());
        let shape = match (n, m) {
            (2, 3) => 0,
            (2, 4) => 1,
            _ => 2,
        };
        for (objective, tag) in [(false, "min-norm"), (true, "min-sum")] {
            let mut w = Writer::default();
            w.byte(shape).bool(objective);
            for j in 0..m {
                for row in &k.structure {
                    w.f64(row[j]);
                }
            }
            for g in &k.gravity_wrench {
                w.f64(-g);
            }
            // Uniform bounds [f_min, f_max].
            w.byte(0).f64(d.tension.f_min).f64(d.tension.f_max);
            save("core_solvers", &format!("{name}-{tag}"), &w.bytes);
        }
        if (n, m) == (2, 3) {
            let mut w = Writer::default();
            w.byte(7).bool(false);
            for j in 0..m {
                for row in &k.structure {
                    w.f64(row[j]);
                }
            }
            for g in &k.gravity_wrench {
                w.f64(-g);
            }
            w.bool(true).f64(d.tension.f_min.max(1.0));
            save("core_solvers", &format!("{name}-explicit"), &w.bytes);
        }
    }
    // The shapes without a device: a well-conditioned W, lower bounds only.
    for (shape, n, m, name) in [
        (3u8, 1, 2, "1x2"),
        (4, 1, 3, "1x3"),
        (5, 3, 5, "3x5"),
        (6, 4, 5, "4x5"),
        (10, 4, 6, "4x6"),
    ] {
        let mut w = Writer::default();
        w.byte(shape).bool(false);
        for j in 0..m {
            for i in 0..n {
                let v: f64 = if j == m - 1 {
                    -1.0
                } else if i == j {
                    1.0
                } else {
                    0.1 * (i + 2 * j) as f64
                };
                w.f64(v);
            }
        }
        for i in 0..n {
            w.f64(0.5 * i as f64);
        }
        w.byte(1).f64(1.0);
        save("core_solvers", name, &w.bytes);
    }
}

/// Context (device, real), then one period's messages in the session's order.
fn ipc_messages() {
    for (i, (d, (name, _))) in devices().iter().zip(DEVICE_FILES.iter()).enumerate() {
        let (n, m) = (d.model.dof(), d.model.cables());
        let mut w = Writer::default();
        w.byte(i as u8).byte(0);
        for step in 1..=3u64 {
            // Sensor: kind 0, seq = last + 1, t_ns, sent_ns, cables = ctx, counts (i16),
            // tensions, tension_valid, slider counts.
            w.byte(0)
                .byte(0)
                .u64(step * 1_000_000)
                .u64(step * 1_000_123)
                .bool(true);
            for c in 0..4 {
                let v: i16 = if c < m { 100 * step as i16 } else { 0 };
                w.byte(2).bytes.extend_from_slice(&v.to_le_bytes());
            }
            for c in 0..4 {
                w.f64(if c < m { 20.0 } else { 0.0 });
            }
            w.bool(true).u64(0);
            // Command: kind 1, seq, t_ns, echo_ns, cables, torques (plain), slider, enabled.
            w.byte(1)
                .byte(0)
                .u64(step * 1_000_000)
                .u64(step * 1_000_123)
                .bool(true);
            for c in 0..4 {
                w.byte(64).f64(if c < m {
                    0.5 * d.winch.rated_torque
                } else {
                    0.0
                });
            }
            w.f64(0.0).bool(true);
            // Target: kind 2, seq, for_step, t_ns, movement, dof, target, request, done,
            // strength.
            w.byte(2)
                .byte(0)
                .u64(step)
                .u64(step * 1_000_000)
                .u32(0)
                .bool(true);
            let c = d.workspace.centre();
            for k in 0..3 {
                w.f64(c.get(k).copied().filter(|_| k < n).unwrap_or(0.0));
            }
            w.byte(if step == 1 { 1 } else { 0 })
                .bool(step == 3)
                .f64(0.3);
            // Status: kind 3, seq, then every field.
            w.byte(3)
                .byte(0)
                .u64(step * 1_000_000)
                .u32(n as u32)
                .u32(m as u32);
            w.byte(2).byte(0).u32(1);
            for k in 0..3 {
                w.f64(c.get(k).copied().filter(|_| k < n).unwrap_or(0.0));
            }
            w.f64s(&[0.0; 3]).f64s(&[20.0; 4]).f64(1.0);
            w.f64s(&[0.0; 3])
                .f64s(&[0.0; 3])
                .f64s(&[0.0; 3])
                .f64s(&[0.0; 3]);
            w.u32(0).f64s(&[0.5, 0.01, 1.0, 0.0, 1e-6]);
            // Truth: kind 4.
            w.byte(4)
                .u64(step)
                .u64(step * 1_000_000)
                .u32(n as u32)
                .u32(m as u32);
            w.f64s(&[0.0; 3]).f64s(&[0.0; 3]).f64s(&[20.0; 4]);
            for _ in 0..4 {
                w.bool(false);
            }
            w.f64s(&[0.1; 4]).f64s(&[0.0; 3]).f64(0.0);
            w.f64s(&[0.5; 12])
                .f64s(&[0.0; 12])
                .u64(0)
                .u64(150_000)
                .bool(false);
            // Progress: kind 6.
            w.byte(6).u64(step);
            for _ in 0..5 {
                w.u64(step);
            }
        }
        // Control (stop): kind 5.
        w.byte(5).u64(1).bool(true);
        save("ipc_messages", name, &w.bytes);
    }
}

/// Device byte, options byte, then `pose\nwrench`.
fn cli_vectors() {
    let cases: [(u8, &str, &str); 10] = [
        (0, "plain", "0.1,-0.05\n1,2"),
        (0, "keyed", "x_m=0.1,y_m=-0.05\nfx_n=1,fy_n=-2"),
        (1, "plain", "0,0\n0,5"),
        (2, "keyed", "alpha_deg=20,beta_deg=10\n0,0,1"),
        (2, "plain3", "20,10,5\nmx_nm=0,my_nm=0,mz_nm=1"),
        (3, "rad", "alpha_rad=0.3,beta_rad=0.1,gamma_rad=0"),
        (4, "keyed", "theta_x_deg=30,theta_y_deg=-10\n0.1,0.2"),
        (4, "plain", "0 0"),
        (0, "semicolon", "0.1;0.05\n1;1"),
        (2, "bad", "alpha_deg=20,alpha_deg=10\nx"),
    ];
    for (k, (device, tag, text)) in cases.iter().enumerate() {
        for opts in [0u8, 5, 14] {
            let mut bytes = vec![*device, opts];
            bytes.extend_from_slice(text.as_bytes());
            save(
                "cli_vectors",
                &format!(
                    "{}-{tag}-{k}-opts{opts}",
                    DEVICE_FILES[usize::from(*device)].0
                ),
                &bytes,
            );
        }
    }
}
