//! `cdpr`: the command-line front end of the toolkit.
//!
//! Thin by design: argument parsing, file resolution and printing live here; every
//! computation is a call into `cdpr-core` or `tension`. This is the only crate that uses
//! `anyhow`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

mod commands;

/// Cable-driven rehabilitation robots: device designer, controller and simulator.
///
/// Units are SI everywhere (m, N, N·m, rad, s). On the command line, angles are given in
/// degrees, and keyed values carry their unit (`x_m=0.1`, `alpha_deg=20`, `fx_n=3`).
#[derive(Parser, Debug)]
#[command(
    name = "cdpr",
    version,
    propagate_version = true,
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Inspect device files (devices/*.toml).
    #[command(subcommand)]
    Device(DeviceCommand),
    /// Inverse kinematics at one pose: cable lengths, unit directions and structure matrix W.
    ///
    /// Lengths in m; directions are unit vectors from the end effector toward the frame;
    /// W maps tensions (N) to the wrench on the end effector (planar: N; shoulder: N·m about
    /// the joint centre, global frame; wrist: N·m about the two joint axes).
    Kinematics(KinematicsArgs),
}

#[derive(Subcommand, Debug)]
enum DeviceCommand {
    /// Print a device and what follows from it (tension limits, resolution, kinematics over
    /// the workspace).
    Show {
        /// A device file, or the name of one in devices/ (e.g. `sophia4`).
        file: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List the device files in a folder (default: devices/).
    List {
        /// Folder to list.
        #[arg(default_value = "devices")]
        dir: PathBuf,
    },
}

/// Options shared by commands that work at one pose of one device.
#[derive(Args, Debug)]
struct DevicePose {
    /// A device file, or the name of one in devices/ (e.g. `sophia4`, `shao-config1`).
    #[arg(long, short = 'd')]
    device: String,
    /// The pose. Plain numbers in the device's order and CLI units, or `key=value` pairs:
    /// planar `x,y` in m (`x_m=0.1,y_m=0`); shoulder `alpha,beta[,gamma]` in degrees
    /// (`alpha_deg=20,beta_deg=10`, or `_rad`); wrist `theta_x,theta_y` in degrees.
    #[arg(long, short = 'p', allow_hyphen_values = true)]
    pose: String,
}

#[derive(Args, Debug)]
struct KinematicsArgs {
    #[command(flatten)]
    at: DevicePose,
    /// Print JSON: `{"pose", "lengths", "directions", "base_points", "platform_points",
    /// "structure", "gravity_wrench"}`, all SI.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Device(DeviceCommand::Show { file, json }) => commands::device_show(&file, json),
        Command::Device(DeviceCommand::List { dir }) => commands::device_list(&dir),
        Command::Kinematics(a) => commands::kinematics(&a.at.device, &a.at.pose, a.json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
