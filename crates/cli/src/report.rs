//! `cdpr report`: prints the summary of a recorded session and writes `summary.json` and
//! the plots (the analysis is `cdpr_hil::report`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Result, bail};
use cdpr_device::input::{escape, shown};
use cdpr_hil::report::{analyze, validate, write_plots, write_summary};
use clap::Args;

use crate::out::outln;
/// Options of `cdpr report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The session log: an MCAP file written by `cdpr session` (a regular file of at most
    /// 4 GiB, starting with the MCAP magic). A damaged log is reported up to the damage,
    /// and the command then fails naming its byte offset; a log that was not closed (a
    /// killed session) is reported to its last complete chunk.
    pub file: PathBuf,
    /// Folder for summary.json and the plots; default: the MCAP's folder. Never a folder
    /// in /dev, /proc or /sys.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Only check the log: read back every message and check the per-period counts against
    /// rate × simulated time, the monotonic log times, and every JSON body against its
    /// channel's schema. Writes nothing; exits non-zero on any violation.
    #[arg(long)]
    pub validate: bool,
    /// Print JSON on stdout (the summary, or with `--validate` the validation) instead of
    /// the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cdpr report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    if a.validate {
        let v = validate(&a.file)?;
        if a.json {
            outln!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            v.write(&mut std::io::stdout().lock())
                .map_err(crate::out::error)?;
        }
        if !v.ok {
            bail!(
                "{}: {} violation(s); the first: {}",
                shown(&a.file),
                v.violation_count,
                escape(v.violations.first().map_or("", String::as_str))
            );
        }
        return Ok(());
    }
    let report = analyze(&a.file)?;
    let out = match &a.out {
        Some(o) => o.clone(),
        None => match a.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        },
    };
    // The folder is checked before anything is printed or written.
    crate::out::output_dir(&out)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        report
            .write_table(&mut std::io::stdout().lock())
            .map_err(crate::out::error)?;
    }
    let mut written = vec![write_summary(&report, &out)?];
    written.extend(write_plots(&report, &out)?);
    for w in written {
        let _ = writeln!(std::io::stderr(), "wrote {}", shown(&w));
    }
    if let Some(e) = &report.log_error {
        bail!(
            "{}: {e}; the report covers the {:.3} s of simulated time before it",
            shown(&a.file),
            report.simulated_s
        );
    }
    Ok(())
}
