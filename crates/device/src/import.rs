//! CASPR's single-body models converted into device files.
//!
//! [`caspr_device`] turns a [`CasprModel`] into the text of a device file of the matching
//! general family and checks it with the device validator before returning it:
//!
//! * `T_XYZ` → `point-mass`. The body only translates, so a cable from frame point `a` to
//!   body point `b` has the length of a cable from `a − b` to the body's origin: the
//!   anchors are written as `a − b` (exact for every pose).
//! * `PLANAR_XY` → `planar-body`: anchors, attachments and centre of mass in the plane. CASPR's
//!   gravity (9.81 m/s² along −z) is normal to the plane, so there is none in it.
//! * `SPATIAL_EULER_XYZ` → `spatial-body` with `convention = "euler-xyz"` (`R =
//!   Rx(a)·Ry(b)·Rz(g)`, CASPR's), attachments and centre of mass relative to the joint,
//!   gravity 9.81 m/s² along −z (CASPR's).
//!
//! What CASPR's model files do not hold is chosen and said so in the file: one tension
//! range for all cables (the tightest of the cables' own when they differ), a workspace box
//! about the initial pose (±10 % of the anchors' extent in position, ±5° in each angle of
//! a spatial body, ±10° for a planar body), and a winch and cable to edit.

use std::fmt::Write as _;
use std::path::Path;

use crate::caspr::{CasprJoint, CasprModel};
use crate::device::Device;
use crate::error::FileError;

/// CASPR's gravitational acceleration (m/s², along −z of its frame).
pub const CASPR_GRAVITY: f64 = 9.81;

/// Half-width of the written workspace box in position, as a share of the anchors'
/// largest extent.
const POSITION_SHARE: f64 = 0.1;
/// Half-width of the written box in each angle of a spatial body (deg).
const SPATIAL_ANGLE_DEG: f64 = 5.0;
/// Half-width of the written box in a planar body's angle (deg).
const PLANAR_ANGLE_DEG: f64 = 10.0;
/// Drum radius of the written winch (m); a power of two, so `f_max · r` is exact.
const DRUM_RADIUS_M: f64 = 0.0625;

/// Where the model came from, for the written file's header.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// The bodies file as given.
    pub bodies: &'a str,
    /// The cables file as given.
    pub cables: &'a str,
    /// The device's name (default: the body's name).
    pub name: Option<&'a str>,
}

/// A converted model: the device file's text, the device it reads as, and what the
/// conversion chose or changed.
#[derive(Debug)]
pub struct Converted {
    /// The device file.
    pub toml: String,
    /// The file read back through the validator.
    pub device: Device,
    /// What was chosen or changed, one line each (also in the file's header).
    pub notes: Vec<String>,
}

/// Why a model could not become a device file.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    /// The written text does not pass the device validator (a value outside a device
    /// file's range, degenerate geometry); `path` is the output path named in it.
    #[error("the converted model is not a valid device: {0}")]
    Invalid(#[from] FileError),
}

/// Converts `model` into a device file, validated as if read from `path`.
pub fn caspr_device(
    model: &CasprModel,
    source: &Source<'_>,
    path: &Path,
) -> Result<Converted, ConvertError> {
    let mut notes = Vec::new();
    let (family, dims) = match model.joint {
        CasprJoint::TranslationalXyz => ("point-mass", 3),
        CasprJoint::PlanarXy => ("planar-body", 2),
        CasprJoint::SpatialEulerXyz => ("spatial-body", 3),
    };
    let f_min = model.cables.iter().map(|c| c.f_min_n).fold(0.0, f64::max);
    let f_max = model
        .cables
        .iter()
        .map(|c| c.f_max_n)
        .fold(f64::INFINITY, f64::min);
    let uniform = model
        .cables
        .iter()
        .all(|c| c.f_min_n == f_min && c.f_max_n == f_max);
    if !uniform {
        notes.push(format!(
            "the cables' force ranges differ: the device takes the tightest, [{f_min:?}, {f_max:?}] N"
        ));
    }
    let anchors: Vec<[f64; 3]> = model
        .cables
        .iter()
        .map(|c| match model.joint {
            CasprJoint::TranslationalXyz => [
                c.frame_m[0] - c.body_m[0],
                c.frame_m[1] - c.body_m[1],
                c.frame_m[2] - c.body_m[2],
            ],
            _ => c.frame_m,
        })
        .collect();
    if model.joint == CasprJoint::TranslationalXyz
        && model.cables.iter().any(|c| c.body_m != [0.0; 3])
    {
        notes.push(
            "T_XYZ body attachments are folded into the anchors (anchor = frame point − body point), exact for a body that only translates".into(),
        );
    }
    let extent = (0..dims)
        .map(|k| {
            let (lo, hi) = anchors
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), a| {
                    (l.min(a[k]), h.max(a[k]))
                });
            hi - lo
        })
        .fold(0.0, f64::max);
    let half = (POSITION_SHARE * extent).max(1e-3);
    let q0 = &model.q_initial;
    let name = source.name.unwrap_or(&model.body);

    let mut t = String::new();
    // Header: where every number comes from.
    let _ = writeln!(
        t,
        "# Converted by `cdpr import caspr` from CASPR's model files (CASPR: Lau et al., IROS 2016):"
    );
    let _ = writeln!(t, "#   bodies: {}", one_line(source.bodies));
    let _ = writeln!(
        t,
        "#   cables: {}, cable set {}",
        one_line(source.cables),
        one_line(&model.cable_set)
    );
    let _ = writeln!(
        t,
        "# From the model: the joint {} (family {family}), the mass, the centre of mass, the",
        model.joint.name()
    );
    let _ = writeln!(t, "# anchors, the attachments and the force ranges.");
    let _ = writeln!(
        t,
        "# Not in CASPR's model files, chosen here (edit them for the robot):"
    );
    let _ = writeln!(
        t,
        "# - [workspace]: a box about CASPR's q_initial, ±{:.0} % of the anchors' extent in position{};",
        POSITION_SHARE * 100.0,
        match model.joint {
            CasprJoint::SpatialEulerXyz => format!(", ±{SPATIAL_ANGLE_DEG}° in each angle"),
            CasprJoint::PlanarXy => format!(", ±{PLANAR_ANGLE_DEG}° in phi"),
            CasprJoint::TranslationalXyz => String::new(),
        }
    );
    let _ = writeln!(
        t,
        "# - [winch] and [cable]: placeholders sized to reach f_max (a drum of {DRUM_RADIUS_M} m);"
    );
    match model.joint {
        CasprJoint::PlanarXy => {
            let _ = writeln!(
                t,
                "# - gravity: CASPR's ({CASPR_GRAVITY} m/s² along −z) is normal to the plane, so none in it."
            );
        }
        _ => {
            let _ = writeln!(t, "# - gravity: CASPR's, {CASPR_GRAVITY} m/s² along −z.");
        }
    }
    for n in &notes {
        let _ = writeln!(t, "# - {}", one_line(n));
    }
    let _ = writeln!(t, "family = {}", quoted(family));
    let _ = writeln!(t, "name = {}", quoted(name));
    let _ = writeln!(
        t,
        "description = {}",
        quoted(&format!(
            "Imported from CASPR's model (body {:?}, {} joint, cable set {:?})",
            model.body,
            model.joint.name(),
            model.cable_set
        ))
    );
    let _ = writeln!(t, "\n[geometry]");
    let _ = writeln!(t, "mass_kg = {:?}", model.mass_kg);
    match model.joint {
        CasprJoint::TranslationalXyz => {
            let _ = writeln!(t, "gravity_m_s2 = [0.0, 0.0, {:?}]", -CASPR_GRAVITY);
        }
        CasprJoint::PlanarXy => {
            let _ = writeln!(t, "com_m = {}", list(&model.com_m[..2]));
            let _ = writeln!(t, "gravity_m_s2 = [0.0, 0.0]");
        }
        CasprJoint::SpatialEulerXyz => {
            let _ = writeln!(t, "com_m = {}", list(&model.com_m));
            let _ = writeln!(t, "gravity_m_s2 = [0.0, 0.0, {:?}]", -CASPR_GRAVITY);
            let _ = writeln!(t, "convention = \"euler-xyz\"");
        }
    }
    let _ = writeln!(t, "cables = [");
    for (c, a) in model.cables.iter().zip(&anchors) {
        let _ = write!(
            t,
            "  {{ name = {}, a_m = {}",
            quoted(&c.name),
            list(&a[..dims])
        );
        if model.joint != CasprJoint::TranslationalXyz {
            let _ = write!(t, ", b_m = {}", list(&c.body_m[..dims]));
        }
        let _ = writeln!(t, " }},");
    }
    let _ = writeln!(t, "]");
    let _ = writeln!(t, "\n[tension]\nf_min_n = {f_min:?}\nf_max_n = {f_max:?}");
    let _ = writeln!(
        t,
        "\n[winch]\nmotor = \"placeholder: not in CASPR's model\"\nrated_torque_nm = {:?}\ndrum_radius_m = {DRUM_RADIUS_M:?}\nencoder_ppr = 4096\ninertia_kgm2 = 0.01\ncurrent_loop_tau_s = 0.001\nviscous_friction_nms = 0.01",
        f_max * DRUM_RADIUS_M
    );
    let _ = writeln!(
        t,
        "\n[cable]\nmaterial = \"placeholder: not in CASPR's model\"\ndiameter_m = 0.002\naxial_stiffness_n = 50000.0\ndamping_ratio = 0.05"
    );
    let _ = writeln!(t, "\n[workspace]");
    let axes = ["x_m", "y_m", "z_m"];
    for (k, axis) in axes.iter().take(dims).enumerate() {
        let c = q0.get(k).copied().unwrap_or(0.0);
        let _ = writeln!(t, "{axis} = [{:?}, {:?}]", c - half, c + half);
    }
    let angles: &[(&str, usize, f64)] = match model.joint {
        CasprJoint::TranslationalXyz => &[],
        CasprJoint::PlanarXy => &[("phi_deg", 2, PLANAR_ANGLE_DEG)],
        CasprJoint::SpatialEulerXyz => &[
            ("rx_deg", 3, SPATIAL_ANGLE_DEG),
            ("ry_deg", 4, SPATIAL_ANGLE_DEG),
            ("rz_deg", 5, SPATIAL_ANGLE_DEG),
        ],
    };
    for (key, i, w) in angles {
        let c = q0.get(*i).copied().unwrap_or(0.0).to_degrees();
        let lo = (c - w).max(-180.0);
        let hi = (c + w).min(180.0);
        let _ = writeln!(t, "{key} = [{lo:?}, {hi:?}]");
    }
    let device = Device::parse(&t, path)?;
    Ok(Converted {
        toml: t,
        device,
        notes,
    })
}

/// A TOML basic string.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Text for a comment line: control characters replaced.
fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `[a, b, c]` with every number written so that it reads back bit for bit.
fn list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::caspr::CasprCable;
    use crate::device::Model;

    fn model(joint: CasprJoint, n: usize) -> CasprModel {
        let planar = joint == CasprJoint::PlanarXy;
        let cables = (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64 + 0.3;
                CasprCable {
                    name: format!("c\"{i}"),
                    frame_m: [2.0 * a.cos(), 2.0 * a.sin(), if planar { 0.0 } else { 2.5 }],
                    body_m: [
                        0.2 * a.cos(),
                        0.2 * a.sin(),
                        if planar {
                            0.0
                        } else if i % 2 == 0 {
                            0.1
                        } else {
                            -0.1
                        },
                    ],
                    f_min_n: 5.0 + i as f64,
                    f_max_n: 500.0,
                }
            })
            .collect();
        CasprModel {
            body: "plate".into(),
            joint,
            mass_kg: 3.5,
            com_m: [0.01, -0.02, if planar { 0.0 } else { 0.03 }],
            q_initial: match joint {
                CasprJoint::SpatialEulerXyz => vec![0.1, 0.0, 1.0, 0.0, 0.1, 0.0],
                _ => vec![0.1, 0.0, if planar { 0.2 } else { 1.0 }],
            },
            cable_set: "main".into(),
            cables,
        }
    }

    const SRC: Source<'static> = Source {
        bodies: "b.xml",
        cables: "c.xml",
        name: None,
    };

    #[test]
    fn every_joint_converts_into_a_valid_device_of_its_family() {
        for (joint, n, family) in [
            (CasprJoint::TranslationalXyz, 5, "point-mass"),
            (CasprJoint::PlanarXy, 4, "planar-body"),
            (CasprJoint::SpatialEulerXyz, 8, "spatial-body"),
        ] {
            let c = caspr_device(&model(joint, n), &SRC, Path::new("out.toml")).unwrap();
            assert_eq!(c.device.model.family(), family);
            assert_eq!(c.device.model.cables(), n);
            assert_eq!(c.device.name, "plate");
            // The cables' differing f_min: the tightest, said in a note and the file.
            assert_eq!(c.device.tension.f_min, 5.0 + (n - 1) as f64);
            assert!(
                c.notes.iter().any(|l| l.contains("tightest")),
                "{:?}",
                c.notes
            );
            assert!(c.toml.contains("tightest"));
            // A quote in a name is quoted so that the file reads back.
            let Model::General(g) = &c.device.model else {
                panic!("not general")
            };
            assert_eq!(g.cables(), n);
            assert!(c.toml.contains("c\"0"), "{}", c.toml);
        }
    }

    #[test]
    fn a_model_outside_the_device_ranges_is_refused_naming_the_field() {
        let mut m = model(CasprJoint::SpatialEulerXyz, 8);
        for c in &mut m.cables {
            c.f_max_n = 1e7;
        }
        let e = caspr_device(&m, &SRC, Path::new("out/dev.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("out/dev.toml") && e.contains("f_max"), "{e}");
    }
}
